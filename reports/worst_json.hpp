#pragma once
// The worst-case search document `asnde-worst/1` (schema: docs/output-formats.md).
#include <nlohmann/json.hpp>

#include <string>

#include "verify/max_bound.hpp"
#include "verify/worst_case.hpp"

namespace asnde {

/// With `proof` (search --prove): its bracket of max r and its settings too.
nlohmann::json worst_case_json(const Model& model, const SearchResult& res, const MaxBoundResult* proof = nullptr);
std::string worst_case_summary(const Model& model, const SearchResult& res, const MaxBoundResult* proof = nullptr);
/// The proof's part of worst.json (also the audit's).
nlohmann::json max_bound_json(const Model& model, const MaxBoundResult& proof);

}  // namespace asnde
