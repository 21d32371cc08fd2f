// The affine bounder's residual on forms (short and long) and the eigenvalue
// bounds of its matrices (verify/eigen_bounds.hpp does the linear algebra).
#include "verify/affine_bounds.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "models/error.hpp"
#include "models/metric_impl.hpp"
#include "models/network_impl.hpp"
#include "models/residual_impl.hpp"
#include "verify/affine_bounds_detail.hpp"
#include "verify/eigen_bounds.hpp"
#include "verify/long_affine.hpp"
#include "verify/residual_bounds.hpp"

namespace asnde {
namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

template void assemble_residual<Affine>(const Model&, const EvalOptions&, const Vec<Affine>&, const Vec<Affine>&,
                                        const Vec<Affine>&, ResidualParts<Affine>&,
                                        const Eigen::MatrixXd*, bool);
template void assemble_residual<LongAffine>(const Model&, const EvalOptions&, const Vec<LongAffine>&,
                                            const Vec<LongAffine>&, const Vec<LongAffine>&, ResidualParts<LongAffine>&,
                                            const Eigen::MatrixXd*, bool);

ResidualParts<Affine> affine_residual(const Model& model, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                                      EvalOptions options) {
  if (!affine_supported(model))
    throw InternalError("affine_residual: more coordinates than affine symbols (" + std::to_string(kAffineSymbols) +
                        ")");
  const int n = model.n, m = model.m;
  auto coordinate = [&](int k) { return lo[k] == hi[k] ? Affine(lo[k]) : Affine::symbol(lo[k], hi[k], k); };
  Vec<Affine> x(n), u(m), udot(m);
  for (int i = 0; i < n; ++i) x[i] = coordinate(i);
  for (int j = 0; j < m; ++j) u[j] = coordinate(n + j), udot[j] = coordinate(n + m + j);
  ResidualParts<Affine> parts;
  const ScopedBounderOptions scope(options.bounder);
  assemble_residual<Affine>(model, options, x, u, udot, parts);
  return parts;
}

namespace {

// The symbols any entry of the upper triangle uses.
std::vector<int> symbols_of(const Mat<Affine>& S) {
  std::vector<int> used;
  for (int k = 0; k < kAffineSymbols; ++k) {
    bool any = false;
    for (Eigen::Index i = 0; i < S.rows() && !any; ++i)
      for (Eigen::Index j = i; j < S.cols() && !any; ++j) any = S(i, j).a[k] != 0;
    if (any) used.push_back(k);
  }
  return used;
}

bool all_finite(const Mat<Affine>& S) {
  for (Eigen::Index i = 0; i < S.size(); ++i)
    if (!S(i).is_finite()) return false;
  return true;
}

Mat<LongAffine> long_forms(const Mat<Affine>& S) {
  Mat<LongAffine> L(S.rows(), S.cols());
  for (Eigen::Index i = 0; i < S.size(); ++i) L(i) = LongAffine(S(i));
  return L;
}

// An upper bound of max_a sum_b e_ab (a bound of ||D||_2 for |D| <= e, e symmetric).
double remainder_norm(const Mat<Affine>& S) {
  Interval worst(0.0);
  for (Eigen::Index i = 0; i < S.rows(); ++i) {
    Interval row(0.0);
    for (Eigen::Index j = 0; j < S.cols(); ++j) row += Interval(i <= j ? S(i, j).e : S(j, i).e);
    worst = Interval(std::max(worst.hi(), row.hi()));
  }
  return worst.hi();
}

// Calls f(V) for the linear part S_lin at every vertex of the used symbols, as a
// symmetric interval matrix (upper triangle mirrored). Without vertex enumeration
// (too many symbols) f is called once with the entries' full ranges and
// `with_remainder` set.
template <class F>
void for_each_vertex(const Mat<Affine>& S, F f) {
  const Eigen::Index n = S.rows();
  const std::vector<int> used = symbols_of(S);
  IMat V(n, n);
  if (static_cast<int>(used.size()) > kMaxVertexSymbols) {
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index j = i; j < n; ++j) V(i, j) = V(j, i) = S(i, j).range();
    f(V, true);
    return;
  }
  const std::size_t count = std::size_t{1} << used.size();
  for (std::size_t mask = 0; mask < count; ++mask) {
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index j = i; j < n; ++j) {
        const Affine& s = S(i, j);
        Interval t(s.c);
        for (std::size_t b = 0; b < used.size(); ++b) {
          const double c = s.a[used[b]];
          t += Interval((mask >> b) & 1 ? c : -c);
        }
        V(i, j) = V(j, i) = t;
      }
    f(V, false);
  }
}

}  // namespace

void affine_lambda_max_bounds(const Mat<Affine>& S, double& lower, double& upper) {
  const Eigen::Index n = S.rows();
  lower = -kInf;
  upper = kInf;
  if (n == 0 || !all_finite(S)) return;
  const double rho = remainder_norm(S);
  double worst = -kInf;
  bool ranged = false;
  for_each_vertex(S, [&](const IMat& V, bool with_remainder) {
    double lo = 0, hi = 0;
    lambda_max_bounds(V, lo, hi, false);  // the set is rotated below
    worst = std::max(worst, hi);
    ranged = with_remainder;
  });
  upper = ranged ? worst : (Interval(worst) + Interval(rho)).hi();
  if (n > 2) upper = std::min(upper, lambda_max_upper_rotated(QuadForms(long_forms(S))));

  // Lower: the Rayleigh quotient at the centre matrix's top eigenvector w.
  Eigen::MatrixXd C(n, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i; j < n; ++j) C(i, j) = C(j, i) = S(i, j).c;
  const Eigen::VectorXd w = top_eigenvector(C);
  Interval q0(0.0), rem(0.0), den(0.0);
  Interval q[kAffineSymbols];
  for (Eigen::Index i = 0; i < n; ++i) {
    den += Interval(w[i]) * Interval(w[i]);
    for (Eigen::Index j = 0; j < n; ++j) {
      const Affine& s = i <= j ? S(i, j) : S(j, i);
      const Interval ww = Interval(w[i]) * Interval(w[j]);
      q0 += ww * Interval(s.c);
      for (int k = 0; k < kAffineSymbols; ++k)
        if (s.a[k] != 0) q[k] += ww * Interval(s.a[k]);
      rem += abs(ww) * Interval(s.e);
    }
  }
  Interval num = q0 - rem;
  for (int k = 0; k < kAffineSymbols; ++k) num -= abs(q[k]);
  lower = (Interval(num.lo()) / den).lo();
}

double affine_lambda_min_lower(const Mat<Affine>& S) {
  const Eigen::Index n = S.rows();
  if (n == 0 || !all_finite(S)) return -kInf;
  const double rho = remainder_norm(S);
  double least = kInf;
  bool ranged = false;
  for_each_vertex(S, [&](const IMat& V, bool with_remainder) {
    IMat negV(n, n);
    for (Eigen::Index i = 0; i < V.size(); ++i) negV(i) = -V(i);
    double lo = 0, hi = 0;
    lambda_max_bounds(negV, lo, hi, false);
    least = std::min(least, -hi);
    ranged = with_remainder;
  });
  const double lower = ranged ? least : (Interval(least) - Interval(rho)).lo();
  if (n <= 2) return lower;
  Mat<LongAffine> N = long_forms(S);
  for (Eigen::Index i = 0; i < N.size(); ++i) N(i) = -N(i);
  return std::max(lower, -lambda_max_upper_rotated(QuadForms(N)));
}

BoxBounds affine_box_bounds(const Model& model, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                            EvalOptions options) {
  return affine_box_bounds_from(model, affine_residual(model, lo, hi, options));
}

BoxBounds affine_box_bounds_from(const Model& model, const ResidualParts<Affine>& p) {
  BoxBounds b;
  affine_lambda_max_bounds(p.S, b.r_lower, b.r_upper);
  if (model.metric.is_dual()) {
    // p.M is W = M^-1 (dual_metric_constants).
    double w_lo_unused = 0, w_max = kInf, btb = 0, ete = 0, l = 0;
    affine_lambda_max_bounds(p.M, w_lo_unused, w_max);
    if (model.m > 0) affine_lambda_max_bounds(Mat<Affine>(p.B.transpose() * p.B), l, btb);
    if (model.E.cols() > 0) {
      const Mat<Affine> E = model.E.cast<Affine>();
      affine_lambda_max_bounds(Mat<Affine>(E.transpose() * E), l, ete);
    }
    dual_metric_constants(affine_lambda_min_lower(p.M), w_max, btb, ete, model.m > 0, b);
    return b;
  }
  b.metric_eig_min_lower = affine_lambda_min_lower(p.M);
  double lo_unused = 0, hi_m = kInf;
  affine_lambda_max_bounds(p.M, lo_unused, hi_m);
  b.metric_eig_max_upper = hi_m;
  if (model.m > 0) {
    const Mat<Affine> BtMB = p.B.transpose() * p.M * p.B;
    double l = 0, h = kInf;
    affine_lambda_max_bounds(BtMB, l, h);
    b.b_u_upper = sqrt_up(h);
  } else {
    b.b_u_upper = 0;
  }
  if (model.E.cols() > 0) {
    const Mat<Affine> E = model.E.cast<Affine>();
    const Mat<Affine> EtME = E.transpose() * p.M * E;
    double l = 0, h = kInf;
    affine_lambda_max_bounds(EtME, l, h);
    b.b_w_upper = sqrt_up(h);
  } else {
    b.b_w_upper = 0;
  }
  return b;
}


// ---------------------------------------------------------------------------
// Long forms: the residual with the networks' fresh symbols carried through.

ResidualParts<LongAffine> long_affine_residual(const Model& model, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                                               EvalOptions options, const Eigen::MatrixXd* frame, bool input_jacobian) {
  if (!affine_supported(model))
    throw InternalError("long_affine_residual: more coordinates than affine symbols (" +
                        std::to_string(kAffineSymbols) + ")");
  const int n = model.n, m = model.m;
  auto coordinate = [&](int k) {
    return lo[k] == hi[k] ? LongAffine(lo[k]) : LongAffine(Affine::symbol(lo[k], hi[k], k));
  };
  Vec<LongAffine> x(n), u(m), udot(m);
  for (int i = 0; i < n; ++i) x[i] = coordinate(i);
  for (int j = 0; j < m; ++j) u[j] = coordinate(n + j), udot[j] = coordinate(n + m + j);
  // Symbols: x, u, udot; the monomials of (x, u) (second order) and their cubic
  // symbols (third order, for n + m <= third_order_inputs); the networks' fresh ones.
  const std::size_t nu = static_cast<std::size_t>(n + m), base = static_cast<std::size_t>(n + 2 * m);
  LongMonomials layout;
  if (options.bounder.second_order) {
    layout.base = base;
    layout.nu = nu;
    layout.cubic = options.bounder.keeps_cubic(n + m);
  }
  set_long_monomials(layout);
  set_next_long_symbol(base + static_cast<std::size_t>(layout.nu > 0 ? layout.symbols() : 0));
  ResidualParts<LongAffine> parts;
  const ScopedBounderOptions scope(options.bounder);
  assemble_residual<LongAffine>(model, options, x, u, udot, parts, frame, input_jacobian);
  return parts;
}

namespace {

using affine_detail::kU;
using affine_detail::up;



Mat<LongAffine> negated(const Mat<LongAffine>& S) {
  Mat<LongAffine> N(S.rows(), S.cols());
  for (Eigen::Index i = 0; i < S.size(); ++i) N(i) = -S(i);
  return N;
}

Mat<Affine> folded(const Mat<LongAffine>& S, int d) {
  Mat<Affine> F(S.rows(), S.cols());
  for (Eigen::Index i = 0; i < S.size(); ++i) F(i) = fold_to_affine(S(i), d);
  return F;
}

}  // namespace

double long_lambda_max_upper(const std::function<const Mat<LongAffine>&()>& S_of, const QuadForms& Q,
                             int short_symbols, double stop_above, double vertex_stop_above) {
  if (!Q.finite) return kInf;
  if (Q.n == 1) return S_of()(0, 0).range().hi();
  if (Q.n == 2) return lambda_max_upper_2(Q, stop_above);
  // n > 2: the centre's eigenbasis, then, where that does not decide, the
  // input symbols' vertices, each in its own eigenbasis (the folded forms'
  // vertices, Gershgorin's bound at each, only where both fail).
  const double rotated = lambda_max_upper_rotated(Q);
  if (rotated < kInf) {
    // Only while the vertices could come out below the eigenbasis bound, too.
    const double stop = std::min(stop_above, vertex_stop_above);
    if (!(stop > -kInf) || (rotated <= stop && stop < kInf)) return rotated;
    // The other symbols kept as symbols, as many as the work cap allows (each
    // vertex's pairs cost K P (n + 1) n / 2 multiply-adds; the others folded).
    const double entries = 0.5 * static_cast<double>(Q.n * (Q.n + 1));
    const double vertices = std::ldexp(1.0, std::min(kEigenVertexSymbols, short_symbols));
    const double per_symbol = entries * entries * vertices;
    const int kept = static_cast<int>(std::min(static_cast<double>(Q.K), std::floor(kEigenVertexWork / per_symbol)));
    return std::min(rotated, lambda_max_upper_vertices(Q, short_symbols, kEigenVertexSymbols,
                                                       std::min(stop, rotated), kept));
  }
  double lo_unused = 0, upper = kInf;
  affine_lambda_max_bounds(folded(S_of(), short_symbols), lo_unused, upper);
  return upper;
}

double long_lambda_max_upper(const Mat<LongAffine>& S, const QuadForms& Q, int short_symbols,
                             double stop_above, double vertex_stop_above) {
  return long_lambda_max_upper([&]() -> const Mat<LongAffine>& { return S; }, Q, short_symbols, stop_above,
                               vertex_stop_above);
}

void long_lambda_max_bounds(const Mat<LongAffine>& S, int short_symbols, double& lower, double& upper,
                            double vertex_stop_above) {
  lower = -kInf;
  upper = kInf;
  if (S.rows() == 0) return;
  const QuadForms Q(S);
  if (!Q.finite) return;
  lower = lambda_max_lower_long(Q);
  upper = long_lambda_max_upper(S, Q, short_symbols, kInf, vertex_stop_above);
}

double long_lambda_min_lower(const Mat<LongAffine>& S, int short_symbols) {
  const Eigen::Index n = S.rows();
  if (n == 0) return -kInf;
  if (n > 2) {
    const Mat<LongAffine> N = negated(S);
    return std::max(affine_lambda_min_lower(folded(S, short_symbols)), -lambda_max_upper_rotated(QuadForms(N)));
  }
  double lo_unused = 0, hi = kInf;
  long_lambda_max_bounds(negated(S), short_symbols, lo_unused, hi);
  return -hi;
}

void long_metric_bounds(const Model& model, const ResidualParts<LongAffine>& p, BoxBounds& b) {
  const int d = model.n + 2 * model.m;
  if (model.metric.is_dual()) {
    // p.M is W = M^-1 (dual_metric_constants).
    double w_lo_unused = 0, w_max = kInf, btb = 0, ete = 0, l = 0;
    long_lambda_max_bounds(p.M, d, w_lo_unused, w_max);
    if (model.m > 0) long_lambda_max_bounds(Mat<LongAffine>(p.B.transpose() * p.B), d, l, btb);
    if (model.E.cols() > 0) {
      const Mat<LongAffine> E = model.E.cast<LongAffine>();
      long_lambda_max_bounds(Mat<LongAffine>(E.transpose() * E), d, l, ete);
    }
    dual_metric_constants(long_lambda_min_lower(p.M, d), w_max, btb, ete, model.m > 0, b);
    return;
  }
  b.metric_eig_min_lower = long_lambda_min_lower(p.M, d);
  double lo_unused = 0, hi_m = kInf;
  long_lambda_max_bounds(p.M, d, lo_unused, hi_m);
  b.metric_eig_max_upper = hi_m;
  if (model.m > 0) {
    const Mat<LongAffine> BtMB = p.B.transpose() * p.M * p.B;
    double l = 0, h = kInf;
    long_lambda_max_bounds(BtMB, d, l, h);
    b.b_u_upper = sqrt_up(h);
  } else {
    b.b_u_upper = 0;
  }
  if (model.E.cols() > 0) {
    const Mat<LongAffine> E = model.E.cast<LongAffine>();
    const Mat<LongAffine> EtME = E.transpose() * p.M * E;
    double l = 0, h = kInf;
    long_lambda_max_bounds(EtME, d, l, h);
    b.b_w_upper = sqrt_up(h);
  } else {
    b.b_w_upper = 0;
  }
}

BoxBounds long_affine_box_bounds_from(const Model& model, const ResidualParts<LongAffine>& p) {
  BoxBounds b;
  long_lambda_max_bounds(p.S, model.n + 2 * model.m, b.r_lower, b.r_upper);
  long_metric_bounds(model, p, b);
  return b;
}


}  // namespace asnde
