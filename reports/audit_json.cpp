#include "reports/audit_json.hpp"
#include "asnde/version.hpp"

#include <cstdio>
#include <sstream>

#include "reports/point_output.hpp"

namespace asnde {

nlohmann::json point_json(const Model& model, const Eigen::VectorXd& z) {
  const int n = model.n, m = model.m;
  return {{"x", vector_json(z.head(n))}, {"u", vector_json(z.segment(n, m))}, {"udot", vector_json(z.tail(m))}};
}

nlohmann::json region_json(const Model& model, const RegionStats& st) {
  nlohmann::json j;
  j["points"] = st.points;
  j["count"] = st.count;
  j["r_max"] = st.r_max;
  j["r_argmax"] = point_json(model, st.r_argmax);
  j["r_mean"] = st.r_mean;
  j["r_quantiles"] = {{"p50", st.r_p50}, {"p90", st.r_p90}, {"p95", st.r_p95}, {"p99", st.r_p99}};
  j["r_cdf"] = {{"p_step", 1.0 / RegionStats::kCdfSteps}, {"quantiles", st.r_cdf}};
  j["r_quantiles_exact"] = st.quantiles_exact;
  j["quantile_rank_error_bound"] = st.quantile_rank_error;
  j["violations"] = st.violations;
  j["nonfinite"] = st.nonfinite;
  j["violation_rate"] = st.violation_rate;
  j["violation_rate_ci95"] = {st.violation_ci95_lo, st.violation_ci95_hi};
  j["metric_eig_min"] = st.metric_eig_min;
  j["metric_eig_max"] = st.metric_eig_max;
  j["metric_cond_max"] = st.metric_cond_max;
  j["metric_cond_p95"] = st.metric_cond_p95;
  j["b_u_max"] = st.b_u_max;
  j["b_w_max"] = st.b_w_max;
  j["rate_min"] = st.rate_min;
  j["rate_argmin"] = point_json(model, st.rate_argmin);
  j["wall_time_s"] = st.wall_time_s;
  j["threads"] = st.threads;
  j["seed"] = st.seed;
  return j;
}

namespace {

nlohmann::json box_json(const Box& b) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index i = 0; i < b.size(); ++i) a.push_back({b.lo[i], b.hi[i]});
  return a;
}

}  // namespace

nlohmann::json document_header(const Model& model, const char* format, const char* evidence, const char* note) {
  nlohmann::json doc;
  doc["format"] = format;
  doc["tool"] = {{"name", "asnde-audit"}, {"version", ASNDE_VERSION}};
  if (evidence) doc["evidence"] = evidence;
  if (note) doc["note"] = note;
  doc["checkpoint"] = {{"path", model.file}, {"name", model.name}, {"sha256", model.sha256}};
  // The ONNX graphs the digest covers, and how each was evaluated.
  nlohmann::json graphs = nlohmann::json::array();
  auto add_graph = [&](const Network& net, const char* key) {
    if (!net.onnx) return;
    graphs.push_back({{"network", key},
                      {"path", net.onnx->file},
                      {"sha256", net.onnx->sha256},
                      {"opset", net.onnx->opset},
                      {"evaluated_as", net.graph ? "graph" : "layers"}});
  };
  add_graph(model.f.net, "/vector_field");
  add_graph(model.metric.net, "/metric");
  add_graph(model.controller, "/controller");
  if (!graphs.empty()) doc["checkpoint"]["onnx"] = std::move(graphs);
  // Where the domain comes from: the checkpoint's, or a box given with --domain.
  doc["domain_source"] = model.domain_overridden ? "--domain" : "checkpoint";
  // What every r, rate and lambda in the document is measured in.
  doc["r_unit"] = "one over the model's time unit (1/s when t is in seconds), as lambda";
  doc["model"] = {{"state_dim", model.n},
                  {"input_dim", model.m},
                  {"metric_kind", metric_kind_name(model.metric.kind)},
                  {"lambda", model.lambda},
                  {"loop", model.closed_loop() ? "closed" : "open"}};
  if (model.metric.is_dual())
    doc["model"]["r_meaning"] =
        "dual metric (the checkpoint gives W = M^-1): r = lambda_max(-Wdot + A W + W A^T + 2 lambda W), which is "
        "W S W: its sign is that of S's largest eigenvalue, its size is not; rates and metric figures are M's";
  if (model.closed_loop())
    doc["model"]["input_meaning"] =
        "closed loop u = k(x) + v with the checkpoint's controller k: every u and udot here (domain, points) is "
        "the exogenous input v and its rate";
  return doc;
}

nlohmann::json sample_audit_json(const Model& model, const SampleAudit& audit) {
  const SampleAuditConfig& c = audit.config;
  nlohmann::json doc = document_header(
      model, "asnde-audit/1", "sampled",
      "Sampled statistics are evidence, not proof: no violation among the samples does not certify "
      "S <= 0 between them.");
  doc["domain"] = {{"x", box_json(model.domain.x)},
                   {"u", box_json(model.domain.u)},
                   {"udot", box_json(model.domain.udot)}};
  nlohmann::json s;
  s["method"] = SampleAuditConfig::method_name(c.method);
  if (c.method == SampleAuditConfig::Method::kGrid)
    s["grid_per_axis"] = c.grid_per_axis;
  else
    s["count"] = c.count;
  s["shell_delta"] = c.shell_delta;
  s["shell_count"] = c.shell_delta > 0 ? nlohmann::json(audit.regions.size() > 1 ? audit.regions[1].count : 0)
                                       : nlohmann::json(nullptr);
  if (!c.hull_csv.empty()) {
    s["hull_csv"] = c.hull_csv;
    s["hull_sha256"] = audit.hull_sha256;
  } else {
    s["hull_csv"] = nullptr;
  }
  s["seed"] = c.seed;
  s["threads"] = audit.regions.empty() ? 0 : audit.regions.front().threads;
  s["drop_dMdu_udot"] = c.drop_dMdu_udot;
  s["quantiles"] =
      "exact order statistics with linear interpolation (type 7, numpy default) up to 2^23 points per region; "
      "beyond, a deterministic compactor sketch whose worst-case rank error is reported per region";
  s["violation_rate_ci95"] = "Wilson score interval, z = 1.959963984540054";
  doc["settings"] = std::move(s);
  nlohmann::json regions = nlohmann::json::object();
  for (const RegionStats& st : audit.regions) regions[st.region] = region_json(model, st);
  doc["regions"] = std::move(regions);
  doc["wall_time_s"] = audit.wall_time_s;
  return doc;
}

std::string sample_audit_summary(const Model& model, const SampleAudit& audit) {
  std::ostringstream o;
  o << model.name << " (lambda = " << model.lambda << ", sha256 " << model.sha256.substr(0, 12) << ")"
    << (audit.config.drop_dMdu_udot ? "  [ablation: dM/du udot dropped]" : "") << "\n";
  char line[256];
  std::snprintf(line, sizeof line, "  %-9s %10s %12s %12s %22s %10s\n", "region", "points", "max r", "p95 r",
                "violations (95% CI)", "max cond");
  o << line;
  for (const RegionStats& st : audit.regions) {
    char ci[64];
    std::snprintf(ci, sizeof ci, "%.3g%% [%.3g, %.3g]", 100 * st.violation_rate, 100 * st.violation_ci95_lo,
                  100 * st.violation_ci95_hi);
    std::snprintf(line, sizeof line, "  %-9s %10zu %12.4g %12.4g %22s %10.4g\n", st.region.c_str(), st.count,
                  st.r_max, st.r_p95, ci, st.metric_cond_max);
    o << line;
  }
  o << "  sampled evidence only, not a proof; " << audit.wall_time_s << " s\n";
  return o.str();
}

}  // namespace asnde
