#pragma once
// Output of `asnde-audit eval`: per-point values as CSV (%.17g, so every double
// round-trips) or as JSON with the matrices as well. Schema: docs/output-formats.md.
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "models/residual.hpp"

namespace asnde {

/// The CSV text: the point columns, then r, metric_eig_min, metric_eig_max,
/// metric_cond, b_u, b_w, rate.
std::string points_csv(const Model& model, const std::vector<PointDetail>& details,
                       const std::vector<PointSummary>& summaries);

/// The CSV header line, and the rows alone (for output written in chunks).
std::string points_csv_header(const Model& model);
std::string points_csv_rows(const std::vector<PointDetail>& details, const std::vector<PointSummary>& summaries);

/// The `asnde-eval/1` JSON document.
nlohmann::json points_json(const Model& model, const EvalOptions& options, const std::vector<PointDetail>& details,
                           const std::vector<PointSummary>& summaries);

/// A matrix as an array of rows.
nlohmann::json matrix_json(const Eigen::MatrixXd& m);
/// A vector as an array.
nlohmann::json vector_json(const Eigen::VectorXd& v);
/// %.17g
std::string format_double(double v);
/// A bound that may be infinite (no proof): the number, or null.
nlohmann::json bound_or_null(double v);

}  // namespace asnde
