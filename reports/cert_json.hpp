#pragma once
// The verifier's certificate document `asnde-cert/1` (schema: docs/output-formats.md).
#include <nlohmann/json.hpp>

#include <string>

#include "verify/branch_and_bound.hpp"

namespace asnde {

nlohmann::json cert_json(const Model& model, const VerifyResult& res, bool with_boxes);
std::string cert_summary(const Model& model, const VerifyResult& res);

}  // namespace asnde
