#include "verify/leaf_proof.hpp"

#include <cstdint>

#include <optional>

#include "verify/affine_bounds.hpp"
#include "verify/branch_and_bound.hpp"
#include "verify/residual_bounds.hpp"

namespace asnde {

BoundClaims BoundClaims::of(const BoxBounds& b) {
  BoundClaims c;
  c.r_upper = b.r_upper;
  c.r_lower = b.r_lower;
  c.eig_min = b.metric_eig_min_lower;
  c.eig_max = b.metric_eig_max_upper;
  c.b_u = b.b_u_upper;
  c.b_w = b.b_w_upper;
  return c;
}

unsigned unmet_claims(const BoxBounds& b, const BoundClaims& c) {
  unsigned u = 0;
  // Written so that a NaN bound (or claim) proves nothing.
  if (c.r_upper < BoundClaims::kInf && !(b.r_upper <= c.r_upper)) u |= kClaimRUpper;
  if (c.r_lower > -BoundClaims::kInf || c.r_lower_strict)
    if (!(c.r_lower_strict ? b.r_lower > c.r_lower : b.r_lower >= c.r_lower)) u |= kClaimRLower;
  if (c.eig_min > -BoundClaims::kInf && !(b.metric_eig_min_lower >= c.eig_min)) u |= kClaimEigMin;
  if (c.eig_max < BoundClaims::kInf && !(b.metric_eig_max_upper <= c.eig_max)) u |= kClaimEigMax;
  if (c.b_u < BoundClaims::kInf && !(b.b_u_upper <= c.b_u)) u |= kClaimBu;
  if (c.b_w < BoundClaims::kInf && !(b.b_w_upper <= c.b_w)) u |= kClaimBw;
  return u;
}

std::string claim_names(unsigned mask) {
  static const char* names[] = {"r_upper", "r_lower", "metric_eig_min_lower", "metric_eig_max_upper", "b_u_upper",
                                "b_w_upper"};
  std::string s;
  for (int k = 0; k < 6; ++k)
    if (mask & (1u << k)) s += (s.empty() ? "" : ", ") + std::string(names[k]);
  return s;
}

namespace {

bool holds(const Box& domain, const Eigen::VectorXd& flo, const Eigen::VectorXd& fhi, const Eigen::VectorXd& lo,
           const Eigen::VectorXd& hi) {
  if (flo.size() != lo.size() || fhi.size() != lo.size() || domain.size() != lo.size()) return false;
  for (Eigen::Index q = 0; q < lo.size(); ++q)
    if (!(domain.lo[q] <= flo[q] && flo[q] <= lo[q] && lo[q] <= hi[q] && hi[q] <= fhi[q] && fhi[q] <= domain.hi[q]))
      return false;
  return true;
}

// The forms of the last few forms boxes this thread proved leaves or cuts from,
// and their bounds over the whole forms box: a bounded box's kids and udot
// pieces are consecutive leaves sharing one forms box (and an undecided leaf's
// cut often comes from another), so one network evaluation serves them all, as
// in the run that made them.
struct CachedForms {
  const Model* model = nullptr;
  Eigen::VectorXd lo, hi;
  EvalOptions options;
  std::optional<LongBoxForms> forms;
  BoxBounds whole;
  std::uint64_t used = 0;
  bool same(const Model& m, const Eigen::VectorXd& l, const Eigen::VectorXd& h, const EvalOptions& o) const {
    const BounderOptions& a = options.bounder;
    const BounderOptions& b = o.bounder;
    return forms && model == &m && lo.size() == l.size() && (lo.array() == l.array()).all() &&
           (hi.array() == h.array()).all() && options.drop_dMdu_udot == o.drop_dMdu_udot &&
           a.fresh_symbols == b.fresh_symbols && a.fresh_symbol_budget == b.fresh_symbol_budget &&
           a.carry_fresh_symbols == b.carry_fresh_symbols && a.second_order == b.second_order &&
           a.third_order_inputs == b.third_order_inputs && a.eigen_frame == b.eigen_frame;
  }
};
struct FormsCache {
  CachedForms entries[4];
  std::uint64_t clock = 0;
};
thread_local FormsCache t_forms_cache;

// The forms of [lo, hi] from this thread's cache (least recently used entry replaced).
const CachedForms& cached_forms(const Model& model, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                                const EvalOptions& options) {
  FormsCache& c = t_forms_cache;
  CachedForms* victim = &c.entries[0];
  for (CachedForms& e : c.entries) {
    if (e.same(model, lo, hi, options)) {
      e.used = ++c.clock;
      return e;
    }
    if (e.used < victim->used) victim = &e;
  }
  victim->forms.reset();
  victim->model = &model;
  victim->lo = lo;
  victim->hi = hi;
  victim->options = options;
  victim->forms.emplace(model, lo, hi, options);
  victim->whole = victim->forms->bounds();
  victim->used = ++c.clock;
  return *victim;
}

struct Prover {
  const Model& model;
  const Box& domain;
  EvalOptions options;
  const BoundClaims& claims;
  const Eigen::VectorXd* forms_lo = nullptr;
  const Eigen::VectorXd* forms_hi = nullptr;

  // The forms box's forms restricted to [lo, hi], and its own bounds.
  BoxBounds from_forms(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) {
    const CachedForms& f = cached_forms(model, *forms_lo, *forms_hi, options);
    return tightest(f.forms->sub_box_bounds(lo, hi, BoxBounds{}), f.whole);
  }

  BoxBounds bound(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, unsigned& u) {
    const bool have_forms = forms_lo && affine_supported(model) && holds(domain, *forms_lo, *forms_hi, lo, hi);
    BoxBounds b;
    if (have_forms) {
      // A leaf decided from its forms box is proven from it first (the cheap way).
      b = from_forms(lo, hi);
      u = unmet_claims(b, claims);
      if (!u) return b;
    }
    b = tightest(b, bound_box(model, lo, hi, Bounder::kBest, options));
    u = unmet_claims(b, claims);
    if (u && affine_supported(model)) {
      b = tightest(b, affine_box_bounds(model, lo, hi, options));
      u = unmet_claims(b, claims);
    }
    return b;
  }

  // Whether an r claim is false at the box's centre (proven by an interval
  // evaluation there): no subdivision can prove it then.
  bool hopeless(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, unsigned u) {
    if (!(u & (kClaimRUpper | kClaimRLower))) return false;
    const Eigen::VectorXd c = 0.5 * (lo + hi);
    const ResidualEnclosure e = enclose_residual(model, c, c, options);
    return ((u & kClaimRUpper) && e.r_lower > claims.r_upper) ||
           ((u & kClaimRLower) && (claims.r_lower_strict ? e.r_upper <= claims.r_lower : e.r_upper < claims.r_lower));
  }

  // Depth first; stops at the first part that cannot be proven.
  unsigned run(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, int depth) {
    unsigned u = 0;
    bound(lo, hi, u);
    if (!u || depth <= 0 || hopeless(lo, hi, u)) return u;
    int axis = -1;
    double top = 0;
    for (Eigen::Index k = 0; k < lo.size(); ++k) {
      const double W = domain.hi[k] - domain.lo[k];
      const double w = W > 0 ? (hi[k] - lo[k]) / W : 0;
      if (w > top) top = w, axis = static_cast<int>(k);
    }
    if (axis < 0) return u;
    const double mid = 0.5 * (lo[axis] + hi[axis]);
    if (!(mid > lo[axis] && mid < hi[axis])) return u;
    Eigen::VectorXd h1 = hi, l2 = lo;
    h1[axis] = mid;
    l2[axis] = mid;
    const unsigned first = run(lo, h1, depth - 1);
    return first ? first : run(l2, hi, depth - 1);
  }
};

}  // namespace

bool confirm_cut_slices(const Model& model, const Box& domain, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                        const CutSlices& cuts, EvalOptions options) {
  const int dim = model.point_dim();
  bool ok = !cuts.empty() && affine_supported(model);
  for (std::size_t a = 0; ok && a < cuts.size(); ++a) {
    const FormsCut& c = cuts[a];
    const int hdim = static_cast<int>(c.h.size());
    ok = c.forms_lo.size() == dim && c.forms_hi.size() == dim && (hdim == dim || hdim == model.n + model.m);
    for (int q = 0; ok && q < dim; ++q)
      ok = domain.lo[q] <= c.forms_lo[q] && c.forms_lo[q] <= c.forms_hi[q] && c.forms_hi[q] <= domain.hi[q];
    if (hdim == dim) ok = ok && cuts.size() == 1;
    for (int q = 0; ok && q < hdim; ++q) ok = c.forms_lo[q] <= lo[q] && hi[q] <= c.forms_hi[q];
    for (std::size_t b = 0; ok && b < a; ++b) {
      bool apart = false;
      for (int q = model.n + model.m; q < dim && !apart; ++q)
        apart = hi[q] > lo[q] && !(cuts[b].forms_lo[q] < c.forms_hi[q] && c.forms_lo[q] < cuts[b].forms_hi[q]);
      ok = apart;
    }
    ok = ok && cached_forms(model, c.forms_lo, c.forms_hi, options).forms->confirms(c);
  }
  return ok;
}

BoxBounds bound_again(const Model& model, const Box& domain, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                      const Eigen::VectorXd& forms_lo, const Eigen::VectorXd& forms_hi, EvalOptions options,
                      const BoundClaims& claims) {
  Prover p{model, domain, options, claims};
  if (forms_lo.size() == lo.size() && forms_hi.size() == lo.size()) p.forms_lo = &forms_lo, p.forms_hi = &forms_hi;
  unsigned u = 0;
  return p.bound(lo, hi, u);
}

unsigned prove_claims(const Model& model, const Box& domain, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                      const Eigen::VectorXd& forms_lo, const Eigen::VectorXd& forms_hi, EvalOptions options,
                      const BoundClaims& claims, int depth) {
  Prover p{model, domain, options, claims};
  if (forms_lo.size() == lo.size() && forms_hi.size() == lo.size()) p.forms_lo = &forms_lo, p.forms_hi = &forms_hi;
  return p.run(lo, hi, depth);
}

}  // namespace asnde
