#include "reports/point_output.hpp"

#include <cmath>

#include <cstdio>

#include "reports/audit_json.hpp"
#include "sampling/csv.hpp"

namespace asnde {

std::string format_double(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

nlohmann::json matrix_json(const Eigen::MatrixXd& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index j = 0; j < m.cols(); ++j) row.push_back(m(i, j));
    rows.push_back(std::move(row));
  }
  return rows;
}

nlohmann::json vector_json(const Eigen::VectorXd& v) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

std::string points_csv_header(const Model& model) {
  std::string out;
  for (const std::string& c : point_column_names(model.n, model.m)) out += c + ",";
  return out + "r,metric_eig_min,metric_eig_max,metric_cond,b_u,b_w,rate\n";
}

std::string points_csv_rows(const std::vector<PointDetail>& details, const std::vector<PointSummary>& summaries) {
  std::string out;
  for (std::size_t i = 0; i < details.size(); ++i) {
    const PointDetail& d = details[i];
    const PointSummary& s = summaries[i];
    for (const Eigen::VectorXd* v : {&d.x, &d.u, &d.udot})
      for (Eigen::Index k = 0; k < v->size(); ++k) out += format_double((*v)[k]) + ",";
    for (double v : {s.r, s.metric_eig_min, s.metric_eig_max, s.metric_cond, s.b_u, s.b_w})
      out += format_double(v) + ",";
    out += format_double(s.rate) + "\n";
  }
  return out;
}

std::string points_csv(const Model& model, const std::vector<PointDetail>& details,
                       const std::vector<PointSummary>& summaries) {
  return points_csv_header(model) + points_csv_rows(details, summaries);
}

nlohmann::json points_json(const Model& model, const EvalOptions& options, const std::vector<PointDetail>& details,
                           const std::vector<PointSummary>& summaries) {
  nlohmann::json doc = document_header(model, "asnde-eval/1", nullptr, nullptr);
  doc["lambda"] = model.lambda;
  doc["settings"] = {{"drop_dMdu_udot", options.drop_dMdu_udot}};
  nlohmann::json pts = nlohmann::json::array();
  for (std::size_t i = 0; i < details.size(); ++i) {
    const PointDetail& d = details[i];
    const PointSummary& s = summaries[i];
    nlohmann::json p;
    p["x"] = vector_json(d.x);
    p["u"] = vector_json(d.u);
    p["udot"] = vector_json(d.udot);
    p["r"] = s.r;
    p["metric_eig_min"] = s.metric_eig_min;
    p["metric_eig_max"] = s.metric_eig_max;
    p["metric_cond"] = s.metric_cond;
    p["b_u"] = s.b_u;
    p["b_w"] = s.b_w;
    p["rate"] = s.rate;
    p["f"] = vector_json(d.f);
    p["A"] = matrix_json(d.A);
    p["B"] = matrix_json(d.B);
    p["M"] = matrix_json(d.M);
    p["Mdot"] = matrix_json(d.Mdot);
    p["S"] = matrix_json(d.S);
    pts.push_back(std::move(p));
  }
  doc["points"] = std::move(pts);
  return doc;
}

nlohmann::json bound_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

}  // namespace asnde
