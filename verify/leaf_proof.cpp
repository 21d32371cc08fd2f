#include "verify/leaf_proof.hpp"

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

struct Prover {
  const Model& model;
  const Box& domain;
  EvalOptions options;
  const BoundClaims& claims;
  std::optional<LongBoxForms> forms;  // of the forms box, made when first needed
  const Eigen::VectorXd* forms_lo = nullptr;
  const Eigen::VectorXd* forms_hi = nullptr;

  BoxBounds bound(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, unsigned& u) {
    BoxBounds b = bound_box(model, lo, hi, Bounder::kBest, options);
    u = unmet_claims(b, claims);
    if (u && affine_supported(model)) {
      b = tightest(b, affine_box_bounds(model, lo, hi, options));
      u = unmet_claims(b, claims);
    }
    if (u && forms_lo && affine_supported(model) && holds(domain, *forms_lo, *forms_hi, lo, hi)) {
      if (!forms) forms.emplace(model, *forms_lo, *forms_hi, options);
      // The forms box's own bounds hold on the leaf too (the run inherits them).
      b = tightest(tightest(b, forms->sub_box_bounds(lo, hi, BoxBounds{})), forms->bounds());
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
    ok = ok && LongBoxForms(model, c.forms_lo, c.forms_hi, options).confirms(c);
  }
  return ok;
}

BoxBounds bound_again(const Model& model, const Box& domain, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                      const Eigen::VectorXd& forms_lo, const Eigen::VectorXd& forms_hi, EvalOptions options,
                      const BoundClaims& claims) {
  Prover p{model, domain, options, claims, std::nullopt};
  if (forms_lo.size() == lo.size() && forms_hi.size() == lo.size()) p.forms_lo = &forms_lo, p.forms_hi = &forms_hi;
  unsigned u = 0;
  return p.bound(lo, hi, u);
}

unsigned prove_claims(const Model& model, const Box& domain, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                      const Eigen::VectorXd& forms_lo, const Eigen::VectorXd& forms_hi, EvalOptions options,
                      const BoundClaims& claims, int depth) {
  Prover p{model, domain, options, claims, std::nullopt};
  if (forms_lo.size() == lo.size() && forms_hi.size() == lo.size()) p.forms_lo = &forms_lo, p.forms_hi = &forms_hi;
  return p.run(lo, hi, depth);
}

}  // namespace asnde
