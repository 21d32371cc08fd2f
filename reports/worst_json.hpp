#pragma once
// The worst-case search document `asnde-worst/1` (schema: docs/output-formats.md).
#include <nlohmann/json.hpp>

#include <string>

#include "verify/worst_case.hpp"

namespace asnde {

nlohmann::json worst_case_json(const Model& model, const SearchResult& res);
std::string worst_case_summary(const Model& model, const SearchResult& res);

}  // namespace asnde
