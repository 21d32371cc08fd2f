#include "verify/recheck.hpp"

#include "verify/affine_bounds.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <limits>
#include <numeric>
#include <sstream>

#include "models/error.hpp"
#include "models/json_source.hpp"
#include "verify/branch_and_bound.hpp"

namespace asnde {

namespace {

// Whether the box [lo, hi] (lo <= hi) lies in [mlo, mhi] and that in [olo, ohi]
// (coordinate by coordinate; NaN fails).
bool nested(const Eigen::VectorXd& olo, const Eigen::VectorXd& ohi, const Eigen::VectorXd& mlo,
            const Eigen::VectorXd& mhi, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) {
  if (mlo.size() != lo.size() || mhi.size() != lo.size() || olo.size() != lo.size() || ohi.size() != lo.size())
    return false;
  for (Eigen::Index q = 0; q < lo.size(); ++q)
    if (!(olo[q] <= mlo[q] && mlo[q] <= lo[q] && lo[q] <= hi[q] && hi[q] <= mhi[q] && mhi[q] <= ohi[q])) return false;
  return true;
}

Eigen::VectorXd read_vector(const nlohmann::json& j, const std::string& file, const std::string& where, int dim) {
  if (!j.is_array() || static_cast<int>(j.size()) != dim)
    throw InputError(file, where, "expected an array of " + std::to_string(dim) + " numbers",
                     "give a certificate written by `asnde-audit verify --boxes` for this checkpoint");
  Eigen::VectorXd v(dim);
  for (int k = 0; k < dim; ++k) {
    if (!j[static_cast<std::size_t>(k)].is_number())
      throw InputError(file, where + "/" + std::to_string(k), "expected a number", "");
    v[k] = j[static_cast<std::size_t>(k)].get<double>();
  }
  return v;
}

void note(RecheckResult& r, const std::string& s) {
  if (r.problems.size() < 20) r.problems.push_back(s);
}

}  // namespace

RecheckResult recheck_certificate(const Model& model, const std::string& file) {
  const auto t0 = std::chrono::steady_clock::now();
  const nlohmann::json doc = parse_json_file(file);
  RecheckResult r;
  r.file = file;
  if (!doc.is_object() || doc.value("format", "") != "asnde-cert/1")
    throw InputError(file, "/format", "expected \"asnde-cert/1\"", "give a certificate written by `asnde-audit verify`");
  if (!doc.contains("boxes"))
    throw InputError(file, "/boxes", "the certificate lists no boxes", "run `asnde-audit verify` with --boxes");
  const std::string sha = doc.contains("checkpoint") && doc["checkpoint"].is_object()
                              ? doc["checkpoint"].value("sha256", "")
                              : "";
  if (sha != model.sha256)
    throw InputError(file, "/checkpoint/sha256", "the certificate was made for another checkpoint (" + sha + ")",
                     "recheck with the checkpoint it was made for");
  bool drop = false;
  if (doc.contains("settings") && doc["settings"].is_object()) drop = doc["settings"].value("drop_dMdu_udot", false);
  // The bounder's order as the run that made the certificate had it (older
  // certificates, without the key, were made by the first-order one): its
  // forms are the ones a cut or a parent-forms box was proven from.
  bool order2 = false;
  if (doc.contains("settings") && doc["settings"].is_object() && doc["settings"].contains("second_order")) {
    const nlohmann::json& v = doc["settings"]["second_order"];
    if (!v.is_boolean()) throw InputError(file, "/settings/second_order", "expected true or false", "");
    order2 = v.get<bool>();
  }
  struct RestoreOrder {
    bool was = second_order();
    ~RestoreOrder() { set_second_order(was); }
  } restore;
  set_second_order(order2);
  r.claimed_certified_fraction = doc.value("certified_fraction", 0.0);
  const int dim = model.point_dim();
  const Box dom = model.domain.joint();
  const nlohmann::json& boxes = doc["boxes"];
  if (!boxes.is_array()) throw InputError(file, "/boxes", "expected an array", "");
  const std::size_t N = boxes.size();
  std::vector<Eigen::VectorXd> lo(N), hi(N);
  std::vector<int> claim(N);  // 0 undecided, 1 certified, 2 violated
  std::vector<Eigen::VectorXd> forms_lo(N), forms_hi(N);  // the box whose forms decided it, if any
  std::vector<CutSlices> cuts(N);                          // an undecided box's cuts, if any
  std::vector<double> claimed_cert_share(N, 0.0), claimed_viol_share(N, 0.0);
  for (std::size_t i = 0; i < N; ++i) {
    const std::string where = "/boxes/" + std::to_string(i);
    const nlohmann::json& b = boxes[i];
    if (!b.is_object()) throw InputError(file, where, "expected an object with lo, hi, verdict", "");
    lo[i] = read_vector(b.value("lo", nlohmann::json()), file, where + "/lo", dim);
    hi[i] = read_vector(b.value("hi", nlohmann::json()), file, where + "/hi", dim);
    const std::string v = b.value("verdict", "");
    if (v == "certified") claim[i] = 1;
    else if (v == "violated") claim[i] = 2;
    else if (v == "undecided") claim[i] = 0;
    else throw InputError(file, where + "/verdict", "expected certified, violated or undecided, found \"" + v + "\"", "");
    for (int k = 0; k < dim; ++k)
      if (!(lo[i][k] <= hi[i][k]))
        throw InputError(file, where, "a box with lo > hi on coordinate " + std::to_string(k), "");
    if (b.contains("forms_box")) {
      const nlohmann::json& f = b["forms_box"];
      if (!f.is_object())
        throw InputError(file, where + "/forms_box", "expected an object with lo, hi",
                         "give a certificate written by `asnde-audit verify --boxes`");
      forms_lo[i] = read_vector(f.value("lo", nlohmann::json()), file, where + "/forms_box/lo", dim);
      forms_hi[i] = read_vector(f.value("hi", nlohmann::json()), file, where + "/forms_box/hi", dim);
    }
    if (b.contains("cut")) {
      const nlohmann::json& c = b["cut"];
      const std::string cw = where + "/cut";
      const std::string fix = "give a certificate written by `asnde-audit verify --boxes`";
      // {slices: [...], shares}, or (certificates before slices) one slice with the shares.
      const bool one = c.is_object() && c.contains("forms_box");
      if (!c.is_object() || (!one && !(c.contains("slices") && c["slices"].is_array())))
        throw InputError(file, cw, "expected an object with slices (forms_box, normal, certified_below, violated_above), certified_share, violated_share", fix);
      const nlohmann::json slices = one ? nlohmann::json::array({c}) : c["slices"];
      for (std::size_t q = 0; q < slices.size(); ++q) {
        const nlohmann::json& sl = slices[q];
        const std::string sw = one ? cw : cw + "/slices/" + std::to_string(q);
        if (!sl.is_object() || !sl.contains("forms_box") || !sl["forms_box"].is_object())
          throw InputError(file, sw, "expected an object with forms_box, normal, certified_below, violated_above", fix);
        FormsCut k;
        k.forms_lo = read_vector(sl["forms_box"].value("lo", nlohmann::json()), file, sw + "/forms_box/lo", dim);
        k.forms_hi = read_vector(sl["forms_box"].value("hi", nlohmann::json()), file, sw + "/forms_box/hi", dim);
        // A joint cut's normal is over (x, u, udot), a sliced cut's over (x, u).
        const nlohmann::json& nj = sl.value("normal", nlohmann::json());
        const int hdim = nj.is_array() && static_cast<int>(nj.size()) == dim ? dim : model.n + model.m;
        const Eigen::VectorXd h = read_vector(nj, file, sw + "/normal", hdim);
        k.h.assign(h.data(), h.data() + h.size());
        auto threshold = [&](const char* key, double none) {
          const nlohmann::json& t = sl.value(key, nlohmann::json());
          if (t.is_null()) return none;
          if (!t.is_number()) throw InputError(file, sw + "/" + key, "expected a number or null", fix);
          return t.get<double>();
        };
        k.certified_below = threshold("certified_below", -std::numeric_limits<double>::infinity());
        k.violated_above = threshold("violated_above", std::numeric_limits<double>::infinity());
        cuts[i].push_back(std::move(k));
      }
      claimed_cert_share[i] = c.value("certified_share", 0.0);
      claimed_viol_share[i] = c.value("violated_share", 0.0);
    }
  }
  r.boxes = N;

  // Every box inside the domain.
  std::vector<char> inside(N, 1);
  for (std::size_t i = 0; i < N; ++i)
    for (int k = 0; k < dim; ++k)
      if (lo[i][k] < dom.lo[k] || hi[i][k] > dom.hi[k]) inside[i] = 0;

  // No two boxes overlap in their interiors: a sweep along the axis where boxes
  // are narrowest on average.
  int axis = 0;
  double best = std::numeric_limits<double>::infinity();
  for (int k = 0; k < dim; ++k) {
    double w = 0;
    for (std::size_t i = 0; i < N; ++i) w += hi[i][k] - lo[i][k];
    const double W = dom.hi[k] - dom.lo[k];
    if (W > 0 && w / W < best) best = w / W, axis = k;
  }
  std::vector<std::size_t> order(N);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return lo[a][axis] < lo[b][axis] || (lo[a][axis] == lo[b][axis] && a < b);
  });
  std::vector<char> overlapped(N, 0);
  for (std::size_t p = 0; p < N; ++p) {
    const std::size_t i = order[p];
    for (std::size_t q = p + 1; q < N; ++q) {
      const std::size_t j = order[q];
      if (!(lo[j][axis] < hi[i][axis])) break;
      bool overlap = true;
      for (int k = 0; k < dim && overlap; ++k) overlap = lo[i][k] < hi[j][k] && lo[j][k] < hi[i][k];
      if (overlap) {
        ++r.overlapping_pairs;
        overlapped[i] = overlapped[j] = 1;
        note(r, "boxes " + std::to_string(i) + " and " + std::to_string(j) + " overlap");
      }
    }
  }

  // Bound every decided box again.
  std::vector<BoxBounds> bounds(N);
  const EvalOptions opts{drop};
#pragma omp parallel for schedule(dynamic, 16)
  for (long i = 0; i < static_cast<long>(N); ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    if (claim[k] == 0) {
      // A cut: each slice's forms box lies in the domain, holds the box's (x, u)
      // (a joint cut's: the whole box, and it is the only slice) and proves both
      // parts; no two slices share volume of the box (some udot coordinate of
      // positive width in the box along which their ranges share no interior).
      // Any slice that fails voids them all.
      CutSlices& cs = cuts[k];
      bool ok = !cs.empty() && affine_supported(model);
      for (std::size_t a = 0; ok && a < cs.size(); ++a) {
        const FormsCut& c = cs[a];
        const int hdim = static_cast<int>(c.h.size());
        ok = nested(dom.lo, dom.hi, c.forms_lo, c.forms_hi, c.forms_lo, c.forms_hi);  // in the domain
        if (hdim == dim) ok = ok && cs.size() == 1;
        for (int q = 0; ok && q < hdim; ++q) ok = c.forms_lo[q] <= lo[k][q] && hi[k][q] <= c.forms_hi[q];
        for (std::size_t b2 = 0; ok && b2 < a; ++b2) {
          bool apart = false;
          for (int q = model.n + model.m; q < dim && !apart; ++q)
            apart = hi[k][q] > lo[k][q] && !(cs[b2].forms_lo[q] < c.forms_hi[q] && c.forms_lo[q] < cs[b2].forms_hi[q]);
          ok = apart;
        }
        ok = ok && LongBoxForms(model, c.forms_lo, c.forms_hi, opts).confirms(c);
      }
      if (!ok) cs.clear();
      continue;
    }
    bounds[k] = bound_box(model, lo[k], hi[k], Bounder::kBest, opts);
    // A certificate from a run with the folded bounder (--fold-fresh-symbols, or
    // an older version) may hold a box only that bounder decides: try it too.
    const bool confirmed = claim[k] == 1 ? bounds[k].r_upper <= 0 : bounds[k].r_lower > 0;
    if (!confirmed && affine_supported(model))
      bounds[k] = tightest(bounds[k], affine_box_bounds(model, lo[k], hi[k], opts));
    // A box decided by the forms of a box that contains it (parent forms): those
    // forms, restricted to it. Sound for any box inside the domain that holds it.
    const bool again = claim[k] == 1 ? bounds[k].r_upper <= 0 : bounds[k].r_lower > 0;
    if (!again && forms_lo[k].size() == dim && affine_supported(model)) {
      if (nested(dom.lo, dom.hi, forms_lo[k], forms_hi[k], lo[k], hi[k]))
        bounds[k] = tightest(bounds[k], LongBoxForms(model, forms_lo[k], forms_hi[k], opts)
                                            .sub_box_bounds(lo[k], hi[k], BoxBounds{}));
    }
  }
  double dom_vol = 1;
  for (int k = 0; k < dim; ++k) dom_vol *= dom.hi[k] - dom.lo[k];
  for (std::size_t i = 0; i < N; ++i) {
    double vol = 1;
    for (int k = 0; k < dim; ++k) vol *= hi[i][k] - lo[i][k];
    if (!inside[i]) {
      ++r.outside_domain;
      note(r, "box " + std::to_string(i) + " is not inside the domain");
    }
    if (claim[i] == 0) {
      ++r.undecided;
      if (claimed_cert_share[i] > 0 || claimed_viol_share[i] > 0) {
        ++r.cuts_claimed;
        double cs = 0, vs = 0;
        if (!cuts[i].empty()) cut_shares(cuts[i], lo[i], hi[i], cs, vs);
        // The shares recomputed here; the claimed ones may not exceed them.
        const bool ok = inside[i] && !overlapped[i] && !cuts[i].empty() && claimed_cert_share[i] <= cs + 1e-12 &&
                        claimed_viol_share[i] <= vs + 1e-12;
        if (ok) {
          ++r.cuts_confirmed;
          r.certified_volume_fraction_of_domain += claimed_cert_share[i] * vol / dom_vol;
          r.violated_volume_fraction_of_domain += claimed_viol_share[i] * vol / dom_vol;
        } else if (inside[i] && !overlapped[i]) {
          note(r, "box " + std::to_string(i) + ": its cut is not proven again");
        }
      }
      continue;
    }
    const bool ok = inside[i] && !overlapped[i] &&
                    (claim[i] == 1 ? bounds[i].r_upper <= 0 : bounds[i].r_lower > 0);
    if (claim[i] == 1) {
      ++r.certified_claimed;
      if (ok) ++r.certified_confirmed, r.certified_volume_fraction_of_domain += vol / dom_vol;
      else if (inside[i] && !overlapped[i]) note(r, "box " + std::to_string(i) + " is not certified again (r <= " + std::to_string(bounds[i].r_upper) + ")");
    } else {
      ++r.violated_claimed;
      if (ok) ++r.violated_confirmed, r.violated_volume_fraction_of_domain += vol / dom_vol;
      else if (inside[i] && !overlapped[i]) note(r, "box " + std::to_string(i) + " is not proven violated again (r >= " + std::to_string(bounds[i].r_lower) + ")");
    }
  }
  r.confirmed = r.certified_confirmed == r.certified_claimed && r.violated_confirmed == r.violated_claimed &&
                r.cuts_confirmed == r.cuts_claimed &&
                r.outside_domain == 0 && r.overlapping_pairs == 0;
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

nlohmann::json recheck_json(const RecheckResult& r) {
  return {{"format", "asnde-recheck/1"},
          {"certificate", r.file},
          {"confirmed", r.confirmed},
          {"boxes", r.boxes},
          {"certified", {{"claimed", r.certified_claimed}, {"confirmed", r.certified_confirmed}}},
          {"violated", {{"claimed", r.violated_claimed}, {"confirmed", r.violated_confirmed}}},
          {"undecided", r.undecided},
          {"cuts", {{"claimed", r.cuts_claimed}, {"confirmed", r.cuts_confirmed}}},
          {"outside_domain", r.outside_domain},
          {"overlapping_pairs", r.overlapping_pairs},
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
    << r.certified_confirmed << "/" << r.certified_claimed << " confirmed (" << 100 * r.certified_volume_fraction_of_domain
    << "% of the domain), violated " << r.violated_confirmed << "/" << r.violated_claimed << " confirmed ("
    << 100 * r.violated_volume_fraction_of_domain << "% of the domain), " << r.undecided << " undecided";
  if (r.cuts_claimed) o << " (cuts " << r.cuts_confirmed << "/" << r.cuts_claimed << " confirmed)";
  if (r.outside_domain) o << ", " << r.outside_domain << " outside the domain";
  if (r.overlapping_pairs) o << ", " << r.overlapping_pairs << " overlapping pairs";
  o << "\n";
  for (const std::string& p : r.problems) o << "  " << p << "\n";
  return o.str();
}

}  // namespace asnde
