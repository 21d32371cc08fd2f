// LongBoxForms: one evaluation of the networks on long forms over a box, its
// bounds with udot at the vertices, the bounds of its sub-boxes from the
// restricted forms, and the splitter's scores.
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "models/error.hpp"
#include "verify/affine_bounds_detail.hpp"

namespace asnde {
namespace {
using affine_detail::kU;
using affine_detail::up;
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

namespace {

bool udot_at_vertices(const Model& model, const EvalOptions& options) {
  return model.m > 0 && model.m <= kMaxUdotVertexInputs && !options.drop_dMdu_udot && model.metric.is_network();
}

// Adds `part` to t's first nu entries in proportion to width_k x weights_k.
void share_by_weighted_width(Eigen::VectorXd& t, double part, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                             Eigen::Index nu, const Eigen::VectorXd& weights) {
  double wsum = 0;
  for (Eigen::Index k = 0; k < nu; ++k) wsum += (hi[k] - lo[k]) * weights[k];
  if (wsum > 0)
    for (Eigen::Index k = 0; k < nu; ++k) t[k] += part * (hi[k] - lo[k]) * weights[k] / wsum;
}

// The splitter's score with udot at the vertices and second-order forms: per
// (x, u) coordinate k, how much halving it shrinks the nonlinear part of S (the
// part that no cut or bound over the box can get past), and 0 for udot.
// Halving k (eps_k = +-1/2 + eta_k / 2) takes 3/4 of a monomial eps_k^2's
// coefficient and half of each eps_k eps_l's into the kids' linear parts; the
// rest of the nonlinear part (fresh symbols, remainders) is shared by width in
// the networks' own units (nonlinear_axis_weights): on wide boxes that rest is
// most of S's radius, and what shrinks it is halving the axis that moves the
// pre-activations most, not the one widest in its physical unit. The linear
// part does not count: halving along it moves a kid's centre by what it takes
// off its radius, so the worse kid's bound stays where it was,
// and a box the surface r = 0 crosses keeps its slab of undecided volume, whose
// thickness the nonlinear part sets. udot does not count either: S is affine in
// udot and bounded exactly at its vertices (joint cuts carry it as a symbol).
// On the trained Duffing box at 90 s (2 threads), 1.07% left undecided against
// 1.85% with width x sensitivity (udot's weight 1/4: 1.50%, 1/8: 1.10%). Empty
// when the nonlinear part is 0 or not finite (the caller's fallback).
Eigen::VectorXd curvature_split_score(const Mat<LongAffine>& S, const LongMonomials& ml, double rem,
                                      const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, int n, int m,
                                      const Eigen::VectorXd& weights) {
  const int nu = n + m, d = n + 2 * m;
  Eigen::VectorXd t = Eigen::VectorXd::Zero(d);
  double mono = 0;
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i; j < n; ++j)
      for (int k = 0; k < nu; ++k)
        for (int l = k; l < nu; ++l) {
          const std::size_t q = ml.base + static_cast<std::size_t>(affine_detail::monomial_index(k, l, nu));
          const double c = std::fabs(S(i, j).coef(q));
          mono += c;
          if (k == l) {
            t[k] += 0.75 * c;
          } else {
            t[k] += 0.5 * c;
            t[l] += 0.5 * c;
          }
        }
  const double rest = std::max(0.0, rem - mono);  // rem holds the monomials' magnitudes too
  share_by_weighted_width(t, rest, lo, hi, nu, weights);
  const double total = t.sum();
  return std::isfinite(total) && total > 0 ? t : Eigen::VectorXd();
}

// r's bounds over the box [lo, hi] from forms p that hold on it (S, and with
// udot at the vertices S without its dM/du udot term and dM/du), into b; the
// splitter's score and the udot pieces if asked.
// RNeed::kDecide refines the upper bound only while it could still certify, and
// does not compute it when the lower bound proves a violation (b's r_upper is
// kept); RNeed::kUpper computes the upper bound alone (b's r_lower is kept).
enum class RNeed { kBoth, kDecide, kUpper };
void r_bounds(const Model& model, const ResidualParts<LongAffine>& p, bool vertices, const Eigen::VectorXd& lo,
              const Eigen::VectorXd& hi, BoxBounds& b, Eigen::VectorXd* split_score, const UdotPieceRequest& pieces,
              RNeed need = RNeed::kBoth, Eigen::VectorXd* linear = nullptr, double* nonlinear = nullptr,
              const LongMonomials* monomials = nullptr) {
  const bool decide_only = need == RNeed::kDecide;
  const int n = model.n, m = model.m, d = n + 2 * m;
  std::optional<UdotVertexBounder> V;
  std::vector<double> ulo, uhi;
  if (vertices) {
    // The verdicts need r_upper's sign alone: the n > 2 vertex bound is made only
    // where it could certify. Not for r_upper alone (the proven max): on the
    // trained cart-pole it left the boxes to a 1e-2 bracket the same and cost 11%.
    V.emplace(p, n, m, decide_only ? 0.0 : kInf, need == RNeed::kUpper ? -kInf : 0.0);
    for (int j = 0; j < m; ++j) ulo.push_back(lo[n + m + j]), uhi.push_back(hi[n + m + j]);
    if (decide_only) {
      b.r_lower = V->lower(ulo, uhi);
      if (!(b.r_lower > 0)) b.r_upper = V->upper(ulo, uhi);
    } else if (need == RNeed::kUpper) {
      b.r_upper = V->upper(ulo, uhi);
    } else {
      V->bounds(ulo, uhi, b.r_lower, b.r_upper);
    }
  } else if (need == RNeed::kUpper) {
    if (p.S.rows() > 0) b.r_upper = long_lambda_max_upper(p.S, QuadForms(p.S), d);
  } else {
    long_lambda_max_bounds(p.S, d, b.r_lower, b.r_upper, 0.0);
  }
  // width x sensitivity: |coefficient| of each input symbol in S, plus the
  // nonlinear part (remainder and fresh symbols) shared among the (x, u)
  // coordinates by relative width (it shrinks when they are split, not when udot
  // is); for udot_j, |dM/du_j| times its half-width.
  Eigen::VectorXd s = Eigen::VectorXd::Zero(d);
  double rem = 0;
  if (split_score) split_score->resize(0);
  if (split_score || linear || (pieces.out && vertices)) {
    const Mat<LongAffine> S = vertices ? V->at(ulo) : p.S;
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index j = i; j < n; ++j) {
        for (int k = 0; k < n + m; ++k) s[k] += std::fabs(S(i, j).coef(static_cast<std::size_t>(k)));
        if (!vertices)
          for (int k = n + m; k < d; ++k) s[k] += std::fabs(S(i, j).coef(static_cast<std::size_t>(k)));
        rem += S(i, j).e + S(i, j).linear_radius_from(static_cast<std::size_t>(d));
        if (vertices)
          for (int k = 0; k < m; ++k) {
            const LongAffine& D = p.dM_du[static_cast<std::size_t>(k)](i, j);
            s[n + m + k] += (std::fabs(D.c) + D.linear_radius() + D.e) * 0.5 * (hi[n + m + k] - lo[n + m + k]);
          }
      }
    if (split_score && vertices && monomials && monomials->nu == static_cast<std::size_t>(n + m))
      *split_score = curvature_split_score(S, *monomials, rem, lo, hi, n, m, nonlinear_axis_weights(model));
  }
  if (linear) *linear = s, *nonlinear = rem;
  if (split_score && split_score->size() == 0)
    *split_score = finish_split_score(s, rem, lo, hi, n + m, nonlinear_axis_weights(model));
  if (pieces.out) {
    pieces.out->clear();
    if (vertices && undecided(b.r_lower, b.r_upper)) {
      int axis = 0;  // the udot coordinate S is most sensitive to
      for (int k = 1; k < m; ++k)
        if (s[n + m + k] > s[n + m + axis]) axis = k;
      const double w = pieces.min_width.size() == d ? pieces.min_width[n + m + axis] : 0.0;
      *pieces.out = udot_pieces(*V, ulo, uhi, axis, w, b);
    }
  }
}

}  // namespace

LongAffine restricted(const LongAffine& x, const std::vector<double>& mid, const std::vector<double>& half,
                      const LongMonomials& monomials) {
  LongAffine r = x;
  // Each product and sum errs by at most u times its computed magnitude (plus
  // underflow, which up() covers); a coefficient's error multiplies |eta_k| <= 1.
  double acc = 0;
  bool changed = false;
  const std::size_t d = std::min(mid.size(), x.a.size());
  for (std::size_t k = 0; k < d; ++k) {
    if (x.a[k] == 0 || (mid[k] == 0 && half[k] == 1)) continue;
    const double t = x.a[k] * mid[k];
    r.c += t;
    r.a[k] = x.a[k] * half[k];
    acc += std::fabs(t) + std::fabs(r.c) + std::fabs(r.a[k]);
    changed = true;
  }
  // The monomials of eps_k = m_k + h_k eta_k, exactly in the eta_k and their own
  // monomials (zeta_kl = eta_k eta_l, zeta_kk = 2 eta_k^2 - 1):
  //   eps_k eps_l = m_k m_l + m_k h_l eta_l + m_l h_k eta_k + h_k h_l zeta_kl,
  //   2 eps_k^2 - 1 = 2 m_k^2 - 1 + h_k^2 + 4 m_k h_k eta_k + h_k^2 zeta_kk.
  const std::size_t nu = std::min(monomials.nu, d);
  if (nu == monomials.nu && nu > 0) {
    const Eigen::Index nn = static_cast<Eigen::Index>(nu);
    for (std::size_t k = 0; k < nu; ++k)
      for (std::size_t l = k; l < nu; ++l) {
        const std::size_t i = monomials.base + static_cast<std::size_t>(affine_detail::monomial_index(
                                                   static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(l), nn));
        if (i >= x.a.size() || x.a[i] == 0) continue;
        const double a = x.a[i], mk = mid[k], hk = half[k], ml = mid[l], hl = half[l];
        if (mk == 0 && hk == 1 && ml == 0 && hl == 1) continue;
        double c0, ck, cl, cm;
        if (k == l) {
          c0 = a * ((2 * (mk * mk) - 1) + hk * hk);
          ck = a * (4 * (mk * hk));
          cl = 0;
          cm = a * (hk * hk);
        } else {
          c0 = a * (mk * ml);
          ck = a * (ml * hk);
          cl = a * (mk * hl);
          cm = a * (hk * hl);
        }
        r.c += c0;
        r.a[k] += ck;
        r.a[l] += cl;
        r.a[i] = cm;
        // Up to five roundings in each term, each within u of its magnitude.
        const double mag0 = std::fabs(a) * (k == l ? 2 * (mk * mk) + 1 + hk * hk : std::fabs(mk * ml));
        acc += 6 * mag0 + 6 * (std::fabs(ck) + std::fabs(cl) + std::fabs(cm)) +
               std::fabs(r.c) + std::fabs(r.a[k]) + std::fabs(r.a[l]) + std::fabs(r.a[i]);
        changed = true;
      }
  }
  // The cubic symbols likewise: each is a product of T_j(eps_v) over its distinct
  // coordinates v, and T_j(m + h eta) is exactly, in the Chebyshev polynomials of eta,
  //   T1: m + h T1,
  //   T2: (2 m^2 - 1 + h^2) + 4 m h T1 + h^2 T2,
  //   T3: (4 m^3 - 3 m + 6 m h^2) + (12 m^2 h - 3 h + 3 h^3) T1 + 6 m h^2 T2 + h^3 T3,
  // so the product expands into the centre, the eta_v, their monomials and the
  // cubic symbol itself (its only term of degree 3).
  if (nu == monomials.nu && nu > 0 && monomials.cubic) {
    const Eigen::Index nn = static_cast<Eigen::Index>(nu);
    const std::size_t cb = monomials.cubic_base();
    struct Expansion {
      double c[4], mag[4];
    };
    auto expand = [&](std::size_t v, int j) {
      const double m = mid[v], h = half[v];
      Expansion E{};
      if (j == 1) {
        E.c[0] = m, E.c[1] = h;
        E.mag[0] = std::fabs(m), E.mag[1] = std::fabs(h);
      } else if (j == 2) {
        E.c[0] = (2 * (m * m) - 1) + h * h, E.c[1] = 4 * (m * h), E.c[2] = h * h;
        E.mag[0] = 2 * (m * m) + 1 + h * h, E.mag[1] = std::fabs(E.c[1]), E.mag[2] = E.c[2];
      } else {
        const double m2 = m * m, h2 = h * h;
        E.c[0] = (4 * (m2 * m) - 3 * m) + 6 * (m * h2);
        E.c[1] = (12 * (m2 * h) - 3 * h) + 3 * (h2 * h);
        E.c[2] = 6 * (m * h2);
        E.c[3] = h2 * h;
        E.mag[0] = 4 * std::fabs(m2 * m) + 3 * std::fabs(m) + 6 * std::fabs(m * h2);
        E.mag[1] = 12 * std::fabs(m2 * h) + 3 * std::fabs(h) + 3 * std::fabs(h2 * h);
        E.mag[2] = std::fabs(E.c[2]);
        E.mag[3] = std::fabs(E.c[3]);
      }
      return E;
    };
    for (Eigen::Index k = 0; k < nn; ++k)
      for (Eigen::Index l = k; l < nn; ++l)
        for (Eigen::Index m = l; m < nn; ++m) {
          const std::size_t i = cb + static_cast<std::size_t>(affine_detail::cubic_index(k, l, m, nn));
          if (i >= x.a.size() || x.a[i] == 0) continue;
          // The distinct coordinates and their degrees.
          std::size_t var[3];
          int deg[3], nv = 0;
          for (Eigen::Index t : {k, l, m}) {
            const std::size_t v = static_cast<std::size_t>(t);
            if (nv > 0 && var[nv - 1] == v) ++deg[nv - 1];
            else var[nv] = v, deg[nv] = 1, ++nv;
          }
          bool identity = true;
          for (int q = 0; q < nv; ++q) identity = identity && mid[var[q]] == 0 && half[var[q]] == 1;
          if (identity) continue;
          Expansion E[3];
          for (int q = 0; q < nv; ++q) E[q] = expand(var[q], deg[q]);
          const double a = x.a[i];
          // Every combination of degrees j_q <= deg_q.
          int j[3] = {0, 0, 0};
          for (;;) {
            double coef = a, mag = std::fabs(a);
            int total = 0;
            for (int q = 0; q < nv; ++q) coef *= E[q].c[j[q]], mag *= E[q].mag[j[q]], total += j[q];
            double* target = nullptr;
            if (total == 0) {
              target = &r.c;
            } else {
              // The coordinates of degree > 0, with repetition, sorted (var is).
              Eigen::Index idx[3];
              int cnt = 0;
              for (int q = 0; q < nv; ++q)
                for (int t = 0; t < j[q]; ++t) idx[cnt++] = static_cast<Eigen::Index>(var[q]);
              if (total == 1) target = &r.a[static_cast<std::size_t>(idx[0])];
              else if (total == 2)
                target = &r.a[monomials.base + static_cast<std::size_t>(affine_detail::monomial_index(idx[0], idx[1], nn))];
              else
                target = &r.a[i];
            }
            if (total == 3) *target = coef;  // the symbol's own coefficient, replaced
            else *target += coef;
            // Up to 12 roundings in the coefficient (expansion, products), one in the sum.
            acc += 16 * mag + std::fabs(*target);
            changed = true;
            int q = 0;
            while (q < nv && ++j[q] > deg[q]) j[q++] = 0;
            if (q == nv) break;
          }
        }
  }
  if (changed) r.e = up(x.e + kU * acc);
  return r;
}

namespace {

// The eigenvectors of S at the box's (x, u) centre as the frame of the box's
// forms, and delta >= ||Q^T Q - I||_F; empty where S is not finite there, the
// solver fails or delta is not below 1/2 (the coordinates are kept). udot is
// taken at the domain's centre, so that a udot piece of a box, bounded as a box
// of its own, has the box's frame and forms (the networks do not see udot).
//
// Why: the vector field's derivative along a direction q is one forward-mode
// tangent whose nonlinear errors (an activation slope's error times the
// tangent's centre, the largest term on wide boxes) are those of J q itself;
// assembled from the coordinate tangents, A q = sum_j A e_j q_j pays each
// column's independent errors, sum_j |q_j| err_j. And lambda_max(S) is decided
// along the top eigenvectors, where Q^T S Q is nearly diagonal.
Eigen::MatrixXd centre_frame(const Model& model, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                             const EvalOptions& options, double& delta) {
  const int n = model.n;
  Eigen::VectorXd c = 0.5 * lo + 0.5 * hi;
  const Box dom = model.domain.joint();
  for (Eigen::Index k = n + model.m; k < c.size(); ++k) c[k] = 0.5 * dom.lo[k] + 0.5 * dom.hi[k];
  const ResidualEvaluator ev(model, options);
  const PointDetail d = ev.detail(c.data());
  if (!d.S.allFinite()) return {};
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (d.S + d.S.transpose()));
  if (es.info() != Eigen::Success || !es.eigenvectors().allFinite()) return {};
  const Eigen::MatrixXd Q = es.eigenvectors();
  delta = orthogonality_defect(Q);
  if (!(delta < 0.5)) return {};
  return Q;
}

// Q^T D Q for the frame Q (constant forms: products exact but for rounding).
Mat<LongAffine> congruent(const Eigen::MatrixXd& Q, const Mat<LongAffine>& D) {
  const Mat<LongAffine> Qs = Q.cast<LongAffine>(), Qt = Q.transpose().cast<LongAffine>();
  return product<LongAffine>(product<LongAffine>(Qt, D), Qs);
}

}  // namespace

LongBoxForms::LongBoxForms(const Model& model, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                           EvalOptions options, Use use)
    : model_(model), lo_(lo), hi_(hi), vertices_(udot_at_vertices(model, options)), use_(use) {
  EvalOptions without = options;
  if (vertices_) without.drop_dMdu_udot = true;
  if (options.bounder.eigen_frame && model.n > 2 && !model.metric.is_dual())
    frame_ = centre_frame(model, lo, hi, options, frame_delta_);
  p_ = long_affine_residual(model, lo, hi, without, frame_.size() > 0 ? &frame_ : nullptr, use == Use::kAll);
  monomials_ = long_monomials();
  // S's udot part in the frame too (the udot vertices add it to Q^T S Q).
  if (frame_.size() > 0)
    for (Mat<LongAffine>& D : p_.dM_du) D = congruent(frame_, D);
}

// With a frame Q, the forms' r bounds are of lambda_max(Q^T S Q) = theta
// lambda_max(S), theta in [1 - delta, 1 + delta] (Ostrowski; delta bounds
// ||Q^T Q - I||_F, so Q^T Q's eigenvalues): an upper bound t of the first gives
// t / (1 + delta) for S where t < 0 and t / (1 - delta) otherwise; a lower bound
// t gives t / (1 + delta) where t > 0 and t / (1 - delta) otherwise. Signs are
// kept (Sylvester), so what certifies or proves a violation in the frame does
// for S, and the cuts' claims (signs over parts of the box) hold as proven.
void frame_to_coordinates(BoxBounds& b, double delta) {
  const Interval big(next_up(1 + delta)), small(next_down(1 - delta));
  const double u = b.r_upper, l = b.r_lower;
  if (std::isfinite(u)) b.r_upper = (Interval(u) / (u < 0 ? big : small)).hi();
  if (std::isfinite(l)) b.r_lower = (Interval(l) / (l > 0 ? big : small)).lo();
}

void LongBoxForms::to_coordinates(BoxBounds& b) const {
  if (frame_.size() > 0) frame_to_coordinates(b, frame_delta_);
}

void LongBoxForms::r_into(BoxBounds& b, Eigen::VectorXd* split_score, UdotPieceRequest pieces,
                          bool upper_only) const {
  r_bounds(model_, p_, vertices_, lo_, hi_, b, split_score, pieces, upper_only ? RNeed::kUpper : RNeed::kBoth,
           nullptr, nullptr, &monomials_);
  to_coordinates(b);
  if (pieces.out)
    for (UdotPiece& piece : *pieces.out) to_coordinates(piece.bounds);
}

BoxBounds LongBoxForms::bounds(Eigen::VectorXd* split_score, UdotPieceRequest pieces) const {
  if (use_ != Use::kAll) throw InternalError("LongBoxForms::bounds: the forms were made for r alone");
  BoxBounds b;
  long_metric_bounds(model_, p_, b);
  r_into(b, split_score, pieces, false);
  return b;
}

BoxBounds LongBoxForms::r_upper_only(Eigen::VectorXd* split_score) const {
  BoxBounds b;
  b.r_lower = -std::numeric_limits<double>::infinity();
  b.metric_eig_min_lower = -std::numeric_limits<double>::infinity();
  r_into(b, split_score, {}, true);
  return b;
}

BoxBounds LongBoxForms::sub_box_bounds(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                                       const BoxBounds& inherited, Eigen::VectorXd* linear, double* nonlinear,
                                       UdotPieceRequest pieces) const {
  const int n = model_.n, m = model_.m, d = n + 2 * m;
  // Symbol k is x_k = c_k + r_k eps_k with [c_k - r_k, c_k + r_k] containing
  // [lo_k, hi_k] of the box (Affine::symbol); the sub-box's [l_k, h_k] lies in
  // c_k + r_k [alpha, beta] for alpha <= (l_k - c_k) / r_k and beta >= (h_k - c_k) / r_k
  // (outward, clamped to [-1, 1]), and [alpha, beta] in [mid - half, mid + half].
  std::vector<double> mid(static_cast<std::size_t>(d), 0.0), half(static_cast<std::size_t>(d), 1.0);
  for (int k = 0; k < d; ++k) {
    if (!(lo_[k] <= lo[k] && hi[k] <= hi_[k]))
      throw InternalError("LongBoxForms::sub_box_bounds: the sub-box is not inside the box");
    if (lo[k] == lo_[k] && hi[k] == hi_[k]) continue;
    const Affine s = Affine::symbol(lo_[k], hi_[k], k);
    const double r = s.a[k];
    if (!(r > 0)) continue;  // a point: no symbol
    const double alpha = std::max(-1.0, ((Interval(lo[k]) - Interval(s.c)) / Interval(r)).lo());
    const double beta = std::min(1.0, ((Interval(hi[k]) - Interval(s.c)) / Interval(r)).hi());
    const std::size_t q = static_cast<std::size_t>(k);
    mid[q] = 0.5 * alpha + 0.5 * beta;
    half[q] = std::max((Interval(beta) - Interval(mid[q])).hi(), (Interval(mid[q]) - Interval(alpha)).hi());
  }
  ResidualParts<LongAffine> sub;
  sub.udot_sign = p_.udot_sign;
  sub.S = p_.S;
  for (Eigen::Index i = 0; i < sub.S.size(); ++i) sub.S(i) = restricted(p_.S(i), mid, half, monomials_);
  if (vertices_) {
    sub.dM_du = p_.dM_du;
    for (Mat<LongAffine>& D : sub.dM_du)
      for (Eigen::Index i = 0; i < D.size(); ++i) D(i) = restricted(D(i), mid, half, monomials_);
  }
  if (frame_.size() == 0) {
    BoxBounds b = inherited;
    r_bounds(model_, sub, vertices_, lo, hi, b, nullptr, pieces, RNeed::kDecide, linear, nonlinear);
    return b;
  }
  // In the frame: r bounded from scratch, taken back, and tightened with the
  // inherited ones (which are the coordinates').
  BoxBounds t = inherited;
  t.r_lower = -kInf;
  t.r_upper = kInf;
  r_bounds(model_, sub, vertices_, lo, hi, t, nullptr, pieces, RNeed::kDecide, linear, nonlinear);
  to_coordinates(t);
  if (pieces.out)
    for (UdotPiece& piece : *pieces.out) to_coordinates(piece.bounds);
  BoxBounds b = inherited;
  b.r_lower = std::max(b.r_lower, t.r_lower);
  b.r_upper = std::min(b.r_upper, t.r_upper);
  return b;
}

namespace {
// The values at the point eps (the first d input symbols) of the symbols that
// are functions of it: the input symbols, then from monomials.base the
// monomials of the first nu and their cubic symbols (affine_detail's bases),
// in the order SubBoxLimiter keeps their coefficients.
std::vector<double> fixed_symbol_values(const std::vector<double>& eps, const LongMonomials& monomials) {
  std::vector<double> v(eps);
  if (monomials.nu == 0) return v;
  const Eigen::Index q = static_cast<Eigen::Index>(monomials.nu);
  v.resize(eps.size() + static_cast<std::size_t>(monomials.symbols()), 0.0);
  const std::size_t at = eps.size();
  auto E = [&](Eigen::Index k) { return eps[static_cast<std::size_t>(k)]; };
  auto T2 = [](double e) { return 2 * e * e - 1; };
  for (Eigen::Index k = 0; k < q; ++k)
    for (Eigen::Index l = k; l < q; ++l)
      v[at + static_cast<std::size_t>(affine_detail::monomial_index(k, l, q))] = k == l ? T2(E(k)) : E(k) * E(l);
  if (!monomials.cubic) return v;
  const std::size_t cb = at + static_cast<std::size_t>(affine_detail::monomial_count(q));
  for (Eigen::Index k = 0; k < q; ++k)
    for (Eigen::Index l = k; l < q; ++l)
      for (Eigen::Index j = l; j < q; ++j) {
        const double ek = E(k), el = E(l), ej = E(j);
        v[cb + static_cast<std::size_t>(affine_detail::cubic_index(k, l, j, q))] =
            k < l && l < j ? ek * el * ej : k == l && l < j ? T2(ek) * ej : k < l ? ek * T2(el) : (4 * ek * ek - 3) * ek;
      }
  return v;
}
}  // namespace

SubBoxLimiter LongBoxForms::limiter() const {
  SubBoxLimiter L;
  const int n = model_.n, m = model_.m, d = n + 2 * m;
  L.n_ = n, L.m_ = m, L.d_ = d;
  L.vertices_ = vertices_ && m > 0;
  L.udot_sign_ = p_.udot_sign;
  L.frame_ = frame_.size() > 0;
  L.frame_delta_ = frame_delta_;
  for (int k = 0; k < d; ++k) {
    // As long_affine_residual made them (a point coordinate has no symbol).
    const Affine s = Affine::symbol(lo_[k], hi_[k], k);
    L.centre_.push_back(s.c);
    L.radius_.push_back(lo_[k] == hi_[k] ? 0.0 : s.a[k]);
  }
  L.monomials_ = monomials_;
  if (p_.S.rows() != n || n == 0 || (monomials_.nu > 0 && monomials_.base < static_cast<std::size_t>(d))) return L;
  const std::size_t base = monomials_.base, mono = monomials_.nu > 0 ? static_cast<std::size_t>(monomials_.symbols()) : 0;
  L.width_ = 1 + static_cast<std::size_t>(d) + mono;
  const std::size_t forms = L.vertices_ ? 1 + static_cast<std::size_t>(m) : 1;
  auto is_fixed = [&](std::size_t k) { return k < static_cast<std::size_t>(d) || (k >= base && k < base + mono); };
  auto put_fixed = [&](const LongAffine& f) {
    L.fixed_.push_back(f.c);
    for (std::size_t k = 0; k < static_cast<std::size_t>(d); ++k) L.fixed_.push_back(f.coef(k));
    for (std::size_t k = 0; k < mono; ++k) L.fixed_.push_back(f.coef(base + k));
  };
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i; j < n; ++j) {
      put_fixed(p_.S(i, j));
      for (std::size_t q = 1; q < forms; ++q) put_fixed(p_.dM_du[q - 1](i, j));
      if (i != j) continue;
      const LongAffine& s = p_.S(i, i);
      double rest = s.e;
      for (std::size_t k = 0; k < s.a.size(); ++k)
        if (!is_fixed(k)) rest += std::fabs(s.a[k]);
      L.rest_.push_back(rest);
      for (std::size_t q = 1; q < forms; ++q) {
        const LongAffine& D = p_.dM_du[q - 1](i, i);
        double along = 0;  // D's other symbols at the signs of S's (+1 where S has none)
        for (std::size_t k = 0; k < D.a.size(); ++k)
          if (!is_fixed(k)) along += s.coef(k) < 0 ? -D.a[k] : D.a[k];
        L.rest_du_.push_back(along);
        L.e_du_.push_back(D.e);
      }
    }
  L.usable_ = true;
  return L;
}

SubBoxLimiter::Limits SubBoxLimiter::limits(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) const {
  Limits out;
  if (!usable_) return out;
  const int n = n_, m = m_, d = d_;
  // The sub-box's centre in the box's symbols.
  std::vector<double> eps(static_cast<std::size_t>(d), 0.0);
  for (std::size_t k = 0; k < eps.size(); ++k)
    if (radius_[k] > 0) eps[k] = (0.5 * lo[static_cast<Eigen::Index>(k)] + 0.5 * hi[static_cast<Eigen::Index>(k)] - centre_[k]) / radius_[k];
  const std::vector<double> value = fixed_symbol_values(eps, monomials_);
  const std::size_t forms = vertices_ ? 1 + static_cast<std::size_t>(m) : 1;
  // Each entry's and form's value at the point: centre + fixed symbols.
  std::vector<double> at;
  double magnitude = 0;
  for (std::size_t f = 0; f * width_ < fixed_.size(); ++f) {
    const double* c = fixed_.data() + f * width_;
    double v = c[0], mag = std::fabs(c[0]);
    for (std::size_t k = 0; k + 1 < width_; ++k) {
      v += c[k + 1] * value[k];
      mag += std::fabs(c[k + 1] * value[k]);
    }
    at.push_back(v);
    magnitude = std::max(magnitude, mag);
  }
  // Per udot vertex v of the sub-box (one point where udot is not at the
  // vertices), S_v = S + sign sum_j v_j dM/du_j.
  const std::size_t count = vertices_ ? std::size_t{1} << m : 1;
  double floor = -std::numeric_limits<double>::infinity(), ceiling = std::numeric_limits<double>::infinity();
  std::vector<double> scale(static_cast<std::size_t>(m), 0.0);
  Eigen::MatrixXd C(n, n);
  for (std::size_t v = 0; v < count; ++v) {
    if (vertices_)
      for (int j = 0; j < m; ++j)
        scale[static_cast<std::size_t>(j)] = udot_sign_ * ((v >> j) & 1 ? hi[n + m + j] : lo[n + m + j]);
    std::size_t entry = 0, diag = 0;
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index j = i; j < n; ++j, ++entry) {
        double c = at[entry * forms];
        for (std::size_t q = 1; q < forms; ++q) c += scale[q - 1] * at[entry * forms + q];
        C(i, j) = C(j, i) = c;
        if (i != j) continue;
        double rest = rest_[diag];
        for (std::size_t q = 1; q < forms; ++q) {
          const std::size_t k = diag * (forms - 1) + (q - 1);
          rest += scale[q - 1] * rest_du_[k] + std::fabs(scale[q - 1]) * e_du_[k];
        }
        floor = std::max(floor, c + rest);
        magnitude = std::max(magnitude, std::fabs(c) + std::fabs(rest));
        ++diag;
      }
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(C, Eigen::EigenvaluesOnly);
    if (es.info() != Eigen::Success) return out;
    ceiling = std::min(ceiling, es.eigenvalues()[n - 1]);
    magnitude = std::max(magnitude, C.cwiseAbs().sum());
  }
  if (!std::isfinite(floor) || !std::isfinite(ceiling) || !std::isfinite(magnitude)) return out;
  BoxBounds t;
  t.r_upper = floor;
  t.r_lower = ceiling;
  if (frame_) frame_to_coordinates(t, frame_delta_);
  out.upper_floor = t.r_upper;
  out.lower_ceiling = t.r_lower;
  // The limits' own rounding (sums of up to K + n terms, an n x n eigenvalue)
  // lies far below this margin; the frame keeps signs.
  out.margin = 1e-9 * (1 + magnitude);
  out.may_decide = !(floor > out.margin) || ceiling > -out.margin;
  return out;
}

BoxBounds long_affine_box_bounds(const Model& model, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                                 EvalOptions options, Eigen::VectorXd* split_score, UdotPieceRequest pieces) {
  return LongBoxForms(model, lo, hi, options).bounds(split_score, pieces);
}

Eigen::VectorXd finish_split_score(Eigen::VectorXd s, double rem, const Eigen::VectorXd& lo,
                                   const Eigen::VectorXd& hi, Eigen::Index nu, const Eigen::VectorXd& weights) {
  share_by_weighted_width(s, rem, lo, hi, nu, weights);
  return std::isfinite(s.sum()) ? s : Eigen::VectorXd();
}

Eigen::VectorXd nonlinear_axis_weights(const Model& model) {
  const int n = model.n, m = model.m, nu = n + m;
  const Eigen::VectorXd W = model.domain.joint().width();
  Eigen::VectorXd w = Eigen::VectorXd::Zero(nu);
  // Column c of a network's inputs is coordinate c: x first, then u (in a closed
  // loop the vector field's u is k(x) + v, and v is the coordinate).
  auto add = [&](const Network& net, int inputs) {
    if (net.empty()) return;
    if (net.is_graph()) {
      for (int k = 0; k < inputs; ++k)
        if (W[k] > 0) w[k] += 1.0 / W[k];
      return;
    }
    const Eigen::MatrixXd& W1 = net.layers.front().weight;
    for (int k = 0; k < inputs && k < W1.cols(); ++k) {
      const double sd = net.input_std.size() > k ? net.input_std[k] : 1.0;
      if (sd > 0) w[k] += W1.col(k).cwiseAbs().sum() / sd;
    }
  };
  auto width_of = [&](const Network& net) { return net.inputs == NetworkInputs::kX ? n : nu; };
  add(model.f.net, width_of(model.f.net));
  if (model.metric.is_network()) add(model.metric.net, width_of(model.metric.net));
  add(model.controller, n);
  if (!(w.sum() > 0) || !std::isfinite(w.sum()))
    for (int k = 0; k < nu; ++k) w[k] = W[k] > 0 ? 1.0 / W[k] : 0.0;
  return w;
}

}  // namespace asnde
