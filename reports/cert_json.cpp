#include "reports/cert_json.hpp"

#include <cmath>
#include <sstream>

#include "models/error.hpp"
#include "reports/audit_json.hpp"
#include "reports/point_output.hpp"
#include "verify/affine_bounds.hpp"

namespace asnde {

namespace {

nlohmann::json constants_json(const BoxBounds& b) {
  return {{"r_upper_bound", bound_or_null(b.r_upper)},
          {"metric_eig_min_lower", bound_or_null(b.metric_eig_min_lower)},
          {"metric_eig_max_upper", bound_or_null(b.metric_eig_max_upper)},
          {"b_u_upper", bound_or_null(b.b_u_upper)},
          {"b_w_upper", bound_or_null(b.b_w_upper)}};
}
}  // namespace

nlohmann::json leaf_json(const LeafBox& l) {
  nlohmann::json box = {{"lo", vector_json(l.lo)},
                        {"hi", vector_json(l.hi)},
                        {"verdict", verdict_name(l.verdict)},
                        {"r_lower", bound_or_null(l.bounds.r_lower)},
                        {"r_upper", bound_or_null(l.bounds.r_upper)}};
  if (l.forms_lo.size() > 0) box["forms_box"] = {{"lo", vector_json(l.forms_lo)}, {"hi", vector_json(l.forms_hi)}};
  if (l.cut && (l.cut_certified > 0 || l.cut_violated > 0)) {
    nlohmann::json slices = nlohmann::json::array();
    for (const FormsCut& k : *l.cut)
      slices.push_back({{"forms_box", {{"lo", vector_json(k.forms_lo)}, {"hi", vector_json(k.forms_hi)}}},
                        {"normal", k.h},
                        {"certified_below", bound_or_null(k.certified_below)},
                        {"violated_above", bound_or_null(k.violated_above)}});
    box["cut"] = {{"slices", slices}, {"certified_share", l.cut_certified}, {"violated_share", l.cut_violated}};
  }
  return box;
}

nlohmann::json cert_json(const Model& model, const VerifyResult& res, bool with_boxes) {
  const VerifyConfig& c = res.config;
  nlohmann::json doc = document_header(
      model, "asnde-cert/1", "proof",
      "certified boxes are proven (outward-rounded affine and interval bounds, rounding and libm error included): "
      "S <= 0 at every real point of each; violated boxes are proven to have lambda_max(S) > 0 at every point; "
      "undecided boxes are neither. Fractions are of the region's volume over (x, u, udot).");
  const Region& reg = res.region;
  nlohmann::json domain = nlohmann::json::array();
  for (Eigen::Index k = 0; k < reg.domain.size(); ++k) domain.push_back({reg.domain.lo[k], reg.domain.hi[k]});
  nlohmann::json region = {{"kind", reg.kind},
                           {"domain", domain},
                           {"cells", reg.cells.size()},
                           {"volume_fraction_of_domain", reg.volume_fraction_of_domain}};
  const bool whole = reg.cells.size() == 1 && (reg.cells[0].lo.array() == reg.domain.lo.array()).all() &&
                     (reg.cells[0].hi.array() == reg.domain.hi.array()).all();
  if (reg.shard_count > 0) {
    // A shard (verify/shards.hpp): its units of the region described here.
    nlohmann::json bs = nlohmann::json::array();
    for (const Box& b : reg.cells) bs.push_back({{"lo", vector_json(b.lo)}, {"hi", vector_json(b.hi)}});
    region["shard"] = {{"index", reg.shard_index}, {"count", reg.shard_count}, {"units", reg.shard_units}, {"cells", bs}};
  } else if (reg.kind == "box" && !whole) {
    // A region of boxes inside the domain (the library's verify_region): stated
    // explicitly, so that recheck knows what the fractions are of.
    nlohmann::json bs = nlohmann::json::array();
    for (const Box& b : reg.cells) bs.push_back({{"lo", vector_json(b.lo)}, {"hi", vector_json(b.hi)}});
    region["box_cells"] = bs;
  }
  if (reg.kind == "tube") {
    region["data"] = reg.data_file;
    region["data_sha256"] = reg.data_sha256;
    region["cells_per_axis"] = reg.cells_per_axis;
    region["dilate"] = reg.dilate;
  }
  doc["region"] = region;
  nlohmann::json settings = result_settings(c);
  settings["max_boxes"] = c.max_boxes;
  settings["time_limit_s"] = c.time_limit;
  settings["threads"] = res.threads;
  settings["ranks"] = res.ranks;
  settings["resumed"] = res.resumed;
  doc["settings"] = settings;
  doc["certified_fraction"] = res.certified_fraction;
  doc["violated_fraction"] = res.violated_fraction;
  doc["undecided_fraction"] = res.undecided_fraction;
  doc["cut_certified_fraction"] = res.cut_certified_fraction;
  doc["cut_violated_fraction"] = res.cut_violated_fraction;
  doc["r_upper_bound"] = bound_or_null(res.r_upper_bound);
  const BoxBounds& rb = res.region_bounds;
  doc["metric_eig_min_lower"] = bound_or_null(rb.metric_eig_min_lower);
  doc["metric_eig_max_upper"] = bound_or_null(rb.metric_eig_max_upper);
  doc["b_u_upper"] = bound_or_null(rb.b_u_upper);
  doc["b_w_upper"] = bound_or_null(rb.b_w_upper);
  doc["certified_set"] = res.certified_fraction > 0 ? constants_json(res.certified_bounds) : nlohmann::json(nullptr);
  if (res.have_counterexample) {
    nlohmann::json ce = point_json(model, res.counterexample);
    ce["r_lower_bound"] = res.counterexample_r_lower;
    doc["counterexample"] = ce;
  } else {
    doc["counterexample"] = nullptr;
  }
  doc["boxes_bounded"] = res.boxes;
  doc["boxes_bounded_from_parent_forms"] = res.sub_boxes;
  doc["boxes_decided_by"] = {{"affine", res.decided_by_affine}, {"interval", res.decided_by_interval}};
  doc["leaves"] = res.leaves.size();
  doc["stop_reason"] = res.stop_reason;
  doc["wall_time_s"] = res.wall_s;
  if (with_boxes) {
    nlohmann::json boxes = nlohmann::json::array();
    for (const LeafBox& l : res.leaves) boxes.push_back(leaf_json(l));
    doc["boxes"] = boxes;
  }
  return doc;
}

void write_cert(std::ostream& out, const Model& model, const VerifyResult& res, bool with_boxes) {
  nlohmann::json doc = cert_json(model, res, false);
  if (!with_boxes) {
    out << doc.dump(1) << "\n";
    return;
  }
  // The document with a marker where the boxes go, then the boxes one at a time,
  // indented as dump(1) indents them inside the document: the same bytes as
  // cert_json(model, res, true).dump(1), without the whole tree in memory.
  static const std::string kMarker = "\"@@asnde-cert-boxes@@\"";
  doc["boxes"] = "@@asnde-cert-boxes@@";
  const std::string text = doc.dump(1);
  const std::size_t at = text.find(kMarker);
  if (at == std::string::npos) throw InternalError("write_cert: the boxes' marker is missing");
  out << text.substr(0, at);
  if (res.leaves.empty()) {
    out << "[]";
  } else {
    out << "[\n";
    std::string line;
    for (std::size_t i = 0; i < res.leaves.size(); ++i) {
      const std::string box = leaf_json(res.leaves[i]).dump(1);
      // Each line two levels deeper (its strings hold no newline).
      out << "  ";
      for (char ch : box) {
        out << ch;
        if (ch == '\n') out << "  ";
      }
      out << (i + 1 < res.leaves.size() ? ",\n" : "\n");
    }
    out << " ]";
  }
  out << text.substr(at + kMarker.size()) << "\n";
}

std::string cert_summary(const Model& model, const VerifyResult& res) {
  std::ostringstream o;
  o.precision(4);
  o << model.name << ": verified " << res.boxes << " boxes (" << res.stop_reason << ", " << res.wall_s << " s)\n"
    << "  certified " << 100 * res.certified_fraction << "%, violated " << 100 * res.violated_fraction
    << "%, undecided " << 100 * res.undecided_fraction << "% of the region\n"
    << "  proven: lambda_max(S) <= " << format_double(res.r_upper_bound) << " on the region ("
    << res.region.kind << ", " << 100 * res.region.volume_fraction_of_domain << "% of the domain)";
  if (res.have_counterexample) o << "; a point with r >= " << format_double(res.counterexample_r_lower) << " (proven)";
  o << "\n";
  return o.str();
}

}  // namespace asnde
