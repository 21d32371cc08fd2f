#include "verify/recheck.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <optional>
#include <cmath>
#include <fstream>
#include <limits>
#include <numeric>
#include <sstream>

#include "models/error.hpp"
#include "models/json_source.hpp"
#include "verify/affine_bounds.hpp"
#include "verify/branch_and_bound.hpp"
#include "verify/exact_volume.hpp"
#include "verify/leaf_proof.hpp"
#include "verify/region.hpp"
#include "verify/shards.hpp"
#include "verify/residual_bounds.hpp"

namespace asnde {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
const char* const kFix = "give a certificate written by `asnde-audit verify --boxes` for this checkpoint";

void note(RecheckResult& r, const std::string& s) {
  if (r.problems.size() < 20) r.problems.push_back(s);
}

std::string num(double v) {
  std::ostringstream o;
  o.precision(17);
  o << v;
  return o.str();
}

// A claimed number: `none` when absent or null (no claim).
double claimed(const JsonNode& parent, const char* key, double none) {
  const auto f = parent.find(key);
  return f ? f->number() : none;
}

// Whether [lo, hi] lies in [olo, ohi].
bool inside(const Eigen::VectorXd& olo, const Eigen::VectorXd& ohi, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) {
  if (olo.size() != lo.size() || ohi.size() != lo.size()) return false;
  for (Eigen::Index q = 0; q < lo.size(); ++q)
    if (!(olo[q] <= lo[q] && hi[q] <= ohi[q])) return false;
  return true;
}

struct Leaf {
  Eigen::VectorXd lo, hi, forms_lo, forms_hi;
  int claim = 0;  // 0 undecided, 1 certified, 2 violated
  double r_lower = -kInf, r_upper = kInf;  // claimed (null: none)
  CutSlices cuts;                           // an undecided leaf's cut slices, if any
  bool has_cut = false;
  double claimed_cs = 0, claimed_vs = 0;
};

Leaf read_leaf(const JsonNode& b, const Model& model) {
  const int dim = model.point_dim();
  b.expect_object();
  Leaf l;
  l.lo = b.at("lo").vector(dim, "the box's lower corner over (x, u, udot)");
  l.hi = b.at("hi").vector(dim, "the box's upper corner over (x, u, udot)");
  const JsonNode v = b.at("verdict");
  const std::string s = v.string();
  if (s == "certified") l.claim = 1;
  else if (s == "violated") l.claim = 2;
  else if (s == "undecided") l.claim = 0;
  else v.fail("expected certified, violated or undecided, found \"" + s + "\"", kFix);
  for (int k = 0; k < dim; ++k)
    if (!(l.lo[k] <= l.hi[k])) b.fail("a box with lo > hi on coordinate " + std::to_string(k), kFix);
  l.r_lower = claimed(b, "r_lower", -kInf);
  l.r_upper = claimed(b, "r_upper", kInf);
  if (const auto f = b.find("forms_box")) {
    l.forms_lo = f->at("lo").vector(dim, "the forms box's lower corner");
    l.forms_hi = f->at("hi").vector(dim, "the forms box's upper corner");
  }
  if (const auto c = b.find("cut")) {
    c->expect_object();
    l.has_cut = true;
    // {slices: [...], shares}, or (certificates before slices) one slice with the shares.
    const bool one = c->has("forms_box");
    std::vector<JsonNode> slices;
    if (one) {
      slices.push_back(*c);
    } else {
      const JsonNode a = c->at("slices");
      const std::size_t q = a.expect_array(-1, "the cut's slices");
      for (std::size_t i = 0; i < q; ++i) slices.push_back(a.at(i));
    }
    for (const JsonNode& sl : slices) {
      sl.expect_object();
      FormsCut k;
      const JsonNode fb = sl.at("forms_box");
      k.forms_lo = fb.at("lo").vector(dim, "the slice's forms box");
      k.forms_hi = fb.at("hi").vector(dim, "the slice's forms box");
      // A joint cut's normal is over (x, u, udot), a sliced cut's over (x, u).
      const JsonNode nj = sl.at("normal");
      const long hdim = nj.value().is_array() && static_cast<int>(nj.value().size()) == dim ? dim : model.n + model.m;
      const Eigen::VectorXd h = nj.vector(hdim, "the cut's normal");
      k.h.assign(h.data(), h.data() + h.size());
      k.certified_below = claimed(sl, "certified_below", -kInf);
      k.violated_above = claimed(sl, "violated_above", kInf);
      l.cuts.push_back(std::move(k));
    }
    l.claimed_cs = claimed(*c, "certified_share", 0.0);
    l.claimed_vs = claimed(*c, "violated_share", 0.0);
  }
  return l;
}

// The region the certificate names, rebuilt from the checkpoint (and a tube's data).
Region rebuild_full_region(const Model& model, const JsonNode& reg, const std::string& file, const RecheckOptions& opt);

// A shard's region: its cells, each a unit of the region the rest describes.
Region rebuild_region(const Model& model, const JsonNode& reg, const std::string& file, const RecheckOptions& opt) {
  const auto sh = reg.find("shard");
  if (!sh) return rebuild_full_region(model, reg, file, opt);
  if (reg.find("box_cells")) reg.at("box_cells").fail("a shard of a region of the caller's boxes", kFix);
  const Region full = rebuild_full_region(model, reg, file, opt);
  const long index = sh->at("index").integer(), count = sh->at("count").integer();
  if (count < 1 || count > 4096 || index < 0 || index >= count)
    sh->fail("expected a shard index and count with 0 <= index < count <= 4096", kFix);
  const int dim = model.point_dim();
  const JsonNode cs = sh->at("cells");
  const std::size_t q = cs.expect_array(-1, "the shard's cells");
  std::vector<Box> cells;
  for (std::size_t i = 0; i < q; ++i) {
    const JsonNode b = cs.at(i);
    cells.push_back(Box{b.at("lo").vector(dim), b.at("hi").vector(dim)});
  }
  Region r = restrict_to_units(full, model.n + model.m, static_cast<int>(index), static_cast<int>(count), cells, file,
                               "/region/shard/cells");
  if (sh->at("units").integer() != static_cast<long>(r.shard_units))
    sh->at("units").fail("the region has " + std::to_string(r.shard_units) + " units for this shard count", kFix);
  return r;
}

Region rebuild_full_region(const Model& model, const JsonNode& reg, const std::string& file, const RecheckOptions& opt) {
  const std::string kind = reg.at("kind").string();
  if (kind == "box") {
    Region region = box_region(model);
    if (const auto bc = reg.find("box_cells")) {
      // Boxes of the caller's inside the domain, none overlapping another.
      const int dim = model.point_dim();
      region.cells.clear();
      const std::size_t q = bc->expect_array(-1, "the region's boxes");
      for (std::size_t i = 0; i < q; ++i) {
        const JsonNode b = bc->at(i);
        Box c{b.at("lo").vector(dim), b.at("hi").vector(dim)};
        for (int k = 0; k < dim; ++k)
          if (!(region.domain.lo[k] <= c.lo[k] && c.lo[k] <= c.hi[k] && c.hi[k] <= region.domain.hi[k]))
            b.fail("a region box that is not a box inside the checkpoint's domain", kFix);
        region.cells.push_back(std::move(c));
      }
      std::vector<BoxRef> cr;
      for (const Box& c : region.cells) cr.push_back({&c.lo, &c.hi});
      std::vector<int> axes;
      for (int k = 0; k < dim; ++k)
        if (region.domain.hi[k] > region.domain.lo[k]) axes.push_back(k);
      std::size_t overlaps = 0;
      overlapping_boxes(cr, axes, region.domain.hi - region.domain.lo, 0, &overlaps);
      if (q == 0 || overlaps) bc->fail("the region's boxes overlap, or there are none", kFix);
    }
    return region;
  }
  if (kind != "tube") reg.at("kind").fail("expected box or tube, found \"" + kind + "\"", kFix);
  const long K = reg.at("cells_per_axis").integer();
  const long D = reg.at("dilate").integer();
  if (K < 1 || K > 1000000) reg.at("cells_per_axis").fail("expected a count of cells per axis >= 1", kFix);
  if (D < 0 || D > 1000000) reg.at("dilate").fail("expected a dilation >= 0", kFix);
  const std::string data = opt.data_file.empty() ? reg.at("data").string() : opt.data_file;
  if (!std::ifstream(data, std::ios::binary))
    throw InputError(data, "", "cannot read the tube's data, from which recheck rebuilds the region (" + file + " /region/data)",
                     "pass the data file the certificate was made from with --data");
  Region region = tube_region_from_csv(model, data, static_cast<int>(K), static_cast<int>(D));
  if (const auto sha = reg.find("data_sha256"))
    if (sha->string() != region.data_sha256)
      throw InputError(data, "", "this data file is not the one the certificate's tube was built from (" + file +
                                     " /region/data_sha256 differs)",
                       "pass the data file the certificate was made from with --data");
  return region;
}

}  // namespace

Model model_for_certificate(const Model& checkpoint_model, const nlohmann::json& doc, const std::string& file) {
  Model model = checkpoint_model;
  model.domain_overridden = false;
  const JsonNode root(doc, "", file);
  const auto src = root.find("domain_source");
  if (!src || src->string() != "--domain") return model;
  // The region's domain, one [lo, hi] per coordinate of (x, u, udot), as a
  // domain object.
  const JsonNode d = root.at("region").at("domain");
  const int n = model.n, m = model.m;
  d.expect_array(n + 2 * m, "[lo, hi] per coordinate of (x, u, udot)");
  nlohmann::json dom = {{"x", nlohmann::json::array()}, {"u", nlohmann::json::array()},
                        {"udot", nlohmann::json::array()}};
  for (int k = 0; k < n + 2 * m; ++k)
    dom[k < n ? "x" : k < n + m ? "u" : "udot"].push_back(d.value().at(static_cast<std::size_t>(k)));
  override_domain(model, dom, file, "/region/domain");
  return model;
}

RecheckResult recheck_certificate(const Model& checkpoint_model, const std::string& file, const RecheckOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  // The boxes are read as the file streams in (a certificate of millions of
  // leaves as one JSON tree would take several KB of memory per leaf). The
  // first box that does not read is reported only after the document has shown
  // itself to be a certificate for this checkpoint.
  std::vector<Leaf> leaves;
  std::optional<InputError> bad_leaf;
  std::size_t N = 0;
  const nlohmann::json doc = parse_json_file_streaming(
      file, {"boxes"},
      [&](const std::string&, nlohmann::json& b, std::size_t i) {
        N = i + 1;
        if (bad_leaf) return;
        try {
          leaves.push_back(read_leaf(JsonNode(b, "/boxes/" + std::to_string(i), file), checkpoint_model));
        } catch (const InputError& e) {
          bad_leaf = e;
        }
      });
  const JsonNode root(doc, "", file);
  // A run on a box given with --domain (domain_source) is checked on the box the
  // certificate states; the certificate says so, and so does the summary.
  const Model overridden = model_for_certificate(checkpoint_model, doc, file);
  const bool domain_from_certificate = overridden.domain_overridden;
  const Model* chosen = domain_from_certificate ? &overridden : &checkpoint_model;
  const Model& model = *chosen;
  root.expect_object();
  RecheckResult r;
  r.file = file;
  r.domain_from_certificate = domain_from_certificate;
  auto claim_fails = [&](const std::string& s) {
    ++r.claims_failed;
    note(r, s);
  };
  if (root.at("format").string() != "asnde-cert/1")
    root.at("format").fail("expected \"asnde-cert/1\"", "give a certificate written by `asnde-audit verify`");
  if (!root.has("boxes"))
    throw InputError(file, "/boxes", "the certificate lists no boxes", "run `asnde-audit verify` with --boxes");
  const std::string sha = root.at("checkpoint").at("sha256").string();
  if (sha != model.sha256)
    throw InputError(file, "/checkpoint/sha256", "the certificate was made for another checkpoint (" + sha + ")",
                     "recheck with the checkpoint it was made for");

  // The model as the certificate states it: what S is (lambda) and its shape.
  if (const auto mdl = root.find("model")) {
    if (const auto l = mdl->find("lambda"))
      if (l->number() != model.lambda)
        claim_fails("model.lambda: claimed " + num(l->number()) + ", the checkpoint's is " + num(model.lambda));
    if (const auto v = mdl->find("state_dim"))
      if (v->integer() != model.n) claim_fails("model.state_dim: claimed " + std::to_string(v->integer()));
    if (const auto v = mdl->find("input_dim"))
      if (v->integer() != model.m) claim_fails("model.input_dim: claimed " + std::to_string(v->integer()));
    if (const auto v = mdl->find("metric_kind"))
      if (v->string() != metric_kind_name(model.metric.kind)) claim_fails("model.metric_kind: claimed " + v->string());
  }

  // The settings that say what was proven and how.
  EvalOptions opts;
  // The bounder's settings as the run had them: the forms a cut or a forms box
  // was proven from are rebuilt with them (older certificates, without
  // second_order, were made by the first-order bounder).
  opts.bounder.second_order = false;
  opts.bounder.eigen_frame = false;  // older certificates: the coordinates' forms
  opts.bounder.third_order_inputs = 0;  // and no cubic symbols
  double min_width = 1e-6;
  if (const auto st = root.find("settings")) {
    st->expect_object();
    if (const auto v = st->find("drop_dMdu_udot")) opts.drop_dMdu_udot = v->boolean();
    if (const auto v = st->find("second_order")) opts.bounder.second_order = v->boolean();
    if (const auto v = st->find("eigen_frame")) opts.bounder.eigen_frame = v->boolean();
    if (const auto v = st->find("third_order_inputs")) {
      const long t = v->integer();
      if (t < 0 || t > 8) v->fail("expected a count from 0 to 8", kFix);
      opts.bounder.third_order_inputs = static_cast<int>(t);
    }
    if (const auto v = st->find("carry_fresh_symbols")) opts.bounder.carry_fresh_symbols = v->boolean();
    if (const auto v = st->find("fresh_symbol_budget")) {
      const long b = v->integer();
      if (b < 1 || b > (1 << 20)) v->fail("expected a budget from 1 to 1048576", kFix);
      opts.bounder.fresh_symbol_budget = static_cast<int>(b);
    }
    if (const auto v = st->find("fresh_symbols")) {
      const std::string f = v->string();
      if (f != "all" && f != "values" && f != "none") v->fail("expected all, values or none", kFix);
      opts.bounder.fresh_symbols = f == "all" ? FreshSymbols::kAll : f == "values" ? FreshSymbols::kValues
                                                                                    : FreshSymbols::kNone;
    }
    if (const auto v = st->find("min_width")) min_width = v->number();
  }

  // The region, rebuilt; the certificate's statement of it checked against it.
  const JsonNode regj = root.at("region");
  const Region region = rebuild_region(model, regj, file, opt);
  const Box& dom = region.domain;
  const int dim = model.point_dim();
  {
    const JsonNode d = regj.at("domain");
    d.expect_array(dim, "[lo, hi] per coordinate of (x, u, udot)");
    for (int k = 0; k < dim; ++k) {
      const Eigen::VectorXd p = d.at(static_cast<std::size_t>(k)).vector(2, "[lo, hi]");
      if (p[0] != dom.lo[k] || p[1] != dom.hi[k])
        claim_fails("region.domain: coordinate " + std::to_string(k) + " claimed [" + num(p[0]) + ", " + num(p[1]) +
                    "], the checkpoint's domain is [" + num(dom.lo[k]) + ", " + num(dom.hi[k]) + "]");
    }
  }
  std::vector<int> axes;  // the coordinates that carry volume
  for (int k = 0; k < dim; ++k)
    if (dom.hi[k] > dom.lo[k]) axes.push_back(k);
  std::vector<BoxRef> cells;
  for (const Box& c : region.cells) cells.push_back({&c.lo, &c.hi});
  if (const auto v = regj.find("cells"))
    if (v->integer() != static_cast<long>(region.cells.size()))
      claim_fails("region.cells: claimed " + std::to_string(v->integer()) + ", the region has " +
                  std::to_string(region.cells.size()));
  const double region_fraction =
      tally_volumes({{&dom.lo, &dom.hi}}, cells, std::vector<int>(cells.size(), 0), 1, axes).fraction[0];
  if (const auto v = regj.find("volume_fraction_of_domain"))
    if (!(std::fabs(v->number() - region_fraction) <= 1e-12))
      claim_fails("region.volume_fraction_of_domain: claimed " + num(v->number()) + ", the region's is " +
                  num(region_fraction));

  // The leaves.
  root.at("boxes").expect_array(-1, "the leaf boxes");
  if (bad_leaf) throw *bad_leaf;
  r.boxes = N;
  if (const auto v = root.find("leaves"))
    if (v->integer() != static_cast<long>(N))
      claim_fails("leaves: claimed " + std::to_string(v->integer()) + ", the certificate lists " + std::to_string(N));

  // Every box inside a cell of the region.
  const RegionIndex index(region);
  std::vector<char> in_region(N, 1);
  for (std::size_t i = 0; i < N; ++i) in_region[i] = index.cell_holding(leaves[i].lo, leaves[i].hi) >= 0;

  // No two boxes overlap in their interiors.
  std::vector<char> overlapped(N, 0);
  {
    std::vector<BoxRef> all(N);
    for (std::size_t i = 0; i < N; ++i) all[i] = {&leaves[i].lo, &leaves[i].hi};
    const auto pairs = overlapping_boxes(all, axes, dom.hi - dom.lo, std::numeric_limits<std::size_t>::max(),
                                         &r.overlapping_pairs);
    for (const auto& [a, b] : pairs) {
      overlapped[a] = overlapped[b] = 1;
      note(r, "boxes " + std::to_string(a) + " and " + std::to_string(b) + " overlap");
    }
  }

  // The headline bounds each leaf must prove: the region's for every leaf, the
  // certified set's for the leaves in it.
  BoundClaims whole, cset;
  whole.r_upper = claimed(root, "r_upper_bound", kInf);
  whole.eig_min = claimed(root, "metric_eig_min_lower", -kInf);
  whole.eig_max = claimed(root, "metric_eig_max_upper", kInf);
  whole.b_u = claimed(root, "b_u_upper", kInf);
  whole.b_w = claimed(root, "b_w_upper", kInf);
  if (const auto c = root.find("certified_set")) {
    c->expect_object();
    cset.r_upper = claimed(*c, "r_upper_bound", kInf);
    cset.eig_min = claimed(*c, "metric_eig_min_lower", -kInf);
    cset.eig_max = claimed(*c, "metric_eig_max_upper", kInf);
    cset.b_u = claimed(*c, "b_u_upper", kInf);
    cset.b_w = claimed(*c, "b_w_upper", kInf);
  }

  // Bound every box again. verdict_ok: its verdict holds; unmet: the bits of its
  // (and the headline) claims not proven over it.
  std::vector<char> verdict_ok(N, 0);
  std::vector<unsigned> unmet(N, 0);
  std::vector<BoundClaims> targets(N), verdicts(N);
#pragma omp parallel for schedule(dynamic, 16)
  for (long ii = 0; ii < static_cast<long>(N); ++ii) {
    const std::size_t i = static_cast<std::size_t>(ii);
    Leaf& l = leaves[i];
    if (!in_region[i]) continue;
    // A cut: each slice's forms box lies in the domain, holds the box's (x, u)
    // (a joint cut's: the whole box, and it is the only slice) and proves both
    // parts; no two slices share volume of the box. Any slice that fails voids them all.
    if (l.claim == 0 && l.has_cut && !confirm_cut_slices(model, dom, l.lo, l.hi, l.cuts, opts)) l.cuts.clear();
    const bool in_cset = l.claim == 1 || (l.claim == 0 && l.claimed_cs > 0);
    BoundClaims t = whole;
    t.r_upper = std::min(t.r_upper, l.r_upper);
    t.r_lower = l.r_lower;
    if (in_cset) {
      t.r_upper = std::min(t.r_upper, cset.r_upper);
      t.eig_min = std::max(t.eig_min, cset.eig_min);
      t.eig_max = std::min(t.eig_max, cset.eig_max);
      t.b_u = std::min(t.b_u, cset.b_u);
      t.b_w = std::min(t.b_w, cset.b_w);
    }
    BoundClaims verdict;
    if (l.claim == 1) verdict.r_upper = 0, t.r_upper = std::min(t.r_upper, 0.0);
    if (l.claim == 2) {
      verdict.r_lower = 0, verdict.r_lower_strict = true;
      if (!(t.r_lower > 0)) t.r_lower = 0, t.r_lower_strict = true;
    }
    const bool nothing = unmet_claims(BoxBounds{-kInf, kInf, -kInf, kInf, kInf, kInf}, t) == 0 &&
                         !t.r_lower_strict;
    if (nothing) {
      verdict_ok[i] = 1;
      continue;
    }
    const BoxBounds b = bound_again(model, dom, l.lo, l.hi, l.forms_lo, l.forms_hi, opts, t);
    unmet[i] = unmet_claims(b, t);
    verdict_ok[i] = unmet_claims(b, verdict) == 0 && !(verdict.r_lower_strict && !(b.r_lower > 0));
    targets[i] = t, verdicts[i] = verdict;
  }
  // Second pass: the boxes whose own bounds did not prove their claims, halved
  // (prove_claims), in index order; at most max(256, N / 16) of them, so that a
  // certificate whose every claim is false costs a bounded effort (the others
  // stay unproven: not confirmed). A deterministic set whatever the threads.
  std::vector<std::size_t> again;
  for (std::size_t i = 0; i < N; ++i)
    if (unmet[i] && in_region[i]) again.push_back(i);
  const std::size_t cap = std::max<std::size_t>(256, N / 16);
  if (again.size() > cap) {
    note(r, std::to_string(again.size() - cap) + " boxes whose own bounds do not prove their claims were not subdivided (too many)");
    again.resize(cap);
  }
#pragma omp parallel for schedule(dynamic, 1)
  for (long qq = 0; qq < static_cast<long>(again.size()); ++qq) {
    const std::size_t i = again[static_cast<std::size_t>(qq)];
    const Leaf& l = leaves[i];
    if (!verdict_ok[i] && l.claim != 0)
      verdict_ok[i] = prove_claims(model, dom, l.lo, l.hi, l.forms_lo, l.forms_hi, opts, verdicts[i], opt.split_depth) == 0;
    if (verdict_ok[i] || l.claim == 0)
      unmet[i] = prove_claims(model, dom, l.lo, l.hi, l.forms_lo, l.forms_hi, opts, targets[i], opt.split_depth);
  }

  // Verdicts and per-box claims.
  std::vector<int> cls(N, 2);  // 0 confirmed certified, 1 confirmed violated, 2 the rest
  std::vector<BoxRef> refs(N);
  double region_volume = 0;
  for (const Box& c : region.cells) {
    double v = 1;
    for (int k : axes) v *= c.hi[k] - c.lo[k];
    region_volume += v;
  }
  double cut_cs = 0, cut_vs = 0, claimed_cut_cs = 0, claimed_cut_vs = 0;
  bool settled_undecided = true;  // every undecided leaf is covered by its cut's parts
  bool splittable_left = false;   // an undecided leaf could still be split
  for (std::size_t i = 0; i < N; ++i) {
    const Leaf& l = leaves[i];
    refs[i] = {&l.lo, &l.hi};
    const bool placed = in_region[i] && !overlapped[i];
    if (!in_region[i]) {
      ++r.outside_domain;
      note(r, "box " + std::to_string(i) + " is not inside the region");
    }
    if (placed && unmet[i] && verdict_ok[i])
      claim_fails("box " + std::to_string(i) + ": not proven again: " + claim_names(unmet[i]) + " (its own r bounds [" +
                  num(l.r_lower) + ", " + num(l.r_upper) +
                  "], or a headline r_upper_bound, metric, b_u, b_w or certified-set bound it must respect)");
    if (l.claim == 0) {
      ++r.undecided;
      double w = 0;
      for (int k : axes) {
        const double W = dom.hi[k] - dom.lo[k];
        if ((l.hi[k] - l.lo[k]) / W > min_width) w = 1;
      }
      if (w > 0) splittable_left = true;
      double cs = 0, vs = 0;
      if (l.has_cut) {
        ++r.cuts_claimed;
        if (!l.cuts.empty()) cut_shares(l.cuts, l.lo, l.hi, cs, vs);
        vs = std::min(vs, 1 - cs);
        const bool ok = placed && !l.cuts.empty() && l.claimed_cs <= cs + 1e-12 && l.claimed_vs <= vs + 1e-12;
        if (ok) {
          ++r.cuts_confirmed;
        } else {
          cs = vs = 0;
          if (placed) note(r, "box " + std::to_string(i) + ": its cut is not proven again");
        }
      }
      double v = 1;
      for (int k : axes) v *= l.hi[k] - l.lo[k];
      if (placed) {
        cut_cs += cs * v / region_volume, cut_vs += vs * v / region_volume;
        claimed_cut_cs += l.claimed_cs * v / region_volume, claimed_cut_vs += l.claimed_vs * v / region_volume;
      }
      if (!(cs + vs >= 1)) settled_undecided = false;
      continue;
    }
    const bool ok = placed && verdict_ok[i];
    if (l.claim == 1) {
      ++r.certified_claimed;
      if (ok) ++r.certified_confirmed, cls[i] = 0;
      else if (placed) note(r, "box " + std::to_string(i) + " is not certified again");
    } else {
      ++r.violated_claimed;
      if (ok) ++r.violated_confirmed, cls[i] = 1;
      else if (placed) note(r, "box " + std::to_string(i) + " is not proven violated again");
    }
  }

  // Coverage, exactly: the leaves (inside the region, no two overlapping) add up
  // to the region's volume.
  const VolumeTally tally = tally_volumes(cells, refs, cls, 3, axes);
  r.covers_region = tally.total_vs_reference == 0 && r.outside_domain == 0 && r.overlapping_pairs == 0;
  if (tally.total_vs_reference < 0)
    note(r, "the boxes do not cover the region: their volumes add up to less than its volume (a gap)");
  if (tally.total_vs_reference > 0) note(r, "the boxes' volumes add up to more than the region's");
  r.certified_fraction_of_region = tally.fraction[0] + cut_cs;
  r.violated_fraction_of_region = tally.fraction[1] + cut_vs;
  r.certified_volume_fraction_of_domain = r.certified_fraction_of_region * region_fraction;
  r.violated_volume_fraction_of_domain = r.violated_fraction_of_region * region_fraction;

  // The headline fractions. Sums of N volumes in floating point are within
  // about N units in the last place of the exact ones.
  const double tol = 1e-12 + (static_cast<double>(N) + 64) * 4.5e-16;
  const double cert = r.certified_fraction_of_region, viol = r.violated_fraction_of_region;
  const double und = std::max(0.0, 1 - cert - viol);
  const double c_cert = claimed(root, "certified_fraction", 0.0);
  const double c_viol = claimed(root, "violated_fraction", 0.0);
  const double c_und = claimed(root, "undecided_fraction", 1.0);
  r.claimed_certified_fraction = c_cert;
  const bool all_cert = r.covers_region && tally.empty[1] && tally.empty[2];
  const bool all_viol = r.covers_region && tally.empty[0] && tally.empty[2];
  const bool none_undecided = r.covers_region && settled_undecided && cut_cs + cut_vs >= 0 &&
                              r.cuts_confirmed == r.cuts_claimed && [&] {
                                for (std::size_t i = 0; i < N; ++i)
                                  if (cls[i] == 2 && leaves[i].claim != 0) return false;
                                return true;
                              }();
  if (!(c_cert <= cert + tol) || (c_cert >= 1 && !all_cert))
    claim_fails("certified_fraction: claimed " + num(c_cert) + ", proven again " + num(cert));
  if (!(c_viol <= viol + tol) || (c_viol >= 1 && !all_viol))
    claim_fails("violated_fraction: claimed " + num(c_viol) + ", proven again " + num(viol));
  if (!(c_und >= und - tol) || (c_und <= 0 && !none_undecided))
    claim_fails("undecided_fraction: claimed " + num(c_und) + ", recomputed " + num(und));
  if (!(std::fabs(c_cert + c_viol + c_und - 1) <= tol))
    claim_fails("the claimed fractions add up to " + num(c_cert + c_viol + c_und) + ", not 1");
  if (!(claimed(root, "cut_certified_fraction", 0.0) <= cut_cs + tol))
    claim_fails("cut_certified_fraction: claimed " + num(claimed(root, "cut_certified_fraction", 0.0)) +
                ", proven again " + num(cut_cs));
  if (!(claimed(root, "cut_violated_fraction", 0.0) <= cut_vs + tol))
    claim_fails("cut_violated_fraction: claimed " + num(claimed(root, "cut_violated_fraction", 0.0)) +
                ", proven again " + num(cut_vs));
  (void)claimed_cut_cs, (void)claimed_cut_vs;
  if (const auto s = root.find("stop_reason")) {
    const std::string why = s->string();
    if (why == "complete" && splittable_left)
      claim_fails("stop_reason: claimed complete, yet an undecided box is wider than min_width " + num(min_width) +
                  " and would have been split");
    else if (why != "complete" && why != "max_boxes" && why != "time_limit")
      s->fail("expected complete, max_boxes or time_limit, found \"" + why + "\"", kFix);
  }

  // The counterexample: proven at the point (an interval evaluation there), or
  // by a confirmed violated leaf that holds it.
  if (const auto ce = root.find("counterexample")) {
    Eigen::VectorXd z(dim);
    z << ce->at("x").vector(model.n), ce->at("u").vector(model.m), ce->at("udot").vector(model.m);
    const double c_r = ce->at("r_lower_bound").number();
    bool ok = index.cell_holding(z, z) >= 0;
    if (ok) {
      const ResidualEnclosure e = enclose_residual(model, z, z, opts);
      ok = e.r_lower > 0 && e.r_lower >= c_r;
      BoundClaims t;
      t.r_lower = std::max(c_r, 0.0);
      t.r_lower_strict = !(c_r > 0);
      for (std::size_t i = 0; i < N && !ok; ++i)
        if (cls[i] == 1 && inside(leaves[i].lo, leaves[i].hi, z, z))
          ok = prove_claims(model, dom, leaves[i].lo, leaves[i].hi, leaves[i].forms_lo, leaves[i].forms_hi, opts, t,
                            opt.split_depth) == 0;
    }
    if (!ok)
      claim_fails("counterexample: r >= " + num(c_r) + " > 0 is not proven at the point, or it lies outside the region");
  } else if (!tally.empty[1]) {
    claim_fails("counterexample: null, yet violated boxes are proven (every violated verdict comes with a proven point)");
  }

  r.confirmed = r.certified_confirmed == r.certified_claimed && r.violated_confirmed == r.violated_claimed &&
                r.cuts_confirmed == r.cuts_claimed && r.covers_region && r.claims_failed == 0;
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

nlohmann::json recheck_json(const RecheckResult& r) {
  return {{"format", "asnde-recheck/1"},
          {"certificate", r.file},
          {"confirmed", r.confirmed},
          {"boxes", r.boxes},
          {"domain_from_certificate", r.domain_from_certificate},
          {"certified", {{"claimed", r.certified_claimed}, {"confirmed", r.certified_confirmed}}},
          {"violated", {{"claimed", r.violated_claimed}, {"confirmed", r.violated_confirmed}}},
          {"undecided", r.undecided},
          {"cuts", {{"claimed", r.cuts_claimed}, {"confirmed", r.cuts_confirmed}}},
          {"outside_domain", r.outside_domain},
          {"overlapping_pairs", r.overlapping_pairs},
          {"covers_region", r.covers_region},
          {"claims_failed", r.claims_failed},
          {"certified_fraction_of_region", r.certified_fraction_of_region},
          {"violated_fraction_of_region", r.violated_fraction_of_region},
          {"certified_volume_fraction_of_domain", r.certified_volume_fraction_of_domain},
          {"violated_volume_fraction_of_domain", r.violated_volume_fraction_of_domain},
          {"claimed_certified_fraction_of_region", r.claimed_certified_fraction},
          {"problems", r.problems},
          {"wall_time_s", r.wall_s}};
}

std::string recheck_summary(const RecheckResult& r) {
  std::ostringstream o;
  o.precision(6);
  o << r.file << ": " << (r.confirmed ? "confirmed" : "NOT confirmed") << "; " << r.boxes << " boxes, certified "
    << r.certified_confirmed << "/" << r.certified_claimed << " confirmed (" << 100 * r.certified_fraction_of_region
    << "% of the region), violated " << r.violated_confirmed << "/" << r.violated_claimed << " confirmed ("
    << 100 * r.violated_fraction_of_region << "% of the region), " << r.undecided << " undecided";
  if (r.cuts_claimed) o << " (cuts " << r.cuts_confirmed << "/" << r.cuts_claimed << " confirmed)";
  if (r.outside_domain) o << ", " << r.outside_domain << " outside the region";
  if (r.overlapping_pairs) o << ", " << r.overlapping_pairs << " overlapping pairs";
  if (!r.covers_region) o << ", the boxes do not cover the region exactly";
  if (r.claims_failed) o << ", " << r.claims_failed << " claims not proven again";
  if (r.domain_from_certificate) o << "; on the box the certificate states (given with --domain), not the checkpoint's domain";
  o << "\n";
  for (const std::string& p : r.problems) o << "  " << p << "\n";
  return o.str();
}

}  // namespace asnde
