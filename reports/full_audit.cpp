#include "reports/full_audit.hpp"

#include <chrono>
#include <cmath>
#include <sstream>

#include "models/error.hpp"
#include "reports/audit_json.hpp"
#include "reports/cert_json.hpp"
#include "reports/point_output.hpp"
#include "reports/worst_json.hpp"
#include "sampling/csv.hpp"
#include "verify/region.hpp"

namespace asnde {

namespace {

nlohmann::json num(double v) { return bound_or_null(v); }

const RegionStats* find_region(const SampleAudit& s, const std::string& name) {
  for (const RegionStats& r : s.regions)
    if (r.region == name) return &r;
  return nullptr;
}

}  // namespace

FullAuditConfig FullAuditConfig::preset_config(const std::string& name, const Model& model) {
  FullAuditConfig c;
  c.preset = name;
  c.sample.shell_delta = 0.05;
  c.max_bound.max_boxes = 500000;
  c.slice.axis_a = 0;
  c.slice.axis_b = model.n > 1 ? 1 : model.n;  // x2, or u1 when n = 1
  if (model.n + 2 * model.m < 2) c.run_slice = false;
  if (name == "quick") {
    c.sample.count = 8192;
    c.search.seed_points = 4096;
    c.search.top_starts = 4;
    c.search.random_starts = 2;
    c.search.time_limit = 10;
    c.verify.time_limit = 5;
    c.verify.max_boxes = 500000;
    c.invariance.samples_per_face = 1024;
    c.invariance.time_limit = 3;
    c.rate.steps = 3;
    c.rate.verify.time_limit = 2;
    c.rate.verify.max_boxes = 20000;
    c.slice.resolution = 32;
  } else if (name == "default") {
    c.sample.count = 65536;
    c.search.time_limit = 30;
    c.verify.time_limit = 30;
    c.verify.max_boxes = 2000000;
    c.invariance.time_limit = 10;
    c.rate.steps = 5;
    c.rate.verify.time_limit = 4;
    c.rate.verify.max_boxes = 100000;
    c.slice.resolution = 64;
  } else if (name == "thorough") {
    c.sample.count = std::size_t(1) << 20;
    c.search.seed_points = 65536;
    c.search.top_starts = 24;
    c.search.random_starts = 8;
    c.search.time_limit = 300;
    c.prove_max = true;
    c.max_bound.time_limit = 120;
    c.max_bound.max_boxes = 2000000;
    c.verify.time_limit = 300;
    c.verify.max_boxes = 20000000;
    c.invariance.samples_per_face = 16384;
    c.invariance.max_boxes_per_face = 50000;
    c.invariance.time_limit = 60;
    c.rate.steps = 8;
    c.rate.verify.time_limit = 30;
    c.rate.verify.max_boxes = 2000000;
    c.slice.resolution = 128;
  } else {
    throw InputError("--preset", "", "expected quick, default or thorough, found \"" + name + "\"");
  }
  return c;
}

FullAudit run_full_audit(const Model& model, const FullAuditConfig& config,
                         const std::function<void(const std::string&)>& stage,
                         const std::function<void(const std::string&, const FullAudit&)>& part_done) {
  const auto t0 = std::chrono::steady_clock::now();
  auto tell = [&](const char* s) {
    if (stage) stage(s);
  };
  FullAudit a;
  a.config = config;
  const bool drop = config.sample.drop_dMdu_udot;

  // Read the tube's data first: bad input stops the audit before any work.
  Region region = box_region(model);
  if (config.run_verify && config.tube) {
    if (config.tube_csv.empty())
      throw InputError("--region", "", "a tube needs the observed points", "add --data DATA.csv");
    region = tube_region_from_csv(model, config.tube_csv, config.tube_cells, config.tube_dilate);
  }

  // `part_done` after each part, with what the audit holds so far.
  auto done = [&](const char* part) {
    if (part_done) part_done(part, a);
  };
  tell("sample");
  a.sample = run_sample_audit(model, config.sample);
  done("sample");
  const RegionStats* interior = find_region(a.sample, "interior");

  if (config.run_search) {
    tell("search");
    SearchConfig sc = config.search;
    sc.drop_dMdu_udot = drop;
    if (interior && interior->r_argmax.size()) sc.given_starts.push_back(interior->r_argmax);
    a.search = worst_case_search(model, sc);
    if (config.prove_max) {
      tell("prove max r");
      MaxBoundConfig pc = config.max_bound;
      pc.options = EvalOptions{drop, {}};
      if (pc.threads == 0) pc.threads = sc.threads;
      a.max_bound = prove_max_r(model, a.search->box, a.search->argmax, pc);
      adopt_best_point(model, *a.search, a.max_bound->argmax, "proof");
    }
    done("search");
  }

  VerifyConfig vc = config.verify;
  vc.drop_dMdu_udot = drop;
  if (config.run_verify) {
    tell("verify");
    a.verify = verify(model, region, vc);
    done("verify");
  }

  if (config.run_invariance) {
    tell("invariance");
    a.invariance = check_forward_invariance(model, config.invariance);
    done("invariance");
  }

  if (config.run_rate && interior) {
    tell("rate");
    RateConfig rc = config.rate;
    rc.verify.drop_dMdu_udot = drop;
    rc.verify.threads = vc.threads;
    const bool whole = a.verify && a.verify->certified_fraction >= 1.0;
    const double known = model.lambda;
    a.rate = bracket_contraction_rate(model, region, interior->rate_min, rc, whole ? &known : nullptr);
    done("rate");
  }

  if (config.run_slice) {
    tell("slice");
    a.slice = compute_slice(model, config.slice, a.verify ? &*a.verify : nullptr, drop);
  }

  if (interior)
    a.iss_sampled = iss_constants_estimate(model.lambda, interior->metric_eig_min, interior->metric_eig_max,
                                           interior->b_u_max, interior->b_w_max);
  if (a.verify && a.verify->certified_fraction > 0) {
    const BoxBounds& b = a.verify->certified_bounds;
    a.iss_proven = iss_constants_proven(model.lambda, b.metric_eig_min_lower, b.metric_eig_max_upper, b.b_u_upper,
                                        b.b_w_upper);
  }
  a.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return a;
}

namespace {

nlohmann::json iss_json(const IssConstants& c, bool proven) {
  if (!c.valid && c.m_lo == 0 && c.m_hi == 0) return nullptr;
  nlohmann::json j;
  j["m_lo"] = num(c.m_lo);
  j["m_hi"] = num(c.m_hi);
  j["b_u"] = num(c.b_u);
  j["b_w"] = num(c.b_w);
  j["kappa"] = c.valid ? num(c.kappa) : nlohmann::json(nullptr);
  j["gamma_u"] = c.valid ? num(c.gamma_u) : nlohmann::json(nullptr);
  j["gamma_w"] = c.valid ? num(c.gamma_w) : nlohmann::json(nullptr);
  j["meaning"] = proven ? "proven bounds over the certified set: m_lo from below, m_hi, b_u, b_w and the gains "
                          "kappa, gamma_u, gamma_w from above (directed rounding)"
                        : "sampled extremes over the interior sample (evidence: the true m_lo may be smaller, "
                          "the true m_hi, b_u, b_w and gains larger)";
  return j;
}

nlohmann::json invariance_json(const Model& model, const InvarianceResult& r) {
  nlohmann::json faces = nlohmann::json::array();
  for (const FaceCheck& f : r.faces) {
    nlohmann::json j;
    j["face"] = coordinate_name(model, f.axis) + (f.upper ? " = hi" : " = lo");
    j["axis"] = f.axis;
    j["upper"] = f.upper;
    j["verdict"] = f.verdict;
    j["sampled_max_outward"] = num(f.sampled_max_outward);
    j["proven_max_outward_upper"] = num(f.proven_max_outward_upper);
    j["undecided_fraction"] = f.undecided_fraction;
    j["boxes"] = f.boxes;
    if (f.outward_point.size()) {
      j["outward_point"] = {{"x", vector_json(f.outward_point.head(model.n))},
                            {"u", vector_json(f.outward_point.tail(model.m))}};
      j["outward_lower_bound"] = f.outward_lower;
    }
    faces.push_back(j);
  }
  return {{"verdict", r.verdict},
          {"sampled_inward", r.sampled_inward},
          {"meaning",
           "forward invariance of the state box for every input in the input box (Nagumo): on each face the "
           "outward component s f_i must be <= 0. proven: every face proven inward; refuted: a point proven to "
           "point outward; undecided: neither within the budget. A premise of the ISS theorem."},
          {"samples_per_face", r.config.samples_per_face},
          {"max_boxes_per_face", r.config.max_boxes_per_face},
          {"faces", faces},
          {"wall_time_s", r.wall_s}};
}

nlohmann::json rate_json(const RateResult& r) {
  nlohmann::json steps = nlohmann::json::array();
  for (const RateStep& s : r.steps)
    steps.push_back({{"lambda", s.lambda},
                     {"certified_fraction", s.certified_fraction},
                     {"violated_fraction", s.violated_fraction},
                     {"undecided_fraction", s.undecided_fraction},
                     {"stop_reason", s.stop_reason},
                     {"wall_time_s", s.wall_s}});
  return {{"sampled_min", num(r.sampled_rate_min)},
          {"proven_lower", r.have_proven_lower ? num(r.proven_lower) : nlohmann::json(nullptr)},
          {"proven_upper", r.have_proven_upper ? num(r.proven_upper) : nlohmann::json(nullptr)},
          {"meaning",
           "the largest rate the model supports, min over z of -lambda_max(M^-1/2 (Mdot + A^T M + M A) M^-1/2)/2: "
           "sampled_min is evidence (the true minimum is <= it); proven_lower: the verifier certified the whole "
           "region at that rate; proven_upper: a box proven violated at that rate (the true minimum is below it)"},
          {"steps", steps},
          {"wall_time_s", r.wall_s}};
}

nlohmann::json slice_json(const Slice& s) {
  nlohmann::json grid = nlohmann::json::array();
  for (Eigen::Index j = 0; j < s.r.cols(); ++j) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index i = 0; i < s.r.rows(); ++i) row.push_back(num(s.r(i, j)));
    grid.push_back(row);
  }
  nlohmann::json rects = nlohmann::json::array();
  for (const SliceRect& r : s.rects)
    rects.push_back({{"a", {r.a_lo, r.a_hi}}, {"b", {r.b_lo, r.b_hi}}, {"verdict", verdict_name(r.verdict)}});
  return {{"axes", {s.name_a, s.name_b}},
          {"a_range", {s.a_lo, s.a_hi}},
          {"b_range", {s.b_lo, s.b_hi}},
          {"fixed", vector_json(s.fixed)},
          {"resolution", s.config.resolution},
          {"r",  grid},
          {"r_layout", "r[j][i] at a = a_lo + (i + 1/2) (a_hi - a_lo) / K, b = b_lo + (j + 1/2) (b_hi - b_lo) / K; "
                       "point evaluations (evidence); null where not finite"},
          {"boxes", rects},
          {"boxes_meaning", "the verifier's certified and violated leaf boxes that contain the slice, projected: proven"}};
}

}  // namespace

nlohmann::json full_audit_json(const Model& model, const FullAudit& a, const nlohmann::json& files) {
  nlohmann::json doc = document_header(
      model, "asnde-full-audit/1", nullptr,
      "sampled figures (evidence) and proven figures (proof) are kept apart and labelled in every part; the ISS "
      "theorem holds for the learned model on the certified set only, given forward invariance");
  doc["preset"] = a.config.preset;
  doc["files"] = files;
  doc["sample"] = sample_audit_json(model, a.sample);
  const MaxBoundResult* proof = a.max_bound ? &*a.max_bound : nullptr;
  doc["search"] = a.search ? worst_case_json(model, *a.search, proof) : nlohmann::json(nullptr);
  doc["verify"] = a.verify ? cert_json(model, *a.verify, false) : nlohmann::json(nullptr);
  doc["invariance"] = a.invariance ? invariance_json(model, *a.invariance) : nlohmann::json(nullptr);
  doc["contraction_rate"] = a.rate ? rate_json(*a.rate) : nlohmann::json(nullptr);
  doc["slice"] = a.slice ? slice_json(*a.slice) : nlohmann::json(nullptr);

  // The certificate card.
  const RegionStats* interior = find_region(a.sample, "interior");
  nlohmann::json card;
  card["lambda"] = model.lambda;
  card["statement"] =
      "||x1(t) - x2(t)|| <= kappa e^{-lambda t} ||x1(0) - x2(0)|| + gamma_u ||u1 - u2||_inf + gamma_w ||w1 - w2||_inf, "
      "kappa = sqrt(m_hi / m_lo), gamma_u = b_u / (lambda sqrt(m_lo)), gamma_w = b_w / (lambda sqrt(m_lo))";
  nlohmann::json sampled;
  sampled["evidence"] = "sampled";
  if (interior) {
    sampled["r_max_interior"] = num(interior->r_max);
    sampled["violation_rate_interior"] = interior->violation_rate;
    sampled["violation_rate_ci95"] = {interior->violation_ci95_lo, interior->violation_ci95_hi};
    sampled["metric_cond_max"] = num(interior->metric_cond_max);
  }
  if (a.search) sampled["r_max_search"] = num(a.search->r_max);
  sampled["constants"] = iss_json(a.iss_sampled, false);
  card["sampled"] = sampled;
  nlohmann::json proven;
  proven["evidence"] = "proof";
  std::vector<std::string> why_not;
  if (a.verify) {
    const VerifyResult& v = *a.verify;
    proven["region"] = v.region.kind;
    proven["region_volume_fraction_of_domain"] = v.region.volume_fraction_of_domain;
    proven["certified_fraction"] = v.certified_fraction;
    proven["violated_fraction"] = v.violated_fraction;
    proven["undecided_fraction"] = v.undecided_fraction;
    proven["r_upper_bound"] = num(v.r_upper_bound);
    proven["constants"] = v.certified_fraction > 0 ? iss_json(a.iss_proven, true) : nlohmann::json(nullptr);
    if (v.certified_fraction < 1.0) {
      std::ostringstream o;
      o.precision(4);
      o << "S <= 0 is proven on " << 100 * v.certified_fraction << "% of the " << v.region.kind << " only ("
        << 100 * v.violated_fraction << "% proven violated, " << 100 * v.undecided_fraction << "% undecided)";
      why_not.push_back(o.str());
    }
    if (v.region.kind != "box") why_not.push_back("the verified region is the data's tube, not the domain box");
  } else {
    proven = nullptr;
    why_not.push_back("the verifier was not run");
  }
  card["proven"] = proven;
  // max r as a proven bracket (search --prove's): both ends hold, rounding included.
  if (proof)
    card["max_r_proven"] = {{"evidence", "proof"},
                            {"lower", proof->r_max_lower_bound},
                            {"upper", num(proof->r_max_upper_bound)},
                            {"relative_gap", num(proof->relative_gap())},
                            {"stop_reason", proof->stop_reason}};
  else
    card["max_r_proven"] = nullptr;
  if (!(model.lambda > 0)) why_not.push_back("the model's lambda is not positive: no finite gains");
  if (a.invariance) {
    card["forward_invariance"] = a.invariance->verdict;
    if (a.invariance->verdict != "proven")
      why_not.push_back(a.invariance->verdict == "refuted"
                            ? "the domain box is not forward invariant: f points outward on a face (proven)"
                            : "forward invariance of the domain box is not proven");
  } else {
    card["forward_invariance"] = "not checked";
    why_not.push_back("forward invariance of the domain box was not checked");
  }
  if (a.rate) {
    card["contraction_rate"] = {{"sampled_min", num(a.rate->sampled_rate_min)},
                                {"proven_lower", a.rate->have_proven_lower ? num(a.rate->proven_lower)
                                                                           : nlohmann::json(nullptr)},
                                {"proven_upper", a.rate->have_proven_upper ? num(a.rate->proven_upper)
                                                                           : nlohmann::json(nullptr)}};
  } else {
    card["contraction_rate"] = nullptr;
  }
  card["theorem_applies"] = why_not.empty();
  card["why_not"] = why_not;
  card["scope"] =
      "The theorem is about the learned model on the certified set, not about the physical plant. With "
      "certified_fraction < 1 the proven constants bound M, b_u, b_w over the certified boxes, but the bound "
      "needs a forward-invariant set inside them, which this audit does not construct.";
  doc["certificate_card"] = card;
  nlohmann::json timings;
  timings["sample_s"] = a.sample.wall_time_s;
  if (a.search) timings["search_s"] = a.search->wall_s;
  if (proof) timings["prove_max_s"] = proof->wall_s;
  if (a.verify) timings["verify_s"] = a.verify->wall_s;
  if (a.invariance) timings["invariance_s"] = a.invariance->wall_s;
  if (a.rate) timings["rate_s"] = a.rate->wall_s;
  timings["total_s"] = a.wall_s;
  doc["timings"] = timings;
  return doc;
}

std::string full_audit_part_summary(const Model& model, const FullAudit& a, const std::string& part) {
  std::ostringstream o;
  o.precision(4);
  if (part == "sample") o << sample_audit_summary(model, a.sample);
  if (part == "search" && a.search) o << worst_case_summary(model, *a.search, a.max_bound ? &*a.max_bound : nullptr);
  if (part == "verify" && a.verify) o << cert_summary(model, *a.verify);
  if (part == "invariance" && a.invariance) o << "  forward invariance of the box: " << a.invariance->verdict << "\n";
  if (part == "rate" && a.rate) {
    o << "  contraction rate: sampled min " << format_double(a.rate->sampled_rate_min);
    if (a.rate->have_proven_lower) o << ", proven >= " << format_double(a.rate->proven_lower);
    if (a.rate->have_proven_upper) o << ", proven < " << format_double(a.rate->proven_upper);
    o << "\n";
  }
  if (part == "iss") {
    if (a.iss_proven.valid)
      o << "  proven on the certified set: kappa <= " << format_double(a.iss_proven.kappa) << ", gamma_u <= "
        << format_double(a.iss_proven.gamma_u) << ", gamma_w <= " << format_double(a.iss_proven.gamma_w) << "\n";
    if (a.iss_sampled.valid)
      o << "  sampled estimates: kappa ~ " << format_double(a.iss_sampled.kappa) << ", gamma_u ~ "
        << format_double(a.iss_sampled.gamma_u) << ", gamma_w ~ " << format_double(a.iss_sampled.gamma_w) << "\n";
  }
  return o.str();
}

std::string full_audit_summary(const Model& model, const FullAudit& a) {
  std::string s;
  for (const char* part : {"sample", "search", "verify", "invariance", "rate", "iss"})
    s += full_audit_part_summary(model, a, part);
  return s;
}

}  // namespace asnde
