#include "reports/cert_json.hpp"

#include <sstream>

#include "reports/audit_json.hpp"
#include "reports/point_output.hpp"

namespace asnde {

nlohmann::json cert_json(const Model& model, const VerifyResult& res, bool with_boxes) {
  const VerifyConfig& c = res.config;
  nlohmann::json doc = document_header(
      model, "asnde-cert/1", "proof",
      "certified boxes are proven (outward-rounded interval bounds): S <= 0 at every real point of each; violated "
      "boxes are proven to have lambda_max(S) > 0 at every point; undecided boxes are neither.");
  nlohmann::json region = nlohmann::json::array();
  for (Eigen::Index k = 0; k < res.region.size(); ++k) region.push_back({res.region.lo[k], res.region.hi[k]});
  doc["region"] = {{"kind", "box"}, {"box", region}, {"volume_fraction_of_domain", 1.0}};
  doc["settings"] = {{"bounder", "interval (midpoint-radius IBP)"},
                     {"max_boxes", c.max_boxes},
                     {"time_limit_s", c.time_limit},
                     {"min_width", c.min_width},
                     {"batch", c.batch},
                     {"threads", res.threads},
                     {"drop_dMdu_udot", c.drop_dMdu_udot}};
  doc["certified_fraction"] = res.certified_fraction;
  doc["violated_fraction"] = res.violated_fraction;
  doc["undecided_fraction"] = res.undecided_fraction;
  doc["r_upper_bound"] = res.r_upper_bound;
  if (res.have_counterexample) {
    nlohmann::json ce = point_json(model, res.counterexample);
    ce["r_lower_bound"] = res.counterexample_r_lower;
    doc["counterexample"] = ce;
  } else {
    doc["counterexample"] = nullptr;
  }
  doc["boxes_bounded"] = res.boxes;
  doc["leaves"] = res.leaves.size();
  doc["stop_reason"] = res.stop_reason;
  doc["wall_time_s"] = res.wall_s;
  if (with_boxes) {
    nlohmann::json boxes = nlohmann::json::array();
    for (const LeafBox& l : res.leaves)
      boxes.push_back({{"lo", vector_json(l.lo)},
                       {"hi", vector_json(l.hi)},
                       {"verdict", verdict_name(l.verdict)},
                       {"r_lower", l.r_lower},
                       {"r_upper", l.r_upper}});
    doc["boxes"] = boxes;
  }
  return doc;
}

std::string cert_summary(const Model& model, const VerifyResult& res) {
  std::ostringstream o;
  o.precision(4);
  o << model.name << ": verified " << res.boxes << " boxes (" << res.stop_reason << ", " << res.wall_s << " s)\n"
    << "  certified " << 100 * res.certified_fraction << "%, violated " << 100 * res.violated_fraction
    << "%, undecided " << 100 * res.undecided_fraction << "% of the region\n"
    << "  proven: lambda_max(S) <= " << format_double(res.r_upper_bound) << " on the region";
  if (res.have_counterexample) o << "; a point with r >= " << format_double(res.counterexample_r_lower) << " (proven)";
  o << "\n";
  return o.str();
}

}  // namespace asnde
