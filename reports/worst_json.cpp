#include "reports/worst_json.hpp"

#include <cmath>
#include <sstream>

#include "reports/audit_json.hpp"
#include "reports/point_output.hpp"

namespace asnde {

nlohmann::json max_bound_json(const Model& model, const MaxBoundResult& p) {
  const MaxBoundConfig& c = p.config;
  return {{"r_max_lower_bound", p.r_max_lower_bound},
          {"r_max", p.r_max},
          {"r_max_upper_bound", bound_or_null(p.r_max_upper_bound)},
          {"relative_gap", bound_or_null(p.relative_gap())},
          {"argmax", point_json(model, p.argmax)},
          {"initial_upper_bound", bound_or_null(p.initial_upper_bound)},
          {"boxes", p.boxes},
          {"open_boxes", p.open},
          {"pruned_boxes", p.pruned},
          {"stop_reason", p.stop_reason},
          {"wall_time_s", p.wall_s},
          {"threads", p.threads},
          {"settings",
           {{"rel_tol", c.rel_tol},
            {"abs_tol", c.abs_tol},
            {"time_limit_s", c.time_limit},
            {"max_boxes", c.max_boxes},
            {"max_open", c.max_open},
            {"batch", c.batch},
            {"min_width", c.min_width},
            {"bounder", bounder_name(c.bounder)},
            {"look_ahead", c.look_ahead},
            {"drop_dMdu_udot", c.options.drop_dMdu_udot},
            {"second_order", c.options.bounder.second_order},
            {"third_order_inputs", c.options.bounder.third_order_inputs},
            {"eigen_frame", c.options.bounder.eigen_frame}}}};
}

nlohmann::json worst_case_json(const Model& model, const SearchResult& res, const MaxBoundResult* proof) {
  const SearchConfig& c = res.config;
  nlohmann::json doc = document_header(
      model, "asnde-worst/1", "search",
      "A local search's maximum is a lower bound on the true max of r: a larger value may exist elsewhere. "
      "Every r here is re-evaluated at its z with the plain point evaluation.");
  nlohmann::json box = nlohmann::json::array();
  for (Eigen::Index k = 0; k < res.box.size(); ++k) box.push_back({res.box.lo[k], res.box.hi[k]});
  doc["box"] = box;
  doc["settings"] = {{"method", SearchConfig::method_name(c.method)},
                     {"seed_points", c.seed_points},
                     {"top_starts", c.top_starts},
                     {"random_starts", c.random_starts},
                     {"given_starts", c.given_starts.size()},
                     {"tolerance", c.tolerance},
                     {"max_iterations", c.max_iterations},
                     {"time_limit_s", c.time_limit},
                     {"seed", c.seed},
                     {"workers", res.workers},
                     {"shell_delta", c.shell_delta},
                     {"nlopt_max_evals", c.nlopt_max_evals},
                     {"drop_dMdu_udot", c.drop_dMdu_udot},
                     {"hessian", "limited-memory (L-BFGS)"},
                     {"udot", "bounded variables, then exact polish over the 2^m vertices of the udot box"}};
  doc["r_max"] = res.r_max;
  doc["argmax"] = point_json(model, res.argmax);
  doc["found_by"] = res.best_origin;
  if (proof) {
    doc["r_max_lower_bound"] = proof->r_max_lower_bound;
    doc["r_max_upper_bound"] = bound_or_null(proof->r_max_upper_bound);
    doc["proof"] = max_bound_json(model, *proof);
  }
  doc["eigenvector"] = vector_json(res.eigvec);
  doc["on_boundary"] = res.on_boundary;
  doc["active_bounds"] = res.active_bounds;
  doc["seed_sample_r_max"] = res.seed_r_max;
  nlohmann::json methods = nlohmann::json::array();
  for (const MethodResult& mr : res.methods) {
    nlohmann::json j = {{"method", mr.method}, {"r_max", mr.r_max}, {"argmax", point_json(model, mr.argmax)},
                        {"starts", mr.starts}, {"wall_time_s", mr.wall_s}, {"evaluations", mr.evals}};
    methods.push_back(j);
  }
  doc["methods"] = methods;
  nlohmann::json maxima = nlohmann::json::array();
  for (const LocalMaximum& mx : res.maxima) {
    nlohmann::json j = point_json(model, mx.z);
    j["r"] = mx.r;
    j["start"] = mx.start < 0 ? nlohmann::json("seed-sample") : nlohmann::json(mx.start);
    maxima.push_back(j);
  }
  doc["local_maxima"] = maxima;
  nlohmann::json starts = nlohmann::json::array();
  for (const StartResult& s : res.starts) {
    starts.push_back({{"index", s.index},
                      {"origin", s.origin},
                      {"start", point_json(model, s.z0)},
                      {"r_start", s.r0},
                      {"end", point_json(model, s.z)},
                      {"r", s.r},
                      {"status", s.status},
                      {"iterations", s.iterations},
                      {"f_evals", s.f_evals},
                      {"grad_evals", s.g_evals},
                      {"wall_time_s", s.wall_s}});
  }
  doc["starts"] = starts;
  doc["wall_time_s"] = res.wall_s;
  return doc;
}

std::string worst_case_summary(const Model& model, const SearchResult& res, const MaxBoundResult* proof) {
  std::ostringstream o;
  o << model.name << ": worst-case search (" << SearchConfig::method_name(res.config.method) << ", "
    << res.starts.size() << " starts, " << res.workers << " workers)\n";
  o << "  r_max = " << format_double(res.r_max) << " at x = " << res.argmax.head(model.n).transpose();
  if (model.m) o << ", u = " << res.argmax.segment(model.n, model.m).transpose()
                 << ", udot = " << res.argmax.tail(model.m).transpose();
  o << "\n  by method:";
  for (const MethodResult& mr : res.methods) o << " " << mr.method << " " << format_double(mr.r_max) << ";";
  o << " " << res.maxima.size() << " distinct local maxima";
  if (res.on_boundary) {
    o << "; on the box boundary (";
    for (std::size_t i = 0; i < res.active_bounds.size(); ++i) o << (i ? ", " : "") << res.active_bounds[i];
    o << "): the domain, not the model, sets this worst case";
  }
  if (proof) {
    o << "\n  proven: max r in [" << format_double(proof->r_max_lower_bound) << ", "
      << format_double(proof->r_max_upper_bound) << "] (relative gap " << format_double(proof->relative_gap())
      << ", " << proof->boxes << " boxes, stopped: " << proof->stop_reason << ", " << proof->wall_s << " s)\n";
  } else {
    o << "\n  a search result is a lower bound on max r, not a proof; " << res.wall_s << " s\n";
  }
  return o.str();
}

}  // namespace asnde
