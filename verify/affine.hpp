#pragma once
// Affine forms with a rigorous remainder: the scalar of the verifier's affine
// (first-order Taylor model / zonotope) bounder.
//
// A value is  c + sum_i a_i eps_i + [-e, e],  eps_i in [-1, 1] the box's input
// symbols (one per coordinate of z = (x, u, udot)), e >= 0 a remainder that holds
// everything nonlinear and every rounding error. Affine operations keep the
// symbols exactly, so the dependency between f, A, M and dM on the box's inputs
// survives every product instead of being thrown away as in interval arithmetic;
// products and activations add a remainder quadratic in the box width.
//
// Soundness argument (the value enclosed contains the exact real result for every
// real input of the box):
//  * Every coefficient is computed in round-to-nearest. Each + - * / of doubles
//    errs by at most u |fl(result)| + eta/2 (u = 2^-53, eta = 2^-1074, IEEE 754);
//    each operation adds u times the sum of the magnitudes of the values it
//    computed to the remainder, since a coefficient error multiplies an
//    |eps_i| <= 1.
//  * A remainder is a sum / product of at most a few hundred nonnegative doubles,
//    whose computed value is below the exact one by at most a factor 1 - gamma_400
//    (gamma_k = k u / (1 - k u) < 5e-14); up() multiplies it by 1 + 2^-40 (9.1e-13)
//    and adds 2^-1000, far more than all underflow terms (eta per operation).
//  * Nonlinear functions g (tanh, sigmoid, softplus) are linearized over the
//    input's range [l, h] by the better of the min-range linearization (as DeepZ
//    does: alpha = min g', so g(t) - alpha t is nondecreasing and lies between its
//    values at l and h) and a centred Taylor form with an interval enclosure of
//    g'' (affine_detail::linearize); interval.hpp encloses g, g' and g'' with the
//    libm error widening. Then g(x) = alpha x + zeta +- delta.
//  * NaN anywhere (from inf - inf) makes the consumer give up on the box
//    (is_finite() false), which is sound: the box stays undecided.
#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <limits>
#include <vector>

#include "models/network.hpp"
#include "verify/activation_bounds.hpp"
#include "verify/interval.hpp"

namespace asnde {

/// Input symbols an affine form carries; z = (x, u, udot) has n + 2m of them.
constexpr int kAffineSymbols = 16;

namespace affine_detail {
// The rounding module's terms (verify/rounding.hpp).
using rounding::kU;
using rounding::up;

/// The magnitude sums below run over 32 interleaved partial sums: four blocks of
/// eight lanes, each lane's sum in its own register (a single chain of vector
/// additions would wait on the adder's latency), then the blocks added lane by
/// lane, the eight lanes pairwise, and the tail. The order is fixed whatever the
/// address of the data (Eigen's reductions start at the first aligned element, so
/// their rounding, and with it the verifier's results, would depend on where the
/// data lie in memory). As any order, within gamma_n of the exact sum.
using Lanes = Eigen::Array<double, 8, 1>;
using LanesMap = Eigen::Map<const Lanes>;

inline double reduce_lanes(const Lanes& a0, const Lanes& a1, const Lanes& a2, const Lanes& a3, double tail) {
  const Lanes s = (a0 + a1) + (a2 + a3);
  return (((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7]))) + tail;
}

/// sum_j |v_j| over j < n, in the fixed order above.
inline double abs_sum(const double* v, Eigen::Index n) {
  Lanes a0 = Lanes::Zero(), a1 = Lanes::Zero(), a2 = Lanes::Zero(), a3 = Lanes::Zero();
  Eigen::Index j = 0;
  for (; j + 32 <= n; j += 32) {
    a0 += LanesMap(v + j).abs();
    a1 += LanesMap(v + j + 8).abs();
    a2 += LanesMap(v + j + 16).abs();
    a3 += LanesMap(v + j + 24).abs();
  }
  for (; j + 8 <= n; j += 8) a0 += LanesMap(v + j).abs();
  double tail = 0;
  for (; j < n; ++j) tail += std::fabs(v[j]);
  return reduce_lanes(a0, a1, a2, a3, tail);
}

/// sum_k |t_k| over k < n, t_k = sum_{p < P} alpha_p c[p * stride + k] (each t_k
/// summed over p in order), the t_k in abs_sum's order: the product of a matrix
/// stored column by column with alpha and the sum of its magnitudes in one pass,
/// without the product's vector. The computed value of each t_k is within
/// gamma_P sum_p |alpha_p c_pk| of the exact one, the sum as abs_sum's.
/// Pc > 0 fixes P at compile time (the loop over p unrolled), Pc = 0 takes it at run time.
template <int Pc>
inline double combination_abs_sum_impl(const double* c, Eigen::Index stride, const double* alpha, Eigen::Index P,
                                       Eigen::Index n) {
  const Eigen::Index np = Pc > 0 ? Pc : P;
  // Returns the evaluated lanes (returning t.abs() would return an expression
  // that refers to the local t).
  auto block = [&](Eigen::Index k) -> Lanes {
    Lanes t = Lanes::Zero();
    for (Eigen::Index p = 0; p < np; ++p) t += alpha[p] * LanesMap(c + p * stride + k);
    return t.abs();
  };
  Lanes a0 = Lanes::Zero(), a1 = Lanes::Zero(), a2 = Lanes::Zero(), a3 = Lanes::Zero();
  Eigen::Index k = 0;
  for (; k + 32 <= n; k += 32) {
    a0 += block(k);
    a1 += block(k + 8);
    a2 += block(k + 16);
    a3 += block(k + 24);
  }
  for (; k + 8 <= n; k += 8) a0 += block(k);
  double tail = 0;
  for (; k < n; ++k) {
    double t = 0;
    for (Eigen::Index p = 0; p < np; ++p) t += alpha[p] * c[p * stride + k];
    tail += std::fabs(t);
  }
  return reduce_lanes(a0, a1, a2, a3, tail);
}

inline double combination_abs_sum(const double* c, Eigen::Index stride, const double* alpha, Eigen::Index P,
                                  Eigen::Index n) {
  switch (P) {  // the layouts of 2 x 2 and 3 x 3 symmetric matrices
    case 3: return combination_abs_sum_impl<3>(c, stride, alpha, P, n);
    case 6: return combination_abs_sum_impl<6>(c, stride, alpha, P, n);
    default: return combination_abs_sum_impl<0>(c, stride, alpha, P, n);
  }
}

/// sum_j |a x_j + b y_j| and sum_j |a x_j - b y_j| over j < n, in abs_sum's order.
inline void polar_abs_sums(const double* x, const double* y, Eigen::Index n, double a, double b, double& plus,
                           double& minus) {
  Lanes p0 = Lanes::Zero(), p1 = Lanes::Zero(), p2 = Lanes::Zero(), p3 = Lanes::Zero();
  Lanes m0 = Lanes::Zero(), m1 = Lanes::Zero(), m2 = Lanes::Zero(), m3 = Lanes::Zero();
  auto block = [&](Eigen::Index j, Lanes& ap, Lanes& am) {
    const Lanes p = a * LanesMap(x + j), q = b * LanesMap(y + j);
    ap += (p + q).abs();
    am += (p - q).abs();
  };
  Eigen::Index j = 0;
  for (; j + 32 <= n; j += 32) {
    block(j, p0, m0);
    block(j + 8, p1, m1);
    block(j + 16, p2, m2);
    block(j + 24, p3, m3);
  }
  for (; j + 8 <= n; j += 8) block(j, p0, m0);
  double tp = 0, tm = 0;
  for (; j < n; ++j) {
    const double p = a * x[j], q = b * y[j];
    tp += std::fabs(p + q);
    tm += std::fabs(p - q);
  }
  plus = reduce_lanes(p0, p1, p2, p3, tp);
  minus = reduce_lanes(m0, m1, m2, m3, tm);
}

/// The bilinear part of a product of two forms,
///   P = (sum_j x_j eps_j + ex eta) (sum_j y_j eps_j + ey eta'),
/// lies in [mid - rad, mid + rad] for all eps, eta, eta' in [-1, 1].
struct Bilinear {
  double mid = 0, rad = 0;
};

/// The bilinear part of x * y, for forms whose first n coefficients x[0..n) and
/// y[0..n) multiply the same symbols; coefficients that only one form has enter
/// as the sums of their magnitudes, tail_x and tail_y. sx and sy are the sums of
/// |x_j| and |y_j| over all coefficients, ex and ey the remainders, terms the
/// number of coefficients summed.
/// Polarization: for a, b > 0, P = ((aX + bY)^2 - (aX - bY)^2) / (4ab), and
/// |aX +- bY| <= T+- = (sum_j |a x_j +- b y_j|) + a ex + b ey, so
/// P lies in [-T-^2, T+^2] / (4ab). With a = |y|_1 + ey and b = |x|_1 + ex both
/// ends lie within the usual (|x|_1 + ex)(|y|_1 + ey) (any positive a, b would
/// be sound); the range is narrower where the two sign patterns differ (both
/// T+- shrink) and one-sided where they agree (T- small: P is nearly
/// nonnegative), as for the product of a neuron's slope and a tangent that both
/// follow the same inputs.
/// Rounding: each computed |fl(fl(a x_j) +- fl(b y_j))| is within
/// 3u (|a x_j| + |b y_j|) of the exact term, and a computed sum of k
/// nonnegative terms (any order) is within gamma_k of the exact one; the bounds
/// are widened by both (with 2 gamma_k + 4u for the sums of |x_j| and |y_j| that
/// the first term uses), then computed in outward-rounded interval arithmetic.
/// The scalar end of bilinear_part from the sums T+- (plus, minus) before their
/// widening, in outward-rounded interval arithmetic: the reference.
inline Bilinear bilinear_from_sums_intervals(double plus, double minus, double a, double b, double sx, double sy,
                                             double ex, double ey, double g) {
  Bilinear r;
  const Interval grow(1.0, 1.0 + 4 * g + 8 * kU);
  const Interval A(a), B(b);
  const Interval slack = Interval(4 * kU) * (A * Interval(sx) + B * Interval(sy)) * grow;
  const Interval tail = A * Interval(ex) + B * Interval(ey);
  const Interval den = Interval(4.0) * A * B;
  const double tp = ((Interval(plus) * grow + slack) + tail).hi();
  const double tm = ((Interval(minus) * grow + slack) + tail).hi();
  const double hi = (sqr(Interval(tp)) / den).hi();
  const double lo = -(sqr(Interval(tm)) / den).hi();
  r.mid = 0.5 * lo + 0.5 * hi;
  r.rad = std::max((Interval(hi) - Interval(r.mid)).hi(), (Interval(r.mid) - Interval(lo)).hi());
  return r;
}

/// The same, bit for bit, without the intervals' lower ends: every operand is a
/// nonnegative finite double, so each interval operation's upper end is the
/// rounded result of the operands' upper ends one ulp up (next_up), and the
/// denominator's lower end the rounded product one ulp down. A fifth of the
/// operations; inputs that are not all finite, or a denominator that is not
/// positive, take the reference.
inline Bilinear bilinear_from_sums(double plus, double minus, double a, double b, double sx, double sy, double ex,
                                   double ey, double g) {
  if (!(std::isfinite(plus) && std::isfinite(minus) && std::isfinite(a) && std::isfinite(b) && std::isfinite(sx) &&
        std::isfinite(sy) && std::isfinite(ex) && std::isfinite(ey) && plus >= 0 && minus >= 0 && sx >= 0 &&
        sy >= 0 && ex >= 0 && ey >= 0))
    return bilinear_from_sums_intervals(plus, minus, a, b, sx, sy, ex, ey, g);
  const double gh = 1.0 + 4 * g + 8 * kU;
  const double slack = next_up(next_up(4 * kU * next_up(next_up(a * sx) + next_up(b * sy))) * gh);
  const double tail = next_up(next_up(a * ex) + next_up(b * ey));
  const double den_lo = next_down(next_down(4.0 * a) * b);
  if (!(den_lo > 0)) return bilinear_from_sums_intervals(plus, minus, a, b, sx, sy, ex, ey, g);
  const double tp = next_up(next_up(next_up(plus * gh) + slack) + tail);
  const double tm = next_up(next_up(next_up(minus * gh) + slack) + tail);
  const double hi = next_up(next_up(tp * tp) / den_lo);
  const double lo = -next_up(next_up(tm * tm) / den_lo);
  Bilinear r;
  r.mid = 0.5 * lo + 0.5 * hi;
  r.rad = std::max(next_up(hi - r.mid), next_up(r.mid - lo));
  return r;
}

/// Scales: the formula holds for any a, b > 0, so a = |y|_1 + ey and b = |x|_1 +
/// ex are both multiplied by one power of two that brings a b near 1: 4 a b then
/// neither underflows nor overflows (two factors of 1e-301, a zero network output
/// carrying only rounding terms, made 4 a b zero and the bound NaN). Rounding
/// below the normal range: a product or sum that lands among the subnormals is
/// off by up to half the smallest subnormal, not by u of its value, so each of
/// the n + 2 terms of T+- gets 4 smallest subnormals more (tiny_slack) where
/// the relative slack does not already cover them; the scalar end rounds up by
/// next_up, which holds there too. The power of two is exact in the normal range,
/// so there the bounds are those of the unscaled a, b bit for bit.
inline double tiny_slack(Eigen::Index n) {
  return static_cast<double>(n + 2) * 4.0 * std::numeric_limits<double>::denorm_min();
}

inline Bilinear bilinear_part(const double* x, const double* y, Eigen::Index n, double tail_x, double tail_y,
                              double sx, double sy, double ex, double ey, std::size_t terms) {
  double a = sy + ey, b = sx + ex;
  if (!(a > 0) || !(b > 0)) return Bilinear{};  // one factor has no bilinear part: P = 0
  if (std::isfinite(a) && std::isfinite(b)) {
    int ea = 0, eb = 0;
    std::frexp(a, &ea);
    std::frexp(b, &eb);
    const int k = -((ea + eb) / 2);
    a = std::ldexp(a, k);
    b = std::ldexp(b, k);
    if (!(a > 0) || !(b > 0)) a = sy + ey, b = sx + ex;  // (cannot happen: a b near 1)
  }
  const double tiny = tiny_slack(n);
  double plus = a * tail_x + b * tail_y, minus = plus;
  if (n > 0) {
    double sp = 0, sm = 0;
    polar_abs_sums(x, y, n, a, b, sp, sm);
    plus += sp;
    minus += sm;
  }
  // Above 2^-900 the relative slack 4u (a sx + b sy) of bilinear_from_sums
  // already exceeds (n + 2) 4 subnormals by far (results stay as they were).
  if (!(a * sx + b * sy >= 0x1p-900)) {
    plus = next_up(plus + tiny);
    minus = next_up(minus + tiny);
  }
  const double k = static_cast<double>(terms) + 2;
  const double g = rounding::gamma(k);
  return bilinear_from_sums(plus, minus, a, b, sx, sy, ex, ey, g);
}

/// A lower bound of bilinear_part's radius for the same sx, sy, ex, ey (any x,
/// y, tails and terms), without its pass over the coefficients: a b / 4 for
/// a = sy + ey, b = sx + ex. The radius is at least (T+^2 + T-^2) / (8 a b) >=
/// (T+ + T-)^2 / (16 a b), and the polarization sums T+ + T- are at least
/// a (sx + ex) + b (sy + ey) = 2 a b (|p + q| + |p - q| >= |p| + |q| termwise,
/// every widening only adds). sx and sy may exceed the exact magnitude sums by
/// their gamma factors, and this product rounds: 1 - 2^-30 covers both for
/// forms of up to 10^6 coefficients. Attained by x = (1, 1), y = (1, -1).
inline double bilinear_radius_floor(double sx, double sy, double ex, double ey) {
  return (sx + ex) * (sy + ey) * (0.25 * (1 - 0x1p-30));
}

/// A bound of |Lx Ry + Rx Ly| for Lx = sum_k x_k eps_k and Ly = sum_k y_k eps_k
/// over the same symbols eps_k in [-1, 1] (k < n), and any Rx, Ry with
/// |Rx| <= A, |Ry| <= B (the parts of two factors past their input symbols, in
/// a product whose Lx Ly is kept): |Lx| B + A |Ly| is convex in eps, so largest
/// at a vertex sigma, where it is max over t, s = +-1 of
/// sigma . (t B x + s A y) <= sum_k |B x_k + (s / t) A y_k|. The larger of the
/// two sums is at most B |x|_1 + A |y|_1 (the bound taken with each factor at
/// its own worst vertex), and smaller where the factors' sign patterns differ.
/// sx >= |x|_1 and sy >= |y|_1. Rounding: each computed term is within
/// 3u (|B x_k| + |A y_k|) of the exact one and the sum within gamma_n of the
/// computed terms' (polar_abs_sums); both widen the result. inf where not finite.
inline double linear_cross_bound(const double* x, const double* y, Eigen::Index n, double A, double B, double sx,
                                 double sy) {
  if (!(std::isfinite(A) && std::isfinite(B) && std::isfinite(sx) && std::isfinite(sy)))
    return std::numeric_limits<double>::infinity();
  if (n <= 0) return 0.0;
  double plus = 0, minus = 0;
  polar_abs_sums(x, y, n, B, A, plus, minus);
  const Interval grow(1.0, 1.0 + rounding::gamma(static_cast<double>(n + 2)) + 2 * kU);
  const Interval slack = Interval(4 * kU) * (Interval(B) * Interval(sx) + Interval(A) * Interval(sy));
  const double r = (Interval(std::max(plus, minus)) * grow + slack).hi();
  return std::isfinite(r) ? r : std::numeric_limits<double>::infinity();
}

/// Second-order terms as monomial symbols of the first d input symbols:
/// eta_kl = eps_k eps_l (k < l) and eta_kk = 2 eps_k^2 - 1, all in [-1, 1], so
/// that a form may carry them as any other symbol. monomial_index numbers them
/// (k <= l) from 0 to monomial_count(d) - 1.
inline Eigen::Index monomial_count(Eigen::Index d) { return d * (d + 1) / 2; }
/// The most monomials a product keeps (of 16 input symbols).
constexpr Eigen::Index kMaxMonomials = 136;
inline Eigen::Index monomial_index(Eigen::Index k, Eigen::Index l, Eigen::Index d) {
  return k * d - k * (k - 1) / 2 + (l - k);
}
/// a (sum_k x_k eps_k)(sum_l y_l eps_l) over the first d coefficients, as
///   sum_k a x_k y_k (1 + eta_kk) / 2 + sum_{k<l} a (x_k y_l + x_l y_k) eta_kl:
/// adds to mono[monomial_index(k, l, d)] and to centre. Returns a bound of the
/// magnitudes of the values computed (the caller's rounding term is u times it).
inline double add_monomials(const double* x, const double* y, Eigen::Index d, double a, double* mono, double& centre) {
  double acc = 0;
  for (Eigen::Index k = 0; k < d; ++k)
    for (Eigen::Index l = k; l < d; ++l) {
      double& m = mono[monomial_index(k, l, d)];
      if (k == l) {
        const double t = 0.5 * (a * (x[k] * y[k]));
        m += t;
        centre += t;
        acc += 3 * std::fabs(t) + std::fabs(m) + std::fabs(centre);
      } else {
        const double t = a * (x[k] * y[l] + x[l] * y[k]);
        m += t;
        acc += 4 * std::fabs(a) * (std::fabs(x[k] * y[l]) + std::fabs(x[l] * y[k])) + std::fabs(m);
      }
    }
  return acc;
}

/// Third-order terms as cubic symbols of the first d input symbols, in the
/// product basis of Chebyshev polynomials (T1 = eps, T2 = 2 eps^2 - 1,
/// T3 = 4 eps^3 - 3 eps), so that each lies in [-1, 1]: for k < l < m
/// eps_k eps_l eps_m, for k < m T2(eps_k) eps_m and eps_k T2(eps_m), and
/// T3(eps_k). cubic_index numbers the sorted triples k <= l <= m from 0 to
/// cubic_count(d) - 1 in lexicographic order.
inline Eigen::Index cubic_count(Eigen::Index d) { return d * (d + 1) * (d + 2) / 6; }
/// The most (x, u) symbols whose cubic symbols a form keeps (cubic_count(8) = 120).
constexpr Eigen::Index kMaxCubicInputs = 8;
constexpr Eigen::Index kMaxCubics = 120;
inline Eigen::Index cubic_index(Eigen::Index k, Eigen::Index l, Eigen::Index m, Eigen::Index d) {
  // Triples before k: all of [0, d) less those inside [k, d); then the pairs
  // (l', m') of [k, d) before l; then m - l.
  const auto T = [](Eigen::Index s) { return s * (s + 1) * (s + 2) / 6; };
  const auto P = [](Eigen::Index s) { return s * (s + 1) / 2; };
  return (T(d) - T(d - k)) + (P(d - k) - P(d - l)) + (m - l);
}
inline void sort3(Eigen::Index& k, Eigen::Index& l, Eigen::Index& m) {
  if (k > l) std::swap(k, l);
  if (l > m) std::swap(l, m);
  if (k > l) std::swap(k, l);
}

/// Where eps_i times the monomial q goes in the cubic basis (see
/// add_linear_times_monomials): the cubic symbol, and the linear symbol that
/// takes half of it (-1: none, the cubic symbol takes it all).
struct LinearTimesMonomial {
  std::int16_t cubic, linear;
};
/// The table for d input symbols (1 <= d <= kMaxCubicInputs), row i, column q:
/// made once per d, read by every thread.
inline const LinearTimesMonomial* linear_times_monomial_table(Eigen::Index d) {
  struct Tables {
    std::vector<LinearTimesMonomial> t[kMaxCubicInputs + 1];
    Tables() {
      for (Eigen::Index n = 1; n <= kMaxCubicInputs; ++n) {
        const Eigen::Index M = monomial_count(n);
        t[n].resize(static_cast<std::size_t>(n * M));
        for (Eigen::Index i = 0; i < n; ++i)
          for (Eigen::Index b = 0; b < n; ++b)
            for (Eigen::Index c = b; c < n; ++c) {
              LinearTimesMonomial& e = t[n][static_cast<std::size_t>(i * M + monomial_index(b, c, n))];
              Eigen::Index k = i, l = b, m = c;
              sort3(k, l, m);
              e.cubic = static_cast<std::int16_t>(cubic_index(k, l, m, n));
              e.linear = -1;
              if (b < c && i == b) e.linear = static_cast<std::int16_t>(c);       // eps_b^2 eps_c
              else if (b < c && i == c) e.linear = static_cast<std::int16_t>(b);  // eps_b eps_c^2
              else if (b == c && i == b) e.linear = static_cast<std::int16_t>(b); // eps_b T2(eps_b)
            }
      }
    }
  };
  static const Tables tables;
  return tables.t[d].data();
}

/// a (sum_k x_k eps_k)(the monomial part q of a form), over d input symbols, in
/// the cubic basis plus linear terms: eps_a eps_b eps_c for distinct a, b, c is
/// a cubic symbol; eps_b^2 eps_c = (eps_c + T2(eps_b) eps_c) / 2;
/// eps_a T2(eps_b) is a cubic symbol for a != b, and eps_b T2(eps_b) =
/// (eps_b + T3(eps_b)) / 2. Adds to lin[k] and cubic[cubic_index]. Returns a
/// bound of the magnitudes of the values computed (the caller's rounding term
/// is u times it). d <= kMaxCubicInputs.
inline double add_linear_times_monomials(const double* x, const double* q, Eigen::Index d, double a, double* lin,
                                         double* cubic) {
  const LinearTimesMonomial* table = linear_times_monomial_table(d);
  const Eigen::Index M = monomial_count(d);
  double acc = 0;
  for (Eigen::Index i = 0; i < d; ++i) {
    if (x[i] == 0) continue;
    const double ax = a * x[i];
    const LinearTimesMonomial* row = table + i * M;
    for (Eigen::Index j = 0; j < M; ++j) {
      if (q[j] == 0) continue;
      // Two roundings (a x_i, then times q_j); the halving is exact.
      const double t = ax * q[j];
      if (row[j].linear < 0) {
        double& c = cubic[row[j].cubic];
        c += t;
        acc += 3 * std::fabs(t) + std::fabs(c);
      } else {
        double& c = cubic[row[j].cubic];
        double& l = lin[row[j].linear];
        const double h = 0.5 * t;
        c += h;
        l += h;
        acc += 6 * std::fabs(h) + std::fabs(c) + std::fabs(l);
      }
    }
  }
  return acc;
}

/// a (sum_k x_k eps_k)^3 over d input symbols, in the cubic basis plus linear
/// terms: eps_k^3 = (3 eps_k + T3(eps_k)) / 4, 3 eps_k^2 eps_l =
/// 3 (eps_l + T2(eps_k) eps_l) / 2 (k != l), 6 eps_k eps_l eps_m (k < l < m).
/// Adds to lin and cubic; returns a bound of the magnitudes computed, each value
/// within u of it per rounding (at most five roundings per term).
inline double add_linear_cubed(const double* x, Eigen::Index d, double a, double* lin, double* cubic) {
  double acc = 0;
  auto put = [&](double& target, double t) {
    target += t;
    acc += 6 * std::fabs(t) + std::fabs(target);
  };
  for (Eigen::Index k = 0; k < d; ++k) {
    if (x[k] == 0) continue;
    const double x2 = x[k] * x[k], ax2 = a * x2;
    const double c3 = ax2 * x[k];
    put(lin[k], 0.75 * c3);
    put(cubic[cubic_index(k, k, k, d)], 0.25 * c3);
    for (Eigen::Index l = 0; l < d; ++l) {
      if (l == k || x[l] == 0) continue;
      const double t = 1.5 * (ax2 * x[l]);
      put(lin[l], t);
      put(cubic[k < l ? cubic_index(k, k, l, d) : cubic_index(l, k, k, d)], t);
    }
    for (Eigen::Index l = k + 1; l < d; ++l)
      for (Eigen::Index m = l + 1; m < d; ++m) put(cubic[cubic_index(k, l, m, d)], 6 * ((a * x[k]) * (x[l] * x[m])));
  }
  return acc;
}
}  // namespace affine_detail

class Affine {
 public:
  double c = 0;                    ///< centre
  double a[kAffineSymbols] = {};   ///< coefficients of the symbols
  double e = 0;                    ///< remainder radius, >= 0

  Affine() = default;
  Affine(double v) : c(v) {}  // NOLINT: a constant, exactly

  /// The input symbol k over [lo, hi]: centre and radius chosen so that
  /// [c - r, c + r] contains [lo, hi].
  static Affine symbol(double lo, double hi, int k) {
    Affine x;
    x.c = 0.5 * lo + 0.5 * hi;
    const double r = std::max((Interval(hi) - Interval(x.c)).hi(), (Interval(x.c) - Interval(lo)).hi());
    if (r > 0) x.a[k] = r;
    return x;
  }

  /// sum_i |a_i| (rounded; an upper bound after up()).
  double linear_radius() const {
    double s = 0;
    for (double v : a) s += std::fabs(v);
    return s;
  }
  /// The range [c - R, c + R], R = sum |a_i| + e, outward.
  Interval range() const {
    const double R = affine_detail::up(linear_radius() + e);
    return Interval::outward(c - R, c + R);
  }
  bool is_finite() const {
    double s = c + e;
    for (double v : a) s += v;
    return std::isfinite(s);
  }
  /// Magnitude sum of everything stored: for rounding terms.
  double magnitude() const { return std::fabs(c) + linear_radius(); }
};

inline Affine operator-(const Affine& x) {
  Affine r;
  r.c = -x.c;
  for (int i = 0; i < kAffineSymbols; ++i) r.a[i] = -x.a[i];
  r.e = x.e;
  return r;
}

inline Affine operator+(const Affine& x, const Affine& y) {
  Affine r;
  r.c = x.c + y.c;
  for (int i = 0; i < kAffineSymbols; ++i) r.a[i] = x.a[i] + y.a[i];
  r.e = affine_detail::up(x.e + y.e + affine_detail::kU * r.magnitude());
  return r;
}

inline Affine operator-(const Affine& x, const Affine& y) { return x + (-y); }

/// x * s for a double s.
inline Affine scaled(const Affine& x, double s) {
  Affine r;
  r.c = x.c * s;
  for (int i = 0; i < kAffineSymbols; ++i) r.a[i] = x.a[i] * s;
  r.e = affine_detail::up(x.e * std::fabs(s) + affine_detail::kU * r.magnitude());
  return r;
}

/// x / s for a double s != 0.
inline Affine divided(const Affine& x, double s) {
  Affine r;
  r.c = x.c / s;
  for (int i = 0; i < kAffineSymbols; ++i) r.a[i] = x.a[i] / s;
  r.e = affine_detail::up(x.e / std::fabs(s) + affine_detail::kU * r.magnitude());
  return r;
}

inline Affine operator*(const Affine& x, const Affine& y) {
  using affine_detail::kU;
  Affine r;
  r.c = x.c * y.c;
  double acc = std::fabs(r.c), sx = 0, sy = 0;
  for (int i = 0; i < kAffineSymbols; ++i) {
    const double p = x.c * y.a[i], q = y.c * x.a[i];
    r.a[i] = p + q;
    acc += std::fabs(p) + std::fabs(q) + std::fabs(r.a[i]);
    sx += std::fabs(x.a[i]);
    sy += std::fabs(y.a[i]);
  }
  // The bilinear part (lx + ex)(ly + ey), by polarization.
  const affine_detail::Bilinear bl =
      affine_detail::bilinear_part(x.a, y.a, kAffineSymbols, 0, 0, sx, sy, x.e, y.e, kAffineSymbols);
  r.c += bl.mid;
  acc += std::fabs(r.c) + std::fabs(bl.mid);
  // (x_c + lx + ex)(y_c + ly + ey) - x_c y_c - x_c ly - y_c lx
  //   = x_c ey + y_c ex + (lx + ex)(ly + ey), the last in bl.
  const double rem = std::fabs(x.c) * y.e + std::fabs(y.c) * x.e + bl.rad;
  r.e = affine_detail::up(rem + kU * acc);
  return r;
}

/// x^2, with (sum a_i eps_i)^2 in [0, (sum |a_i|)^2] centred (tighter than x * x,
/// whose bilinear remainder allows negative squares).
inline Affine sqr(const Affine& x) {
  using affine_detail::kU;
  Affine r;
  double sx = 0;
  for (int i = 0; i < kAffineSymbols; ++i) sx += std::fabs(x.a[i]);
  // sum |a_i| of kAffineSymbols terms: the exact value is below sx / (1 - gamma_17).
  const double SAu = (Interval(sx) / Interval(1.0 - rounding::gamma(17.0))).hi();
  const double h = 0.5 * (SAu * SAu), cc = x.c * x.c;
  r.c = cc + h;
  double acc = cc + h + std::fabs(r.c);
  for (int i = 0; i < kAffineSymbols; ++i) {
    r.a[i] = 2.0 * x.c * x.a[i];  // 2 * (c a_i): the doubling is exact
    acc += std::fabs(r.a[i]);
  }
  // (c + l + e)^2 - c^2 - 2 c l = l^2 + 2 (c + l) e + e^2, l^2 in [0, SAu^2] = h +- quad.
  const double quad = std::max(h, ((Interval(SAu) * Interval(SAu)) - Interval(h)).hi());
  const double rem = quad + 2.0 * (std::fabs(x.c) + sx) * x.e + x.e * x.e;
  r.e = affine_detail::up(rem + kU * acc);
  return r;
}

/// The same form (all coefficients equal); Eigen's product kernels compare their
/// scaling factor with one this way.
inline bool operator==(const Affine& x, const Affine& y) {
  if (x.c != y.c || x.e != y.e) return false;
  for (int i = 0; i < kAffineSymbols; ++i)
    if (x.a[i] != y.a[i]) return false;
  return true;
}
inline bool operator!=(const Affine& x, const Affine& y) { return !(x == y); }

inline Affine& operator+=(Affine& x, const Affine& y) { return x = x + y; }
inline Affine& operator-=(Affine& x, const Affine& y) { return x = x - y; }
inline Affine& operator*=(Affine& x, const Affine& y) { return x = x * y; }

namespace affine_detail {

/// A polynomial c[0] + c[1] y + ... + c[deg] y^deg in y = tanh or y = sigmoid -
/// 1/2, whose coefficients (small integers and halves) are exact doubles: the
/// activations' derivatives, for tight enclosures of their ranges.
struct Poly {
  int deg = 0;
  double c[7] = {};
};
/// p' in y; (k + 1) c[k + 1] is exact for these coefficients.
constexpr Poly derivative(const Poly& p) {
  Poly d;
  d.deg = p.deg > 0 ? p.deg - 1 : 0;
  for (int k = 0; k < p.deg; ++k) d.c[k] = (k + 1) * p.c[k + 1];
  return d;
}
inline Interval horner(const Poly& p, const Interval& y) {
  Interval r(p.c[p.deg]);
  for (int k = p.deg - 1; k >= 0; --k) r = r * y + Interval(p.c[k]);
  return r;
}
/// p at a point y with |y| <= 1 in plain double arithmetic: Horner's computed
/// value is within gamma(2 deg) sum_k |c_k| |y|^k <= gamma(2 deg) sum_k |c_k| of
/// p(y) (Higham, Accuracy and Stability of Numerical Algorithms, section 5.1;
/// one more u for summing the |c_k|, and an absolute 1e-300 for underflow, at
/// most deg halves of the smallest subnormal), so that interval, stepped
/// outward, holds it: a fifth of horner's cost on a point.
inline Interval horner_at(const Poly& p, double y) {
  if (!(std::fabs(y) <= 1)) return horner(p, Interval(y));
  double v = p.c[p.deg], s = std::fabs(p.c[p.deg]);
  for (int k = p.deg - 1; k >= 0; --k) {
    v = v * y + p.c[k];
    s += std::fabs(p.c[k]);
  }
  const double err = rounding::gamma(2.0 * p.deg + 1) * s + 1e-300;
  return Interval::outward(v - err, v + err);
}
/// p over [m - h, m + h] inside [-1, 1] for a tiny h: p(y) = p(m) + p'(xi)(y - m)
/// with |p'(xi)| <= |p'(m)| + h max |p''|, and |p''| <= sum_k k (k - 1) |c_k| on
/// [-1, 1]; the bound's few roundings are covered by the factor 1 + 1e-12.
inline Interval near_point(const Poly& p, const Poly& dp, double m, double h) {
  if (!(std::fabs(m) + h <= 1)) return horner(p, Interval(m - h, m + h));
  double s2 = 0;
  for (int k = 2; k <= p.deg; ++k) s2 += k * (k - 1) * std::fabs(p.c[k]);
  const Interval d = horner_at(dp, m), v = horner_at(p, m);
  const double slope = std::max(std::fabs(d.lo()), std::fabs(d.hi())) + h * s2;
  const double e = h * slope * (1 + 1e-12);
  return Interval::outward(v.lo() - e, v.hi() + e);
}
/// An enclosure of p's range over y in [a, b], much tighter than Horner's (or a
/// factored form's) interval evaluation, which loses the dependency between the
/// factors: where p' (dp) keeps its sign over a piece, p is monotone there and
/// its range is the hull of its values at the piece's ends (point evaluations);
/// otherwise the piece is halved, to `depth` levels, and a piece still holding
/// a turning point is bounded by the mean-value form p(m) + p'(piece)(piece - m)
/// intersected with Horner's enclosure. Every evaluation is outward, so each
/// piece's enclosure holds p there.
inline Interval poly_range(const Poly& p, const Poly& dp, double a, double b, int depth = 4) {
  if (!(a <= b)) return Interval::entire();  // NaN ends
  const Interval Y(a, b), D = horner(dp, Y);
  if (D.lo() >= 0 || D.hi() <= 0) return join(horner(p, Interval(a)), horner(p, Interval(b)));
  const double m = 0.5 * (a + b);
  if (depth == 0 || !(a < m && m < b)) {
    const Interval mv = horner(p, Interval(m)) + D * (Y - Interval(m)), direct = horner(p, Y);
    return Interval(std::max(mv.lo(), direct.lo()), std::min(mv.hi(), direct.hi()));
  }
  return join(poly_range(p, dp, a, m, depth - 1), poly_range(p, dp, m, b, depth - 1));
}
/// The real roots of p' (the turning points of p), each in a small bracket
/// [lo, hi] over which p' changes sign (checked by outward evaluation at both
/// ends, so a root lies inside). With as many disjoint brackets as p' has
/// degree, they hold all its roots; count is -1 where that could not be shown.
struct TurningPoints {
  int count = -1;
  double lo[6] = {}, hi[6] = {};
};
/// The turning points of a polynomial whose derivative is dp, found by sign
/// changes of dp on a grid of [-1, 1]
/// (offset so that no grid point is a root), refined by bisection. Only the
/// brackets' checks make them sound; the search only places them.
inline TurningPoints turning_points(const Poly& dp) {
  TurningPoints t;
  if (dp.deg == 0 || dp.deg > 6) return t;
  auto f = [&](double y) { return horner(dp, Interval(y)).mid(); };
  constexpr int kGrid = 4096;
  const double h = 2.0 / kGrid;
  int count = 0;
  for (int i = 0; i < kGrid; ++i) {
    double a = -1 + (i + 0.37) * h, b = a + h;
    if (f(a) * f(b) >= 0) continue;
    if (count == dp.deg) return t;  // more sign changes than roots: the grid is wrong
    for (int k = 0; k < 80; ++k) {
      const double m = 0.5 * (a + b);
      (f(a) * f(m) <= 0 ? b : a) = m;
    }
    const double r = 0.5 * (a + b);
    bool ok = false;
    for (double d = 1e-12; d <= 1e-6 && !ok; d *= 10) {
      const Interval L = horner(dp, Interval(r - d)), H = horner(dp, Interval(r + d));
      ok = (L.hi() < 0 && H.lo() > 0) || (L.lo() > 0 && H.hi() < 0);
      if (ok) t.lo[count] = r - d, t.hi[count] = r + d;
    }
    if (!ok || (count > 0 && !(t.hi[count - 1] < t.lo[count]))) return t;
    ++count;
  }
  if (count == dp.deg) t.count = count;
  return t;
}
/// p's range over y in Y (T = tanh(X) or u = sigmoid(X) - 1/2): p's extremes
/// over [a, b] are at a, b or at turning points inside, each of which lies in
/// one of the brackets, where p is bounded over the bracket's part in [a, b]
/// (near_point: the part is tiny and p' vanishes in it, so the bound is tight
/// to rounding). Where the turning
/// points are not known, poly_range.
template <const Poly& P>
Interval range_of(const Interval& Y) {
  static constexpr Poly dP = derivative(P);
  static const TurningPoints tp = turning_points(dP);
  const double a = Y.lo(), b = Y.hi();
  if (tp.count < 0 || !(a <= b)) return poly_range(P, dP, a, b);
  Interval r = join(horner_at(P, a), horner_at(P, b));
  for (int i = 0; i < tp.count; ++i) {
    if (!(tp.hi[i] >= a && tp.lo[i] <= b)) continue;
    const double lo = std::max(tp.lo[i], a), hi = std::min(tp.hi[i], b), m = 0.5 * (lo + hi);
    r = join(r, near_point(P, dP, m, std::max(m - lo, hi - m)));
  }
  return r;
}
/// The derivatives of tanh in T = tanh, expanded: tanh'' = 2 T^3 - 2 T,
/// tanh^(3) = (1 - T^2)(6 T^2 - 2), tanh^(4) = 8 T (1 - T^2)(2 - 3 T^2),
/// tanh^(5) = 8 (1 - T^2)(2 - 15 T^2 + 15 T^4).
inline constexpr Poly kTanh3{4, {-2, 0, 8, 0, -6}};
inline constexpr Poly kTanh4{5, {0, 16, 0, -40, 0, 24}};
inline constexpr Poly kTanh5{6, {16, 0, -136, 0, 240, 0, -120}};
/// The derivatives of sigmoid in u = sigmoid - 1/2, expanded: sigmoid'' =
/// (1/4 - u^2)(-2 u), sigmoid^(3) = (1/4 - u^2)(6 u^2 - 1/2), sigmoid^(4) =
/// -2 u (1/4 - u^2)(12 u^2 - 2), sigmoid^(5) = (1/4 - u^2)(120 u^4 - 30 u^2 + 1).
inline constexpr Poly kSigmoid2{3, {0, -0.5, 0, 2}};
inline constexpr Poly kSigmoid3{4, {-0.125, 0, 2, 0, -6}};
inline constexpr Poly kSigmoid4{5, {0, 1, 0, -10, 0, 24}};
inline constexpr Poly kSigmoid5{6, {0.25, 0, -8.5, 0, 60, 0, -120}};


// The activations as interval functions. eval(t) gives g, g' and g'' on t from
// one library call (tanh or sigmoid; softplus adds its own); over_x(at_lo, at_hi)
// encloses g'' over [lo, hi] from the evaluations at the ends (tanh and sigmoid
// are increasing, so their values over [lo, hi] are the hull of the ends'); g'
// is unimodal with its maximum at 0 for tanh and sigmoid and increasing for
// softplus, so its least value over [lo, hi] is at an end.
//
// Derivatives also keep the library function's value they were made from
// (tanh or sigmoid: `base`), so that g3_at gives g''' at the same point
// without calling the library again (the second-order forms' rest). base(t)
// is that function, from_base(t, base(t)) = eval(t), and g3_over_base and
// FourthDerivative::over_base take its range over an argument's range: a value
// and a slope of the same neuron share one evaluation (affine_network.cpp).
struct Derivatives {
  Interval g, g1, g2, base;
};
struct TanhFns {
  static constexpr bool kMonotone = true;
  // tanh' = 1 - T^2, tanh'' = -2 T (1 - T^2), T = tanh.
  static Interval second(const Interval& T) { return Interval(-2.0) * T * (Interval(1.0) - sqr(T)); }
  static Interval base(const Interval& t) { return tanh(t); }
  static Derivatives from_base(const Interval&, const Interval& T) { return {T, Interval(1.0) - sqr(T), second(T), T}; }
  static Derivatives eval(const Interval& t) { return from_base(t, base(t)); }
  static Interval g2_over(const Derivatives& lo, const Derivatives& hi) { return second(join(lo.g, hi.g)); }
  /// Convex for t <= 0, concave for t >= 0 (chord_linearization).
  static constexpr bool kInflectsAtZero = true;
  /// About the t >= 0 (concave) or t <= 0 (convex) with tanh'(t) = s, NaN if none;
  /// only tightness depends on its accuracy.
  static double stationary(double s, bool concave) {
    const double t = std::atanh(std::sqrt(1.0 - s));
    return concave ? t : -t;
  }
  /// tanh''' = (1 - T^2)(6 T^2 - 2) from T = tanh; over X, and at eval's point
  /// (the second-order forms' remainder).
  static Interval g3_of(const Interval& T) {
    const Interval T2 = sqr(T);
    return (Interval(1.0) - T2) * (Interval(6.0) * T2 - Interval(2.0));
  }
  static Interval g3_over_base(const Interval& T) { return range_of<kTanh3>(T); }
  static Interval g3_over_x(const Interval& X) { return g3_over_base(base(X)); }
  static Interval g3_at(const Derivatives& F) { return g3_of(F.base); }
  static Interval range() { return Interval(-1.0, 1.0); }
};
struct SigmoidFns {
  static constexpr bool kMonotone = true;
  // sigmoid' = s (1 - s) = 1/4 - (s - 1/2)^2, sigmoid'' = s (1 - s) (1 - 2 s).
  static Interval first(const Interval& s) { return Interval(0.25) - sqr(s - Interval(0.5)); }
  static Interval second(const Interval& s) { return first(s) * (Interval(1.0) - Interval(2.0) * s); }
  static Interval base(const Interval& t) { return sigmoid(t); }
  static Derivatives from_base(const Interval&, const Interval& s) { return {s, first(s), second(s), s}; }
  static Derivatives eval(const Interval& t) { return from_base(t, base(t)); }
  static Interval g2_over(const Derivatives& lo, const Derivatives& hi) { return second(join(lo.g, hi.g)); }
  static constexpr bool kInflectsAtZero = true;
  /// sigmoid'(t) = s at sigmoid(t) = (1 +- sqrt(1 - 4 s)) / 2.
  static double stationary(double s, bool concave) {
    const double r = std::sqrt(1.0 - 4.0 * s), v = concave ? 0.5 * (1 + r) : 0.5 * (1 - r);
    return std::log(v / (1 - v));
  }
  /// 1 - 6 s + 6 s^2 = 6 (s - 1/2)^2 - 1/2, centred so that its enclosure over
  /// a range of s is the polynomial's range there (its sign where it has one).
  static Interval curvature_factor(const Interval& s) {
    return Interval(6.0) * sqr(s - Interval(0.5)) - Interval(0.5);
  }
  /// sigmoid''' = s (1 - s)(1 - 6 s + 6 s^2) over X.
  static Interval third(const Interval& s) { return first(s) * curvature_factor(s); }
  static Interval g3_over_base(const Interval& s) { return range_of<kSigmoid3>(s - Interval(0.5)); }
  static Interval g3_over_x(const Interval& X) { return g3_over_base(base(X)); }
  static Interval g3_at(const Derivatives& F) { return third(F.base); }
  static Interval range() { return Interval(0.0, 1.0); }
};
/// The real roots of y^3 + p y + q = 0 for p < 0 (Viete's trigonometric form
/// where there are three, Cardano's otherwise), into y; returns their number.
/// Plain double arithmetic: the roots only place tangent points, where any point
/// is sound.
inline int depressed_cubic_roots(double p, double q, double y[3]) {
  const double disc = 4 * p * p * p + 27 * q * q;
  if (disc <= 0) {
    const double m = 2 * std::sqrt(-p / 3);
    const double phi = std::acos(std::clamp(3 * q / (p * m), -1.0, 1.0)) / 3;
    for (int k = 0; k < 3; ++k) y[k] = m * std::cos(phi - 2.0943951023931957 * k);  // 2 pi / 3
    return 3;
  }
  const double s = std::sqrt(disc / 108);
  y[0] = std::cbrt(-q / 2 + s) + std::cbrt(-q / 2 - s);
  return 1;
}
/// The points t where a slope function's derivative, 2 y^3 + 2 p y in y = y(t)
/// (|y| < limit), equals alpha: the roots of y^3 + p y - alpha / 2 inside, mapped
/// back by to_t; into t, returning their number.
template <class ToT>
int cubic_stationary(double p, double alpha, double limit, ToT to_t, double t[3]) {
  double y[3];
  const int n = depressed_cubic_roots(p, -alpha / 2, y);
  int m = 0;
  for (int i = 0; i < n; ++i)
    if (std::fabs(y[i]) < limit) t[m++] = to_t(y[i]);
  return m;
}

/// tanh' = 1 - tanh^2 itself, for the slope of a tanh neuron: g = 1 - T^2,
/// g' = -2 T (1 - T^2), g'' = (1 - T^2)(6 T^2 - 2). Not monotone: convex for
/// |t| > atanh(1/sqrt(3)), concave inside.
struct TanhSlopeFns {
  static constexpr bool kMonotone = false;
  static Interval second(const Interval& T) {
    const Interval T2 = sqr(T);
    return (Interval(1.0) - T2) * (Interval(6.0) * T2 - Interval(2.0));
  }
  static Interval base(const Interval& t) { return tanh(t); }
  static Derivatives from_base(const Interval&, const Interval& T) {
    return {Interval(1.0) - sqr(T), TanhFns::second(T), second(T), T};
  }
  static Derivatives eval(const Interval& t) { return from_base(t, base(t)); }
  static Interval g2_over_x(const Interval& X) { return range_of<kTanh3>(tanh(X)); }
  /// g''' = tanh'''' = 8 T (1 - T^2)(2 - 3 T^2) from T = tanh; over X, and at
  /// eval's point (the second-order forms' remainder).
  static Interval g3_of(const Interval& T) {
    const Interval T2 = sqr(T);
    return Interval(8.0) * T * (Interval(1.0) - T2) * (Interval(2.0) - Interval(3.0) * T2);
  }
  static Interval g3_over_base(const Interval& T) { return range_of<kTanh4>(T); }
  static Interval g3_over_x(const Interval& X) { return g3_over_base(base(X)); }
  static Interval g3_at(const Derivatives& F) { return g3_of(F.base); }
  static Interval range() { return Interval(0.0, 1.0); }
  /// g'' = 0 at t = +-atanh(1/sqrt(3)) (to double precision; piecewise_chord
  /// keeps a band around each and checks the sign of g'' on every piece).
  static constexpr double kInflections[2] = {-0.6584789484624084, 0.6584789484624084};
  /// The points where g' = alpha: 2 T^3 - 2 T = alpha, T = tanh(t).
  static int stationary(double alpha, double t[3]) {
    return cubic_stationary(-1.0, alpha, 1.0, [](double T) { return std::atanh(T); }, t);
  }
};
/// sigmoid' = s (1 - s) itself, for the slope of a sigmoid neuron: g = s (1 - s),
/// g' = s (1 - s)(1 - 2 s), g'' = s (1 - s)(1 - 6 s + 6 s^2). Not monotone:
/// convex for |t| > log((3 + sqrt(3)) / (3 - sqrt(3))), concave inside.
struct SigmoidSlopeFns {
  static constexpr bool kMonotone = false;
  static Interval second(const Interval& s) {
    return SigmoidFns::first(s) * SigmoidFns::curvature_factor(s);
  }
  static Interval base(const Interval& t) { return sigmoid(t); }
  static Derivatives from_base(const Interval&, const Interval& s) {
    return {SigmoidFns::first(s), SigmoidFns::second(s), second(s), s};
  }
  static Derivatives eval(const Interval& t) { return from_base(t, base(t)); }
  static Interval g2_over_x(const Interval& X) { return range_of<kSigmoid3>(sigmoid(X) - Interval(0.5)); }
  /// g''' = sigmoid'''' = s (1 - s)(1 - 2 s)(1 - 12 s + 12 s^2) from s = sigmoid,
  /// in u = s - 1/2: -2 u (1/4 - u^2)(12 u^2 - 2); over X, and at eval's point.
  static Interval g3_of(const Interval& s) {
    const Interval u = s - Interval(0.5), u2 = sqr(u);
    return Interval(-2.0) * u * (Interval(0.25) - u2) * (Interval(12.0) * u2 - Interval(2.0));
  }
  static Interval g3_over_base(const Interval& s) { return range_of<kSigmoid4>(s - Interval(0.5)); }
  static Interval g3_over_x(const Interval& X) { return g3_over_base(base(X)); }
  static Interval g3_at(const Derivatives& F) { return g3_of(F.base); }
  static Interval range() { return Interval(0.0, 0.25); }
  static constexpr double kInflections[2] = {-1.3169578969248166, 1.3169578969248166};
  /// The points where g' = alpha: with u = s - 1/2, 2 u^3 - u / 2 = alpha.
  static int stationary(double alpha, double t[3]) {
    return cubic_stationary(-0.25, alpha, 0.5, [](double u) { return std::log((0.5 + u) / (0.5 - u)); }, t);
  }
};
struct SoftplusFns {
  static constexpr bool kMonotone = true;
  // softplus' = sigmoid, softplus'' = sigmoid'.
  static Interval base(const Interval& t) { return sigmoid(t); }
  static Derivatives from_base(const Interval& t, const Interval& s) { return {softplus(t), s, SigmoidFns::first(s), s}; }
  static Derivatives eval(const Interval& t) { return from_base(t, base(t)); }
  static Interval g2_over(const Derivatives& lo, const Derivatives& hi) {
    return SigmoidFns::first(join(lo.g1, hi.g1));
  }
  /// Convex everywhere.
  static constexpr bool kInflectsAtZero = false;
  /// softplus'(t) = sigmoid(t) = s at t = log(s / (1 - s)).
  static double stationary(double s, bool) { return std::log(s / (1 - s)); }
  /// softplus''' = sigmoid'' over X.
  static Interval g3_over_base(const Interval& s) { return range_of<kSigmoid2>(s - Interval(0.5)); }
  static Interval g3_over_x(const Interval& X) { return g3_over_base(base(X)); }
  static Interval g3_at(const Derivatives& F) { return SigmoidFns::second(F.base); }
  static Interval range() { return Interval::entire(); }
};

/// The fourth derivative of an activation over X, for the third-order forms'
/// rest (affine_network.cpp): the fourth derivatives of tanh and sigmoid are
/// their slopes' third, softplus's is sigmoid's third; the slopes' (the fifth
/// derivatives of tanh and sigmoid) by their polynomials in tanh and sigmoid.
template <class Fns>
struct FourthDerivative {
  static constexpr bool kHas = false;
  static Interval over_base(const Interval&) { return Interval::entire(); }
  static Interval over_x(const Interval&) { return Interval::entire(); }
};
template <>
struct FourthDerivative<TanhFns> {
  static constexpr bool kHas = true;
  static Interval over_base(const Interval& T) { return TanhSlopeFns::g3_over_base(T); }
  static Interval over_x(const Interval& X) { return over_base(tanh(X)); }
};
template <>
struct FourthDerivative<SigmoidFns> {
  static constexpr bool kHas = true;
  static Interval over_base(const Interval& s) { return SigmoidSlopeFns::g3_over_base(s); }
  static Interval over_x(const Interval& X) { return over_base(sigmoid(X)); }
};
template <>
struct FourthDerivative<SoftplusFns> {
  static constexpr bool kHas = true;
  static Interval over_base(const Interval& s) { return SigmoidFns::g3_over_base(s); }
  static Interval over_x(const Interval& X) { return over_base(sigmoid(X)); }
};

template <>
struct FourthDerivative<TanhSlopeFns> {
  // The fifth derivative of tanh, 8 (1 - T^2)(2 - 15 T^2 + 15 T^4): the slope's fourth.
  static constexpr bool kHas = true;
  static Interval over_base(const Interval& T) { return range_of<kTanh5>(T); }
  static Interval over_x(const Interval& X) { return over_base(tanh(X)); }
};
template <>
struct FourthDerivative<SigmoidSlopeFns> {
  // The fifth derivative of sigmoid, (1/4 - u^2)(120 u^4 - 30 u^2 + 1), u = s - 1/2.
  static constexpr bool kHas = true;
  static Interval over_base(const Interval& s) { return range_of<kSigmoid5>(s - Interval(0.5)); }
  static Interval over_x(const Interval& X) { return over_base(sigmoid(X)); }
};

/// The tangent of e(t) = g(t) - alpha t at t0, over [a, b]: an enclosure of
/// e(t0) + e'(t0)(t - t0) for t in [a, b] (t0 is clamped into [a, b]; a NaN t0
/// becomes b). Where e is convex on [a, b] its lower end bounds e there from
/// below, where e is concave its upper end from above, for any t0: the
/// stationary point only makes it tight.
template <class Fns>
Interval tangent_over(double a, double b, double t0, const Interval& A) {
  if (!(t0 >= a && t0 <= b)) t0 = t0 < a ? a : b;
  const Derivatives D = Fns::eval(Interval(t0));
  return D.g - A * Interval(t0) + (D.g1 - A) * (Interval(a, b) - Interval(t0));
}

/// The chord's linearization of g over the finite X = [l, h] (g monotone, convex
/// for t <= 0 and concave for t >= 0, or convex): alpha the slope of the chord
/// (any alpha would be sound), and the range of e(t) = g(t) - alpha t from its
/// curvature, e'' = g'': on a part of X where e is convex its maximum is at the
/// part's ends, and its minimum is above the tangent at any point t0 of the part,
///   e(t) >= e(t0) + e'(t0)(t - t0),
/// taken at t0 near the stationary point g'(t0) = alpha (where the tangent is
/// flat, so that the bound is tight to second order in t0's error); where e is
/// concave, the same with max and min exchanged. Every value is an outward
/// interval enclosure (the libm error included), so a t0 anywhere in the part is
/// sound. Around an inflection (X across 0) and on long ranges the remainder is
/// several times below min-range's and the centred Taylor's: over [-1, 1] for
/// tanh, 0.082 against 0.34 and 0.38.
template <class Fns>
bool chord_linearization(const Interval& X, Linearization& out) {
  const double l = X.lo(), h = X.hi();
  if (!(h > l)) return false;
  const Derivatives L = Fns::eval(Interval(l)), H = Fns::eval(Interval(h));
  const double alpha = (H.g.mid() - L.g.mid()) / (h - l);
  if (!(alpha > 0) || !std::isfinite(alpha)) return false;
  const Interval A(alpha);
  auto e = [&](double t) { return Fns::eval(Interval(t)).g - A * Interval(t); };
  auto tangent = [&](double a, double b, double t0) { return tangent_over<Fns>(a, b, t0, A); };
  Interval hi_part = join(e(l), e(h)), lo_part = hi_part;  // the ends
  if (Fns::kInflectsAtZero) {
    if (h > 0) {  // concave on [max(l, 0), h]: its maximum by the tangent
      const double a = std::max(l, 0.0);
      hi_part = join(hi_part, tangent(a, h, Fns::stationary(alpha, true)));
      lo_part = join(lo_part, e(a));
    }
    if (l < 0) {  // convex on [l, min(h, 0)]: its minimum by the tangent
      const double b = std::min(h, 0.0);
      lo_part = join(lo_part, tangent(l, b, Fns::stationary(alpha, false)));
      hi_part = join(hi_part, e(b));
    }
  } else {  // convex on X
    lo_part = join(lo_part, tangent(l, h, Fns::stationary(alpha, false)));
  }
  out.alpha = alpha;
  out.upper = hi_part.hi();
  out.lower = lo_part.lo();
  return std::isfinite(out.lower) && std::isfinite(out.upper);
}

/// The chord's linearization of a g that is not monotone (the slope functions):
/// alpha the chord's slope again, and the range of e(t) = g(t) - alpha t piece by
/// piece. X is cut at g's inflections (Fns::kInflections), each kept inside a
/// band of width 2e-6. On a piece where the enclosure of g'' over it has one sign,
/// e is convex (or concave) there: its maximum (minimum) is at the piece's ends
/// and its minimum (maximum) lies on the far side of the tangent at any t0 of the
/// piece, t0 taken at a stationary point g'(t0) = alpha inside it where there is
/// one (Fns::stationary), at an end otherwise. On a band, or on any piece where
/// that sign is not proven, e's natural interval extension G(piece) - alpha piece.
/// Soundness rests on the sign checks and the outward enclosures alone: the
/// inflections and the stationary points only place the cuts and the tangents.
/// For tanh' the remainder over [-3, 3] is 0.495 (half sech^2's range there)
/// where the centred Taylor form's is 13.4; over [0, 2], 0.098 against 1.39.
template <class Fns>
bool piecewise_chord(const Interval& X, Linearization& out) {
  const double l = X.lo(), h = X.hi();
  if (!(h > l)) return false;
  const Derivatives L = Fns::eval(Interval(l)), H = Fns::eval(Interval(h));
  const double alpha = (H.g.mid() - L.g.mid()) / (h - l);
  if (!std::isfinite(alpha)) return false;
  const Interval A(alpha);
  double roots[3];
  const int nroots = Fns::stationary(alpha, roots);
  // The cuts: l, each inflection's band inside (l, h), h; and e at each.
  constexpr double kBand = 1e-6;
  constexpr std::size_t kMaxCuts = 2 + 2 * std::size(Fns::kInflections);
  double cuts[kMaxCuts];
  Interval ecut[kMaxCuts];
  int ncuts = 0;
  cuts[ncuts++] = l;
  for (double c : Fns::kInflections) {
    const double a = std::max(c - kBand, l), b = std::min(c + kBand, h);
    if (a > cuts[ncuts - 1] && a < h) cuts[ncuts++] = a;
    if (b > cuts[ncuts - 1] && b < h) cuts[ncuts++] = b;
  }
  cuts[ncuts++] = h;
  ecut[0] = L.g - A * Interval(l);
  ecut[ncuts - 1] = H.g - A * Interval(h);
  for (int k = 1; k + 1 < ncuts; ++k) ecut[k] = Fns::eval(Interval(cuts[k])).g - A * Interval(cuts[k]);
  Interval range = ecut[0];
  for (int k = 0; k < ncuts; ++k) range = join(range, ecut[k]);  // e at every cut
  for (int k = 0; k + 1 < ncuts; ++k) {
    const double a = cuts[k], b = cuts[k + 1];
    const Interval P(a, b), G2 = Fns::g2_over_x(P);
    const int sign = G2.lo() >= 0 ? 1 : G2.hi() <= 0 ? -1 : 0;
    if (sign == 0) {
      range = join(range, Fns::eval(P).g - A * P);
      continue;
    }
    // e's maximum (convex) or minimum (concave) is at the piece's ends: joined above.
    const Interval &ea = ecut[k], &eb = ecut[k + 1];
    // The tangent's point: a stationary point in the piece, else the end where
    // e is least (convex) or greatest (concave).
    double t0 = sign > 0 ? (ea.mid() <= eb.mid() ? a : b) : (ea.mid() >= eb.mid() ? a : b);
    for (int i = 0; i < nroots; ++i)
      if (roots[i] >= a && roots[i] <= b) t0 = roots[i];
    const Interval T = tangent_over<Fns>(a, b, t0, A);
    range = join(range, Interval(sign > 0 ? T.lo() : T.hi()));
  }
  out.alpha = alpha;
  out.lower = range.lo();
  out.upper = range.hi();
  return std::isfinite(out.lower) && std::isfinite(out.upper);
}

/// The best of three sound linearizations of g over the finite interval X = [l, h]:
///  * min-range (as DeepZ): alpha = a lower bound of g' over X (here g' > 0, least
///    at an end), so g(t) - alpha t is nondecreasing and lies between its values
///    at l and h;
///  * centred Taylor: alpha ~ g'(c) at the centre c, r >= max(h - c, c - l):
///    g(t) - alpha t = g(c) - alpha c + (g'(c) - alpha)(t - c) + g''(xi) (t - c)^2 / 2
///    for some xi in X, so it lies in
///    G(c) - alpha c + (G'(c) - alpha) [-r, r] + G''(X) [0, r^2] / 2.
/// On a short range where g'' keeps its sign the second is about 4 times narrower
/// (|g''| r^2 / 4 against |g''| r^2); the first wins on long ranges and around
/// g'' = 0. Every enclosure is outward-rounded with the libm error widening
/// (interval.hpp). The third is the chord (chord_linearization above), for
/// monotone g, piecewise_chord for the others. The smallest remainder is taken.
/// (For a function that is not increasing, Fns::kMonotone false, no min-range.)
template <class Fns>
Linearization linearize(const Interval& X) {
  Linearization m;
  Interval G2;
  if constexpr (Fns::kMonotone) {
    const Derivatives L = Fns::eval(Interval(X.lo())), H = Fns::eval(Interval(X.hi()));
    m.alpha = std::max(0.0, std::min(L.g1.lo(), H.g1.lo()));
    const Interval A(m.alpha);
    m.lower = (L.g - A * Interval(X.lo())).lo();
    m.upper = (H.g - A * Interval(X.hi())).hi();
    G2 = Fns::g2_over(L, H);
  } else {
    m.lower = -std::numeric_limits<double>::infinity();
    m.upper = std::numeric_limits<double>::infinity();
    G2 = Fns::g2_over_x(X);
  }

  const double c = 0.5 * X.lo() + 0.5 * X.hi();
  const double r = std::max((Interval(X.hi()) - Interval(c)).hi(), (Interval(c) - Interval(X.lo())).hi());
  const Interval C(c);
  const Derivatives E = Fns::eval(C);
  Linearization t;
  t.alpha = E.g1.mid();
  const Interval T = E.g - Interval(t.alpha) * C + (E.g1 - Interval(t.alpha)) * Interval(-r, r) +
                     Interval(0.5) * G2 * Interval(0.0, (Interval(r) * Interval(r)).hi());
  t.lower = T.lo();
  t.upper = T.hi();
  const bool taylor = std::isfinite(t.lower) && std::isfinite(t.upper) &&
                      (!Fns::kMonotone || t.upper - t.lower < m.upper - m.lower);
  Linearization best = taylor ? t : m;
  Linearization ch;
  bool chord;
  if constexpr (Fns::kMonotone) chord = chord_linearization<Fns>(X, ch);
  else chord = piecewise_chord<Fns>(X, ch);
  if (chord && !(ch.upper - ch.lower >= best.upper - best.lower)) best = ch;
  return best;
}

/// alpha x + zeta +- delta for the linearization L of g over the range of x.
template <class F>
F linearized_form(const F& x, const Linearization& L) {
  const double zeta = 0.5 * L.lower + 0.5 * L.upper;
  const double delta = std::max((Interval(L.upper) - Interval(zeta)).hi(), (Interval(zeta) - Interval(L.lower)).hi());
  F r = scaled(x, L.alpha);
  const double c = r.c;
  r.c = c + zeta;
  r.e = up(r.e + delta + kU * std::fabs(r.c));
  return r;
}
/// A form that is the interval v alone (no symbols).
template <class F>
F interval_form(const Interval& v) {
  if (!std::isfinite(v.lo()) || !std::isfinite(v.hi())) {
    F r(0.0);
    r.e = std::numeric_limits<double>::infinity();
    return r;
  }
  F r(v.mid());
  r.e = up(std::max(v.hi() - r.c, r.c - v.lo()));
  return r;
}

/// g(x) for the activation Fns on a form x (Affine, LongAffine: a type with c, e,
/// range() and scaled()): alpha x + zeta +- delta from linearize().
template <class Fns, class F>
F activation_form(const F& x) {
  const Interval X = x.range();
  if (!std::isfinite(X.lo()) || !std::isfinite(X.hi())) {
    const Interval fallback = Fns::range();
    F r(fallback.mid());
    r.e = up(std::max(fallback.hi() - r.c, r.c - fallback.lo()));
    return r;
  }
  return linearized_form(x, linearize<Fns>(X));
}
template <class F>
F tanh_form(const F& x) { return activation_form<TanhFns>(x); }
template <class F>
F sigmoid_form(const F& x) { return activation_form<SigmoidFns>(x); }
template <class F>
F softplus_form(const F& x) { return activation_form<SoftplusFns>(x); }
}  // namespace affine_detail

inline Affine tanh(const Affine& x) { return affine_detail::tanh_form(x); }
inline Affine sigmoid(const Affine& x) { return affine_detail::sigmoid_form(x); }
inline Affine softplus(const Affine& x) { return affine_detail::softplus_form(x); }

/// An activation and its derivative, both as affine forms of the same symbols
/// (the derivative from the value where that keeps the dependency: tanh' = 1 - t^2,
/// sigmoid' = s - s^2).
inline void activate(Activation act, double p, const Affine& z, Affine& value, Affine& derivative) {
  if (uses_generic_activation_bounds(act, p)) {
    // The 1.1 activations (verify/activation_bounds.hpp): the value and the
    // slope each linearized over the range of z.
    const Interval Z = z.range();
    if (!std::isfinite(Z.lo()) || !std::isfinite(Z.hi())) {
      value = affine_detail::interval_form<Affine>(activation_value_over(act, p, Z));
      derivative = affine_detail::interval_form<Affine>(activation_slope_over(act, p, Z));
      return;
    }
    // Where no linearization is finite (log or a power over a range that
    // reaches outside the function's domain) the value's enclosure stands alone:
    // an infinite remainder, never a NaN centre.
    auto form = [&](const affine_detail::Linearization& L, const Interval& hull) {
      if (std::isfinite(L.alpha) && std::isfinite(L.lower) && std::isfinite(L.upper))
        return affine_detail::linearized_form(z, L);
      return affine_detail::interval_form<Affine>(hull);
    };
    value = form(linearize_activation(act, p, Z), activation_value_over(act, p, Z));
    derivative = form(linearize_activation_slope(act, p, Z), activation_slope_over(act, p, Z));
    return;
  }
  switch (act) {
    case Activation::kIdentity:
      value = z;
      derivative = Affine(1.0);
      return;
    case Activation::kTanh:
      value = tanh(z);
      derivative = Affine(1.0) - sqr(value);
      return;
    case Activation::kSigmoid:
      value = sigmoid(z);
      derivative = value - sqr(value);
      return;
    case Activation::kSoftplus:
      value = softplus(z);
      derivative = sigmoid(z);
      return;
    default:  // the 1.1 activations: above
      return;
  }
}

// The network's forward pass on affine forms: one matrix product per layer over
// the coefficient columns (affine_bounds.cpp), instead of the generic scalar loop.
template <>
void Network::forward<Affine>(const Vec<Affine>& v, const Mat<Affine>& dv, Vec<Affine>& y, Mat<Affine>& dy) const;

}  // namespace asnde

namespace Eigen {
template <>
struct NumTraits<asnde::Affine> : NumTraits<double> {
  using Real = asnde::Affine;
  using NonInteger = asnde::Affine;
  using Nested = asnde::Affine;
  using Literal = asnde::Affine;
  enum { IsComplex = 0, IsInteger = 0, IsSigned = 1, RequireInitialization = 1, ReadCost = 18, AddCost = 40, MulCost = 80 };
};
}  // namespace Eigen
