#include "verify/eigen_bounds.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <vector>

namespace asnde {
namespace {
using affine_detail::kU;
using affine_detail::up;
constexpr double kInf = std::numeric_limits<double>::infinity();
double gamma_k(double k) { return rounding::gamma(k); }
}  // namespace

// The top eigenvector of a symmetric matrix (e_0 when n = 1 or the solver fails):
// the direction of the Rayleigh lower bounds. Any vector gives a sound bound.
Eigen::VectorXd top_eigenvector(const Eigen::MatrixXd& C) {
  const Eigen::Index n = C.rows();
  Eigen::VectorXd w = Eigen::VectorXd::Unit(n, 0);
  if (n > 1) {
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(C);
    if (es.info() == Eigen::Success) w = es.eigenvectors().col(n - 1);
  }
  return w;
}

// S's layout is the vertex layout with no udot terms (bit for bit: the entries'
// coefficients copied, their remainders and sums as LongAffine's).
QuadForms::QuadForms(const Mat<LongAffine>& S) : QuadForms(S, {}, nullptr) {}

QuadForms::QuadForms(const Mat<LongAffine>& S, const std::vector<Mat<LongAffine>>& D, const double* scale)
    : n(S.rows()) {
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i; j < n; ++j) {
      entries.emplace_back(i, j);
      std::size_t len = S(i, j).a.size();
      for (const Mat<LongAffine>& Dq : D) len = std::max(len, Dq(i, j).a.size());
      K = std::max<Eigen::Index>(K, static_cast<Eigen::Index>(len));
    }
  const Eigen::Index P = static_cast<Eigen::Index>(entries.size());
  coef.resize(K, P);
  centre.resize(P);
  rem.resize(P);
  absum.resize(P);
  thread_local std::vector<double> term;
  double norm = 0;
  for (Eigen::Index p = 0; p < P; ++p) {
    const auto [i, j] = entries[static_cast<std::size_t>(p)];
    const LongAffine& s = S(i, j);
    double* x = coef.col(p).data();
    std::size_t len = s.a.size();
    std::copy(s.a.begin(), s.a.end(), x);
    double c = s.c, e = s.e;
    // sum_k |x_k| over the entry's final coefficients: the last udot term's
    // remainder sums them, and absum takes that sum.
    double xsum = 0;
    for (std::size_t q = 0; q < D.size(); ++q) {
      const LongAffine& d = D[q](i, j);
      const double sc = scale[q];
      // term = scale_into(d, sc)
      const double tc = d.c * sc;
      term.resize(d.a.size());
      for (std::size_t k = 0; k < d.a.size(); ++k) term[k] = d.a[k] * sc;
      const double te = up(d.e * std::fabs(sc) + kU * (std::fabs(tc) + LongAffine::abs_sum(term, 0)));
      // x += term (add_in_place)
      const double sum_e = e + te;
      c += 1.0 * tc;
      if (len < term.size()) std::fill(x + len, x + term.size(), 0.0), len = term.size();
      for (std::size_t k = 0; k < term.size(); ++k) x[k] += 1.0 * term[k];
      xsum = LongAffine::abs_sum(x, len);
      e = up(sum_e + kU * (std::fabs(c) + xsum));
    }
    if (D.empty()) xsum = LongAffine::abs_sum(x, len);
    coef.col(p).tail(K - static_cast<Eigen::Index>(len)).setZero();
    double fin = c + e;
    for (std::size_t k = 0; k < len; ++k) fin += x[k];
    finite = finite && std::isfinite(fin);
    centre[p] = c;
    rem[p] = e;
    absum[p] = up(xsum * (1 + gamma_k(static_cast<double>(K + 1))));
    spread += absum[p] + e;
    const double entry = up(std::fabs(c) + absum[p] + e);
    norm += i == j ? entry : 2 * entry;
  }
  // ||X||_2 <= ||X||_F <= sum_ab |X_ab| for every X of the set.
  norm_bound = up(norm * (1 + gamma_k(static_cast<double>(P + 1))));
  if (n == 2) {
    // sqrt(((X00 - X11) / 2)^2 + X01^2) <= |X00 - X11| / 2 + |X01| for every X of
    // the set (entries 0: (0, 0), 1: (0, 1), 2: (1, 1)).
    const double dev = 0.5 * (std::fabs(centre[0] - centre[2]) + absum[0] + absum[2] + rem[0] + rem[2]) +
                       std::fabs(centre[1]) + absum[1] + rem[1];
    deviation_bound = up(dev * (1 + gamma_k(8)));
  }
}

// max over eps in the cube with h . eps <= tau of t . eps (first h.size()
// coordinates), bounded above by weak duality: for mu >= 0,
// t . eps = (t - mu h) . eps + mu h . eps <= sum_k |t_k - mu h_k| + mu tau;
// the least over mu in {0} and the breakpoints t_k / h_k > 0 (outward).
double QuadForms::cut_max(const double* t) const {
  const std::size_t d = cut_h.size();
  auto value = [&](double mu) {
    Interval v = Interval(mu) * Interval(cut_tau);
    for (std::size_t k = 0; k < d; ++k) v += abs(Interval(t[k]) - Interval(mu) * Interval(cut_h[k]));
    return v.hi();
  };
  double best = value(0.0);
  for (std::size_t k = 0; k < d; ++k)
    if (cut_h[k] != 0) {
      const double mu = t[k] / cut_h[k];
      if (mu > 0) best = std::min(best, value(mu));
    }
  return best;
}


// Bounds of w^T S w over the set, for the doubles w (the symbols' cube and the
// remainders exactly; rounding bounded, see below).
// With a cut over the first d symbols: t = coef^T alpha's first d components
// (computed in order; written after alpha's P entries, in the caller's scratch
// of P + 2 d), the weak-duality maxima of t . eps and -t . eps over the cut part
// of the cube, and sum_{k >= d} |t_k| for the rest of the symbols.
void QuadForms::cut_extremes(double* alpha, Eigen::Index d, double& up_cut, double& lo_cut, double& fresh) const {
  const Eigen::Index P = static_cast<Eigen::Index>(entries.size());
  double* t = alpha + P;
  double* neg = t + d;
  for (Eigen::Index k = 0; k < d; ++k) {
    double v = 0;
    for (Eigen::Index q = 0; q < P; ++q) v += alpha[q] * coef(k, q);
    t[k] = v;
    neg[k] = -v;
  }
  fresh = affine_detail::combination_abs_sum(coef.data() + d, K, alpha, P, K - d);
  up_cut = cut_max(t);
  lo_cut = cut_max(neg);
}

void QuadForms::range(const double* w, double& lo, double& hi) const {
  const Eigen::Index P = static_cast<Eigen::Index>(entries.size());
  const Eigen::Index d = cut_h.empty() || K < static_cast<Eigen::Index>(cut_h.size())
                             ? 0
                             : static_cast<Eigen::Index>(cut_h.size());
  // alpha, then the cut's t and -t (below): no allocation per call.
  thread_local std::vector<double> scratch;
  scratch.resize(static_cast<std::size_t>(P + 2 * d));
  double* alpha = scratch.data();
  Interval qc(0.0), er(0.0);
  double alpha_abs = 0;
  for (Eigen::Index p = 0; p < P; ++p) {
    const auto [i, j] = entries[static_cast<std::size_t>(p)];
    const double f = i == j ? 1.0 : 2.0;  // the off-diagonal entry counts twice
    alpha[p] = f * (w[i] * w[j]);         // the doubling is exact
    const Interval ww = Interval(f) * Interval(w[i]) * Interval(w[j]);
    qc += ww * Interval(centre[p]);
    er += abs(ww) * Interval(rem[p]);
    alpha_abs += std::fabs(alpha[p]) * absum[p];
  }
  // The symbols' part: max over eps in [-1, 1]^K of sum_k t_k eps_k with
  // t_k = sum_p alpha_p a_pk (alpha exact) is sum_k |t_k|. Computed: each alpha_p
  // errs by u |alpha_p|, each t_k by gamma_P sum_p |alpha_p| |a_pk|, and the sum of
  // the K magnitudes by a factor 1 + gamma_K; so the exact value is below
  // (s + (u + gamma_P) sum_p |alpha_p| A_p)(1 + gamma_K), A_p >= sum_k |a_pk|.
  const double gk = gamma_k(static_cast<double>(K + 1)), gp = gamma_k(static_cast<double>(P + 1));
  if (d > 0) {
    double up_cut = 0, lo_cut = 0, fresh = 0;
    cut_extremes(alpha, d, up_cut, lo_cut, fresh);
    // The errors of the t_k (as above) add to either side.
    const double err = up((fresh * gk + 2 * (kU + gp) * alpha_abs * (1 + gk)) * (1 + gk));
    const Interval up_part = Interval(up_cut) + Interval(fresh) + Interval(err) + Interval(er.hi());
    const Interval lo_part = Interval(lo_cut) + Interval(fresh) + Interval(err) + Interval(er.hi());
    hi = (qc + up_part).hi();
    lo = (qc - lo_part).lo();
    return;
  }
  const double s = K > 0 ? affine_detail::combination_abs_sum(coef.data(), K, alpha, P, K) : 0.0;
  const double lin = up((s + 2 * (kU + gp) * alpha_abs * (1 + gk)) * (1 + gk));
  const Interval extra = Interval(lin) + Interval(er.hi());
  hi = (qc + extra).hi();
  lo = (qc - extra).lo();
}

// The centre matrix's top eigenvector (the lower bound's and the cut's direction).
Eigen::VectorXd QuadForms::centre_direction() const {
  Eigen::MatrixXd C(n, n);
  for (std::size_t p = 0; p < entries.size(); ++p) {
    const auto [i, j] = entries[p];
    C(i, j) = C(j, i) = centre[static_cast<Eigen::Index>(p)];
  }
  return top_eigenvector(C);
}

// The same divided by ||w||^2: bounds of the Rayleigh quotient.
void QuadForms::rayleigh(const double* w, double& lo, double& hi) const {
  double l = 0, h = 0;
  range(w, l, h);
  Interval nw(0.0);
  for (Eigen::Index i = 0; i < n; ++i) nw += Interval(w[i]) * Interval(w[i]);
  hi = (Interval(h) / nw).hi();
  lo = (Interval(l) / nw).lo();
}

// An upper bound of lambda_max over the set for n = 2: lambda_max(S) is the
// largest Rayleigh quotient over the unit directions v = (cos t, sin t), t in
// [0, pi) (v and -v give the same). For a computed direction w_i and every unit v
// within angle h of it, v^T S v <= w_i^T S w_i + |(v - w_i)^T S (v + w_i)|
// <= q(w_i) + 2 h ||S||_2 (chord <= angle). The half circle is cut into arcs
// whose ends are evaluated; an arc of angle b - a is within (b - a) / 2 of one of
// its ends, so it is bounded by max(q_a, q_b) + (b - a) ||S||_2. Tighter for short
// arcs: for each matrix X of the set, g(t) = v(t)^T X v(t) = tr/2 + d cos 2t + b sin 2t
// (d = (X00 - X11)/2, b = X01) has |g''| <= 4 sqrt(d^2 + b^2) <= 4 R, so on an arc
// of angle h it lies below the chord between its end values plus h^2 R / 2, and
// the chord lies below max(q_a, q_b). Arcs are refined,
// the worst first, until the worst arc is within a small tolerance of the best
// end value. q(w) is the exact maximum over the symbols' cube (range() above),
// so the only loss against the exact maximum of lambda_max over the set is this
// tolerance: the symbols' vertex enumeration is not needed.
double lambda_max_upper_2(const QuadForms& Q, double stop_above) {
  const double kPi = 3.14159265358979311600;  // fl(pi) < pi: the arcs end at -w_0 exactly
  const int kStart = 16, kMaxEvals = 320;
  const double L = Q.norm_bound;
  const double R = Q.deviation_bound;
  struct Arc {
    double a, b, qa, qb, ub;
    bool operator<(const Arc& o) const { return ub < o.ub; }
  };
  auto q_at = [&](double t) {
    const double w[2] = {std::cos(t), std::sin(t)};
    double lo = 0, hi = 0;
    Q.rayleigh(w, lo, hi);
    return hi;
  };
  // Angle between the computed directions at a and b: b - a, up to the libm and
  // subtraction errors (well below 1e-15).
  auto arc_bound = [&](double a, double b, double qa, double qb) {
    const Interval h(up((b - a) * (1 + 1e-12) + 1e-15));
    // The computed end directions are within 1e-15 of unit vectors at the ends'
    // angles: their quotients are within 2e-15 ||S||_2 of the exact ones.
    const Interval ends = Interval(std::max(qa, qb)) + Interval(2e-15) * Interval(L);
    const Interval first = h * Interval(L), second = sqr(h) * Interval(R) * Interval(0.5);
    return (ends + Interval(std::min(first.hi(), second.hi()))).hi();
  };
  std::priority_queue<Arc> arcs;
  std::vector<double> q(kStart + 1);
  for (int i = 0; i < kStart; ++i) q[static_cast<std::size_t>(i)] = q_at(kPi * i / kStart);
  // The last arc ends at direction -w_0 = (-1, -0), the same quadratic form as w_0 = (1, 0).
  q[kStart] = q[0];
  double best = -std::numeric_limits<double>::infinity();
  for (double v : q) best = std::max(best, v);
  for (int i = 0; i < kStart; ++i) {
    const double a = kPi * i / kStart, b = i + 1 == kStart ? 3.14159265358979356 : kPi * (i + 1) / kStart;
    arcs.push({a, b, q[static_cast<std::size_t>(i)], q[static_cast<std::size_t>(i + 1)],
               arc_bound(a, b, q[static_cast<std::size_t>(i)], q[static_cast<std::size_t>(i + 1)])});
  }
  int evals = kStart;
  while (true) {
    const Arc top = arcs.top();
    // Within 0.01% of the bound, and 0.1% of the forms' own spread (so the
    // refinement never dominates the overestimate on small boxes).
    const double tol = std::max(std::min(1e-4 * std::fabs(best), 1e-3 * Q.spread), 1e-9 * L);
    // Every arc's bound is at least its ends' values: once one exceeds stop_above,
    // so does the result.
    if (!std::isfinite(top.ub) || top.ub - best <= tol || evals >= kMaxEvals || best > stop_above) return top.ub;
    arcs.pop();
    const double mid = 0.5 * (top.a + top.b);
    const double qm = q_at(mid);
    ++evals;
    best = std::max(best, qm);
    arcs.push({top.a, mid, top.qa, qm, arc_bound(top.a, mid, top.qa, qm)});
    arcs.push({mid, top.b, qm, top.qb, arc_bound(mid, top.b, qm, top.qb)});
  }
}

// A lower bound of lambda_max over the set: the Rayleigh quotient at the centre
// matrix's top eigenvector, at its least over the set.
double lambda_max_lower_long(const QuadForms& Q) {
  const Eigen::VectorXd w = Q.centre_direction();
  double lo = 0, hi = 0;
  Q.rayleigh(w.data(), lo, hi);
  return lo;
}

QuadForms::QuadForms(const IMat& S) : n(S.rows()) {
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i; j < n; ++j) entries.emplace_back(i, j);
  const Eigen::Index P = static_cast<Eigen::Index>(entries.size());
  coef.resize(0, P);
  centre.resize(P);
  rem.resize(P);
  absum = Eigen::VectorXd::Zero(P);
  double norm = 0;
  for (Eigen::Index p = 0; p < P; ++p) {
    const auto [i, j] = entries[static_cast<std::size_t>(p)];
    // Both triangles enclose the same real entry; their hull does too.
    const double lo = std::min(S(i, j).lo(), S(j, i).lo()), hi = std::max(S(i, j).hi(), S(j, i).hi());
    finite = finite && std::isfinite(lo) && std::isfinite(hi);
    const double c = 0.5 * lo + 0.5 * hi;
    centre[p] = c;
    // hi - c and c - lo rounded to nearest, one step up: at least the exact ones.
    rem[p] = std::max(next_up(hi - c), next_up(c - lo));
    spread += rem[p];
    const double entry = up(std::fabs(c) + rem[p]);
    norm += i == j ? entry : 2 * entry;
  }
  norm_bound = up(norm * (1 + gamma_k(static_cast<double>(P + 1))));
  if (n == 2 && finite) {
    const double dev =
        0.5 * (std::fabs(centre[0] - centre[2]) + rem[0] + rem[2]) + std::fabs(centre[1]) + rem[1];
    deviation_bound = up(dev * (1 + gamma_k(8)));
  }
  if (!finite) norm_bound = deviation_bound = kInf;
}

// a^T X b = sum_p alpha_p X_p with alpha_p = a_i b_i on the diagonal and
// a_i b_j + a_j b_i off it, X_p = c_p + sum_k a_pk eps_k + d_p (|d_p| <= e_p).
// The computed alpha^_p errs by at most err_p = gamma_3 (|a_i b_j| + |a_j b_i|)
// (err_p itself, computed, is below the exact value by a factor 1 - 2u, which
// gamma_3 against the needed gamma_2 covers).
//  * The centre part sum_p alpha_p c_p, computed in order, is within
//    gamma_{P+1} sum_p |alpha^_p c_p| of its value at alpha^, which is within
//    sum_p err_p |c_p| of the exact one.
//  * The symbols' part sum_k t_k eps_k, t_k = sum_p alpha_p a_pk: over the cube
//    its extremes are +-sum_k |t_k|; with a cut, the first d symbols' share is
//    cut_max of t^ (or of -t^) and the rest's is sum_{k >= d} |t^_k|. The
//    computed t^_k is within gamma_P sum_p |alpha^_p a_pk| of its value at
//    alpha^, which is within sum_p err_p |a_pk| of the exact one; summed over k,
//    below gamma_P sum_p |alpha^_p| A_p + sum_p err_p A_p (A_p >= sum_k |a_pk|),
//    and the computed sum of the magnitudes is within a factor 1 + gamma_K.
//  * The remainders' part is within sum_p (|alpha^_p| + err_p) e_p.
// The few sums over p of nonnegative terms are made safe by up().
namespace {

// The parts of a^T X b over the set that do not need the symbols' sum: alpha
// (alpha_p = a_i b_j + a_j b_i, or a_i b_i on the diagonal, into alpha[0..P)),
// the centre's value and error, the bound of the errors of the t_k, and the
// remainders' part.
struct PairParts {
  double centre_value = 0, centre_err = 0, t_err = 0, rem_part = 0;
};
PairParts pair_parts(const QuadForms& F, const double* a, const double* b, double* alpha) {
  const Eigen::Index P = static_cast<Eigen::Index>(F.entries.size());
  PairParts q;
  double centre_abs = 0, alpha_abs = 0, err_abs = 0, rem_part = 0, err_centre = 0;
  const double g3 = gamma_k(3);
  for (Eigen::Index p = 0; p < P; ++p) {
    const auto [i, j] = F.entries[static_cast<std::size_t>(p)];
    double al = 0, err = 0;
    if (i == j) {
      al = a[i] * b[i];
      err = g3 * std::fabs(al);
    } else {
      const double x = a[i] * b[j], y = a[j] * b[i];
      al = x + y;
      err = g3 * (std::fabs(x) + std::fabs(y));
    }
    alpha[p] = al;
    q.centre_value += al * F.centre[p];
    centre_abs += std::fabs(al * F.centre[p]);
    err_centre += err * std::fabs(F.centre[p]);
    alpha_abs += std::fabs(al) * F.absum[p];
    err_abs += err * F.absum[p];
    rem_part += (std::fabs(al) + err) * F.rem[p];
  }
  q.centre_err = up(gamma_k(static_cast<double>(P + 1)) * up(centre_abs) + up(err_centre));
  q.t_err = up(gamma_k(static_cast<double>(P + 1)) * up(alpha_abs) + up(err_abs));
  q.rem_part = up(rem_part);
  return q;
}

// a^T X b's bounds from its parts and the symbols' part's extremes +up_part, -lo_part.
void pair_range(const PairParts& q, double up_part, double lo_part, double& lo, double& hi) {
  hi = (Interval(q.centre_value) + Interval(q.centre_err) + Interval(up_part) + Interval(q.rem_part)).hi();
  lo = (Interval(q.centre_value) - Interval(q.centre_err) - Interval(lo_part) - Interval(q.rem_part)).lo();
}

}  // namespace

void QuadForms::bilinear_range(const double* a, const double* b, double& lo, double& hi) const {
  const Eigen::Index P = static_cast<Eigen::Index>(entries.size());
  const Eigen::Index d =
      cut_h.empty() || K < static_cast<Eigen::Index>(cut_h.size()) ? 0 : static_cast<Eigen::Index>(cut_h.size());
  thread_local std::vector<double> scratch;
  scratch.resize(static_cast<std::size_t>(P + 2 * d));
  double* alpha = scratch.data();
  const PairParts q = pair_parts(*this, a, b, alpha);
  const double gk = gamma_k(static_cast<double>(K + 1));
  // The symbols' part's extremes, +up_part and -lo_part, and the errors of the t_k.
  double up_part = 0, lo_part = 0;
  if (K > 0) {
    if (d > 0) {
      double up_cut = 0, lo_cut = 0, fresh = 0;
      cut_extremes(alpha, d, up_cut, lo_cut, fresh);
      const double rest = up(fresh * (1 + gk));
      up_part = (Interval(up_cut) + Interval(rest) + Interval(q.t_err)).hi();
      lo_part = (Interval(lo_cut) + Interval(rest) + Interval(q.t_err)).hi();
    } else {
      const double s = affine_detail::combination_abs_sum(coef.data(), K, alpha, P, K);
      up_part = lo_part = up(s * (1 + gk) + q.t_err);
    }
  }
  pair_range(q, up_part, lo_part, lo, hi);
}

// Without a cut, the symbols' parts of all pairs at once: their t = coef^T alpha
// are the columns of one matrix product coef A (A: one column of alpha per pair),
// instead of a pass over coef per pair. The bounds are bilinear_range's: each
// t_k is within gamma_P sum_p |alpha_p| |a_pk| of the exact value in any order
// of summation (FMAs included), which is what t_err bounds, so only the
// rounding of the t_k, not the argument, depends on how the product sums.
Eigen::MatrixXd QuadForms::rotated_bounds(const Eigen::MatrixXd& V) const {
  const Eigen::Index P = static_cast<Eigen::Index>(entries.size()), cols = V.cols();
  Eigen::MatrixXd G(cols, cols);
  auto store = [&](Eigen::Index a, Eigen::Index b, double lo, double hi) {
    G(a, b) = G(b, a) = a == b ? hi : std::max(std::fabs(lo), std::fabs(hi));
  };
  const bool cut = !(cut_h.empty() || K < static_cast<Eigen::Index>(cut_h.size()));
  if (cut || K == 0 || cols < 2) {
    for (Eigen::Index a = 0; a < cols; ++a)
      for (Eigen::Index b = a; b < cols; ++b) {
        double lo = 0, hi = 0;
        bilinear_range(V.col(a).data(), V.col(b).data(), lo, hi);
        store(a, b, lo, hi);
      }
    return G;
  }
  const Eigen::Index pairs = cols * (cols + 1) / 2;
  thread_local Eigen::MatrixXd A, T;
  thread_local std::vector<PairParts> parts;
  A.resize(P, pairs);
  parts.resize(static_cast<std::size_t>(pairs));
  Eigen::Index q = 0;
  for (Eigen::Index a = 0; a < cols; ++a)
    for (Eigen::Index b = a; b < cols; ++b, ++q)
      parts[static_cast<std::size_t>(q)] = pair_parts(*this, V.col(a).data(), V.col(b).data(), A.col(q).data());
  T.resize(K, pairs);
  T.noalias() = coef * A;
  const double gk = gamma_k(static_cast<double>(K + 1));
  q = 0;
  for (Eigen::Index a = 0; a < cols; ++a)
    for (Eigen::Index b = a; b < cols; ++b, ++q) {
      const PairParts& pq = parts[static_cast<std::size_t>(q)];
      const double s = affine_detail::abs_sum(T.col(q).data(), K);
      const double part = up(s * (1 + gk) + pq.t_err);
      double lo = 0, hi = 0;
      pair_range(pq, part, part, lo, hi);
      store(a, b, lo, hi);
    }
  return G;
}

// For every unit v, with T_aa <= G_aa and |T_ab| <= G_ab (a != b):
//   v^T T v <= sum_a G_aa v_a^2 + sum_{a != b} G_ab |v_a| |v_b| = |v|^T G |v|
//           <= lambda_max(G),
// and G has nonnegative off-diagonal entries, so for any positive y
// lambda_max(G) <= max_a (G y)_a / y_a (Collatz-Wielandt, for G + c I >= 0 and
// shifted back). y is G's computed top eigenvector, made positive: any y is
// sound, that one is close to the least bound. Then T = Q^T X Q, and by
// Ostrowski's theorem lambda_max(T) = theta lambda_max(X) with theta between the
// extreme eigenvalues of Q^T Q, in [1 - delta, 1 + delta] for
// delta >= ||Q^T Q - I||_F. So lambda_max(X) <= t / (1 + delta) when the bound t
// of lambda_max(T) is negative, t / (1 - delta) otherwise.
double orthogonality_defect(const Eigen::MatrixXd& Q) {
  const Eigen::Index n = Q.cols();
  if (!Q.allFinite()) return kInf;
  Interval frob(0.0);
  for (Eigen::Index a = 0; a < n; ++a)
    for (Eigen::Index b = 0; b < n; ++b) {
      Interval g = a == b ? Interval(-1.0) : Interval(0.0);
      for (Eigen::Index i = 0; i < Q.rows(); ++i) g += Interval(Q(i, a)) * Interval(Q(i, b));
      frob += sqr(g);
    }
  return next_up(std::sqrt(frob.hi()));
}

double eigenbasis_upper(const Eigen::MatrixXd& Q, const Eigen::MatrixXd& G) {
  const Eigen::Index n = Q.rows();
  if (n == 0 || !Q.allFinite() || !G.allFinite()) return kInf;
  const double delta = orthogonality_defect(Q);
  if (!(delta < 0.5)) return kInf;
  // The bound at a positive y: max_a (G y)_a / y_a, outward.
  auto at = [&](const Eigen::VectorXd& y) {
    double t = -kInf;
    for (Eigen::Index a = 0; a < n; ++a) {
      Interval row(0.0);
      for (Eigen::Index b = 0; b < n; ++b) row += Interval(G(a, b)) * Interval(y[b]);
      t = std::max(t, (Interval(row.hi()) / Interval(y[a])).hi());
    }
    return t;
  };
  double t = at(Eigen::VectorXd::Ones(n));  // Gershgorin's rows of G
  if (n > 1) {
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(G);
    if (es.info() == Eigen::Success) {
      Eigen::VectorXd y = es.eigenvectors().col(n - 1).cwiseAbs();
      const double top = y.maxCoeff();
      if (top > 0 && std::isfinite(top)) {
        y = y.cwiseMax(1e-8 * top);
        t = std::min(t, at(y));
      }
    }
  }
  if (!std::isfinite(t)) return kInf;
  return t < 0 ? (Interval(t) / Interval(next_up(1 + delta))).hi() : (Interval(t) / Interval(next_down(1 - delta))).hi();
}

double lambda_max_upper_rotated(const QuadForms& F) {
  const Eigen::Index n = F.n;
  if (n == 0 || !F.finite) return kInf;
  Eigen::MatrixXd C(n, n);
  for (std::size_t p = 0; p < F.entries.size(); ++p) {
    const auto [i, j] = F.entries[p];
    C(i, j) = C(j, i) = F.centre[static_cast<Eigen::Index>(p)];
  }
  Eigen::MatrixXd Q = Eigen::MatrixXd::Identity(n, n);
  if (n > 1) {
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(C);
    if (es.info() != Eigen::Success) return kInf;
    Q = es.eigenvectors();
  }
  // G: the diagonal's upper bounds, the off-diagonal's magnitudes, of Q^T X Q.
  return eigenbasis_upper(Q, F.rotated_bounds(Q));
}

// Why the vertices: in the centre's eigenbasis an entry coupling the top
// eigenvector to a far eigenvalue (a strongly contracting direction, lambda
// -6 against a top of -0.1) ranges over +-|b| on the box, and the bound above
// pays |b|^2 / gap for it at every point of the set at once, though where b is
// largest the top diagonal entry is not. Here the forms' few largest input
// symbols are enumerated instead: for each fixed value of the others,
// lambda_max is convex in them, so over their cube it is largest at a vertex;
// at a vertex v their part X(v) is one matrix whose couplings its own
// eigenvectors W resolve, and what is left (the other symbols, the remainders,
// X(v)'s rounding) is bounded along W's columns by rotated_bounds, with the
// largest of the other symbols kept as symbols (their signs cancel along W)
// and the rest folded into the entries' remainders. That is
// eigenbasis_upper's premise, Ostrowski for W's departure from orthogonality
// included.
double lambda_max_upper_vertices(const QuadForms& F, Eigen::Index d, int max_symbols, double stop_above,
                                 int kept_symbols) {
  const Eigen::Index n = F.n, K = F.K, P = static_cast<Eigen::Index>(F.entries.size());
  if (n < 2 || !F.finite || !F.cut_h.empty() || max_symbols < 0) return kInf;
  d = std::min(d, K);
  // A symbol's weight: how much it moves the entries (an off-diagonal entry
  // counts twice, as it does in the matrix).
  auto weight_of = [&](Eigen::Index k) {
    double w = 0;
    for (Eigen::Index p = 0; p < P; ++p) {
      const auto [i, j] = F.entries[static_cast<std::size_t>(p)];
      w += (i == j ? 1.0 : 2.0) * std::fabs(F.coef(k, p));
    }
    return w;
  };
  auto heaviest = [&](Eigen::Index from, Eigen::Index to, const std::vector<char>& skip, int most) {
    std::vector<std::pair<double, Eigen::Index>> w;
    for (Eigen::Index k = from; k < to; ++k) {
      if (!skip.empty() && skip[static_cast<std::size_t>(k)]) continue;
      const double x = weight_of(k);
      if (x > 0) w.emplace_back(x, k);
    }
    const std::size_t keep = std::min(w.size(), static_cast<std::size_t>(std::max(most, 0)));
    if (keep < w.size())
      std::partial_sort(w.begin(), w.begin() + static_cast<std::ptrdiff_t>(keep), w.end(),
                        [](const auto& a, const auto& b) {
                          return a.first > b.first || (a.first == b.first && a.second < b.second);
                        });
    std::vector<Eigen::Index> out;
    for (std::size_t q = 0; q < keep; ++q) out.push_back(w[q].second);
    return out;
  };
  const std::vector<Eigen::Index> used = heaviest(0, d, {}, max_symbols);
  // Every vertex's X(v): its midpoint, radius and eigenvectors. X(v)'s midpoint
  // is the perturbation's centre there and its radius joins the remainder.
  // X(v) itself is in the set (the perturbation's symbols at 0), so a vertex whose
  // top eigenvalue exceeds stop_above shows that no bound can come out below it:
  // the vertices are bounded only when none does, the largest first.
  const std::size_t count = std::size_t{1} << used.size();
  struct Vertex {
    Eigen::VectorXd mid, rad;
    Eigen::MatrixXd W;
    double top = 0;
  };
  thread_local std::vector<Vertex> vertices;
  vertices.resize(count);
  Eigen::MatrixXd Xm(n, n);
  for (std::size_t mask = 0; mask < count; ++mask) {
    Vertex& v = vertices[mask];
    v.mid.resize(P);
    v.rad.resize(P);
    for (Eigen::Index p = 0; p < P; ++p) {
      const auto [i, j] = F.entries[static_cast<std::size_t>(p)];
      Interval t(F.centre[p]);
      for (std::size_t b = 0; b < used.size(); ++b) {
        const double c = F.coef(used[b], p);
        t += Interval((mask >> b) & 1 ? c : -c);
      }
      const double mid = t.mid();
      v.rad[p] = std::max((Interval(t.hi()) - Interval(mid)).hi(), (Interval(mid) - Interval(t.lo())).hi());
      v.mid[p] = mid;
      Xm(i, j) = Xm(j, i) = mid;
    }
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Xm);
    if (es.info() != Eigen::Success || !es.eigenvectors().allFinite()) return kInf;
    v.W = es.eigenvectors();
    v.top = es.eigenvalues()[n - 1];
    if (stop_above < kInf && v.top > stop_above) return kInf;
  }
  std::vector<std::size_t> order(count);
  for (std::size_t q = 0; q < count; ++q) order[q] = q;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return vertices[a].top > vertices[b].top || (vertices[a].top == vertices[b].top && a < b);
  });
  std::vector<char> taken(static_cast<std::size_t>(K), 0);
  for (Eigen::Index k : used) taken[static_cast<std::size_t>(k)] = 1;
  const std::vector<Eigen::Index> kept = heaviest(0, K, taken, kept_symbols);
  for (Eigen::Index k : kept) taken[static_cast<std::size_t>(k)] = 1;
  // The perturbation's forms: the kept symbols, and per entry the folded rest
  // (the other symbols' coefficients summed in any order, within gamma_K of the
  // exact sum, and the remainder).
  QuadForms R;
  R.n = n;
  R.K = static_cast<Eigen::Index>(kept.size());
  R.entries = F.entries;
  R.coef.resize(R.K, P);
  R.centre.resize(P);
  R.rem.resize(P);
  R.absum.resize(P);
  Eigen::VectorXd folded(P);
  const double gk = gamma_k(static_cast<double>(K + 1)), gr = gamma_k(static_cast<double>(R.K + 1));
  for (Eigen::Index p = 0; p < P; ++p) {
    const double* c = F.coef.col(p).data();
    double s = 0, kept_sum = 0;
    for (Eigen::Index k = 0; k < K; ++k)
      if (!taken[static_cast<std::size_t>(k)]) s += std::fabs(c[k]);
    for (Eigen::Index q = 0; q < R.K; ++q) {
      R.coef(q, p) = c[kept[static_cast<std::size_t>(q)]];
      kept_sum += std::fabs(R.coef(q, p));
    }
    folded[p] = up(up(s * (1 + gk)) + F.rem[p]);
    R.absum[p] = up(kept_sum * (1 + gr));
  }
  double worst = -kInf;
  for (std::size_t q : order) {
    const Vertex& v = vertices[q];
    for (Eigen::Index p = 0; p < P; ++p) {
      R.centre[p] = v.mid[p];
      R.rem[p] = up(folded[p] + v.rad[p]);
    }
    worst = std::max(worst, eigenbasis_upper(v.W, R.rotated_bounds(v.W)));
    if (!(worst < kInf)) return kInf;
    if (worst > stop_above) return worst;
  }
  return worst;
}

}  // namespace asnde
