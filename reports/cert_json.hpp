#pragma once
#include <ostream>
// The verifier's certificate document `asnde-cert/1` (schema: docs/output-formats.md).
#include <nlohmann/json.hpp>

#include <string>

#include "verify/branch_and_bound.hpp"

namespace asnde {

nlohmann::json cert_json(const Model& model, const VerifyResult& res, bool with_boxes);
/// One leaf as the certificate lists it under "boxes".
nlohmann::json leaf_json(const LeafBox& leaf);
/// cert_json(model, res, with_boxes).dump(1) and a newline, byte for byte, with the
/// boxes written one at a time (a certificate of millions of leaves would need
/// several KB of memory per leaf as one JSON tree).
void write_cert(std::ostream& out, const Model& model, const VerifyResult& res, bool with_boxes);
std::string cert_summary(const Model& model, const VerifyResult& res);

}  // namespace asnde
