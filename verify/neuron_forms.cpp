// One neuron's forms in the network pass (verify/neuron_forms.hpp).
#include "verify/neuron_forms.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "verify/activation_bounds.hpp"
#include "verify/rounding.hpp"

namespace asnde::neuron_forms {

using affine_detail::kU;
using affine_detail::up;
using rounding::gamma;


// out = alpha * x + zeta, returning the rounding bound of the operation.
double affine_map(const Long& x, double alpha, double zeta, double* out) {
  VMap(out, x.D) = alpha * CMap(x.a, x.D);
  double acc = product_magnitude(alpha, abs_sum(x.a, x.D));
  out[0] += zeta;
  acc += std::fabs(out[0]);
  return kU * acc;
}

// out = alpha x + zeta for the linearization L of g over the range of x; returns
// the remainder alpha e_x + delta (+ rounding).
double linearized_long(const Long& x, const affine_detail::Linearization& L, double* out) {
  const double zeta = 0.5 * L.lower + 0.5 * L.upper;
  const double delta = std::max((Interval(L.upper) - Interval(zeta)).hi(), (Interval(zeta) - Interval(L.lower)).hi());
  const double rnd = affine_map(x, L.alpha, zeta, out);
  return up(std::fabs(L.alpha) * x.e + delta + rnd);
}

// For p < q < r and any alpha, beta, h = g - alpha t - beta has
//   N = (r - q) h(p) - (r - p) h(q) + (q - p) h(r) = the same with g
// (the weights sum to 0, and so do their moments p, q, r). With h within W / 2
// of the middle of its range over X, |N| <= (W / 2)((r - q) + (r - p) + (q - p))
// = W (r - p), so W >= |N| / (r - p), and any linearization's delta >= W / 2
// (its [lower, upper] encloses h's range). N is enclosed in interval
// arithmetic from the enclosures of g at the three doubles; the floor is its
// least magnitude over 2 (r - p), rounded down.
template <class Fns>
double linearization_floor(const Interval& X) {
  const double p = X.lo(), r = X.hi();
  if (!std::isfinite(p) || !std::isfinite(r) || !(p < r)) return 0.0;
  const double q = 0.5 * p + 0.5 * r;
  if (!(p < q && q < r)) return 0.0;
  auto g = [](double t) { return Fns::from_base(Interval(t), Fns::base(Interval(t))).g; };
  const Interval P(p), Q(q), R(r);
  const Interval N = (R - Q) * g(p) - (R - P) * g(q) + (Q - P) * g(r);
  const double least = N.lo() > 0 ? N.lo() : (N.hi() < 0 ? -N.hi() : 0.0);
  if (!(least > 0) || !std::isfinite(least)) return 0.0;
  return (Interval(least) / (Interval(2.0) * (R - P))).lo();
}

// The activation Fns over the range of x, linearized (affine_detail::linearize):
// out = alpha x + zeta and the remainder alpha e_x + delta (+ rounding) returned.
template <class Fns>
double activation_long(const Long& x, double* out, double beat) {
  const double R = up(x.radius() + x.e);
  const Interval X = Interval::outward(x.a[0] - R, x.a[0] + R);
  if (beat < std::numeric_limits<double>::infinity() && linearization_floor<Fns>(X) >= beat)
    return std::numeric_limits<double>::infinity();
  if (!std::isfinite(X.lo()) || !std::isfinite(X.hi())) {
    const Interval fallback = Fns::range();
    std::fill(out, out + x.D, 0.0);
    out[0] = fallback.mid();
    return up(std::max(fallback.hi() - out[0], out[0] - fallback.lo()));
  }
  return linearized_long(x, affine_detail::linearize<Fns>(X), out);
}

// A 1.1 activation (verify/activation_bounds.hpp) of x: its value (slope = false)
// or its slope g' (slope = true), linearized over the range of x.
double generic_activation_long(const Long& x, Activation a, double p, bool slope, double* out) {
  const double R = up(x.radius() + x.e);
  const Interval X = Interval::outward(x.a[0] - R, x.a[0] + R);
  if (!std::isfinite(X.lo()) || !std::isfinite(X.hi())) {
    const Interval v = slope ? activation_slope_over(a, p, X) : activation_value_over(a, p, X);
    std::fill(out, out + x.D, 0.0);
    if (!std::isfinite(v.lo()) || !std::isfinite(v.hi())) return std::numeric_limits<double>::infinity();
    out[0] = v.mid();
    return up(std::max(v.hi() - out[0], out[0] - v.lo()));
  }
  return linearized_long(x, slope ? linearize_activation_slope(a, p, X) : linearize_activation(a, p, X), out);
}

// out = 1 - x^2 (tanh') or x - x^2 (sigmoid'), keeping sum a_j^2 eps_j^2 centred;
// returns the remainder.
double slope_from_value(const Long& t, bool sigmoid_form, double* out) {
  const Eigen::Index n = t.D - 1;
  const CMap lin(t.a + 1, n);
  const double c = t.a[0];
  const double SA = abs_sum(t.a + 1, n);
  // x^2 = c^2 + sum 2 c a_j eps_j + (sum a_j eps_j)^2 + [rem], and the square lies
  // in [0, SAu^2] (SAu >= sum |a_j|): centre h = SAu^2 / 2, radius max(h, SAu^2 - h);
  // rem = 2 (|c| + SA) e + e^2. SA is a sum of n nonnegative terms: the exact value
  // lies below SA / (1 - gamma_{n+1}).
  const double g = gamma(static_cast<double>(n + 2));
  const double SAu = (Interval(SA) / Interval(1.0 - g)).hi();
  const double h = 0.5 * (SAu * SAu);
  const double quad = std::max(h, ((Interval(SAu) * Interval(SAu)) - Interval(h)).hi());
  const double cc = c * c;
  const double sq_c = cc + h;
  double acc = cc + h + std::fabs(sq_c);
  if (sigmoid_form) {
    out[0] = c - sq_c;
    VMap(out + 1, n) = lin - (2.0 * c) * lin;
    acc += product_magnitude(2.0 * c, SA);
  } else {
    out[0] = 1.0 - sq_c;
    VMap(out + 1, n) = (-2.0 * c) * lin;
  }
  acc += std::fabs(out[0]) + abs_sum(out + 1, n);
  const double rem = quad + 2.0 * (std::fabs(c) + SA) * t.e + t.e * t.e;
  return up(rem + (sigmoid_form ? t.e : 0.0) + kU * acc);
}

// out += a L_x Q_y as linear and cubic terms where the pass keeps cubic symbols;
// returns the magnitudes for the rounding term (0 where it does not).
double add_linear_times_monomials(const Rows& r, const double* x, const double* y, double a, double* out) {
  if (r.mc == 0) return 0.0;
  return affine_detail::add_linear_times_monomials(x + 1, y + 1 + r.d, r.d, a, out + 1, out + 1 + r.d + r.md);
}


// g(x) for the activation Fns by its second-order Taylor expansion at the centre
// c: with delta = x - c = L + H + E (|delta| <= D),
//   g(x) = g(c) + g1(c) delta + g2(c) delta^2 / 2 + g3(xi) delta^3 / 6
// (gk the k-th derivative, xi in x's range), and
// delta^2 = L^2 + 2 L Q + 2 L (H' + E) + (H + E)^2: kept g(c) + g1(c) (L + H) +
// g2(c) (L^2 + 2 L Q) / 2 (L Q only in a third-order pass), the rest bounded.
// The cubic term is economized (Chebyshev): for |delta| <= D,
// delta^3 = (3/4) D^2 delta + f(delta) with |f| <= D^3 / 4 (f is D^3 T_3(delta / D)
// / 4), so for any number gamma
//   g3(xi) delta^3 / 6 = gamma D^2 / 8 delta + gamma f / 6 + (g3(xi) - gamma) delta^3 / 6,
// and with gamma the midpoint of g3's range over x's range the linear coefficient
// takes gamma D^2 / 8 and the rest is |gamma| D^3 / 24 + max |g3 - gamma| D^3 / 6
// (the midpoint minimizes it: the second term falls at 1/6 per unit of gamma
// where the first grows at 1/24), about a quarter of max |g3| D^3 / 6 where g3
// varies little over it. gamma = 0 (the plain
// Taylor rest) where that is smaller. Returns the remainder (inf where not
// finite); where it would not be below `beat`, writes nothing and returns inf.
template <class Fns>
double activation_second(const Long& x, const Rows& rows, const Expansion& ex, double* out, double beat) {
  if (!ex.finite) return std::numeric_limits<double>::infinity();
  const Eigen::Index d = rows.d;
  const double l = ex.l, q = ex.h, R = ex.R;
  const affine_detail::Derivatives F = Fns::from_base(Interval(x.a[0]), ex.base_c);
  const Interval F3 = Fns::g3_over_base(ex.base_X);
  const double R3 = R * R * R;
  const double g3 = std::max(std::fabs(F3.lo()), std::fabs(F3.hi()));
  double rest = g3 * R3 / 6;
  Interval K = F.g1;  // the linear coefficient
  {
    const double gamma3 = F3.mid();
    const Interval dev = F3 - Interval(gamma3);
    const double econ = std::fabs(gamma3) * R3 / 24 + std::max(std::fabs(dev.lo()), std::fabs(dev.hi())) * R3 / 6;
    if (std::isfinite(gamma3) && econ < rest) {
      rest = econ;
      K = F.g1 + Interval(gamma3) * sqr(Interval(R)) / Interval(8.0);
    }
  }
  const double a0 = F.g.mid(), a1 = K.mid(), a2 = 0.5 * F.g2.mid();
  const double r0 = std::max((F.g - Interval(a0)).hi(), (Interval(a0) - F.g).hi());
  const double r1 = std::max((K - Interval(a1)).hi(), (Interval(a1) - K).hi());
  const Interval H2 = Interval(0.5) * F.g2;
  const double r2 = std::max((H2 - Interval(a2)).hi(), (Interval(a2) - H2).hi());
  const double qe = q + x.e;
  // 2 L (H + E) less the kept 2 L Q.
  const double lq = rows.mc > 0 ? rows.monomials(x.a, x.D) : 0.0;
  const double cross = rows.mc > 0 ? 2 * l * (rows.after_monomials(x.a, x.D) + x.e) : 2 * l * qe;
  // (H + E)^2 lies in [0, qe^2]: a2 qe^2 / 2 joins the centre, and the rest is
  // |a2| qe^2 / 2 (and r2 qe^2 for a2's own radius).
  const double sq = a2 * (qe * qe) * 0.5;
  const double rem = r0 + r1 * (l + q) + (std::fabs(a1) + r1) * x.e + r2 * (l * l + 2 * l * lq) +
                     (std::fabs(a2) + r2) * cross + (0.5 * std::fabs(a2) + r2) * (qe * qe) + rest;
  if (!(rem < beat)) return std::numeric_limits<double>::infinity();  // (NaN: inf too)
  VMap(out, x.D) = a1 * CMap(x.a, x.D);
  double acc = product_magnitude(a1, l + q) + 2 * std::fabs(sq);  // sq's two roundings
  double centre = a0 + sq;
  acc += affine_detail::add_monomials(x.a + 1, x.a + 1, d, a2, out + 1 + d, centre);
  acc += add_linear_times_monomials(rows, x.a, x.a, 2 * a2, out);
  out[0] = centre;
  acc += std::fabs(centre) + abs_sum(out + 1, x.D - 1);
  // At most 16 roundings in each term of rem; the magnitudes' sums within gamma.
  return up(rem * (1 + gamma(static_cast<double>(x.D + 16))) + 2 * kU * acc);
}

// g(x) for the activation Fns by its third-order Taylor expansion at the centre,
// in a third-order pass: with delta = L + H + E as above,
//   g(x) = g(c) + g1(c) delta + g2(c) delta^2 / 2 + g3(c) delta^3 / 6 + g4(xi) delta^4 / 24,
// kept g(c) + g1(c) (L + H) + g2(c) (L^2 + 2 L Q) / 2 + g3(c) L^3 / 6, and bounded
// the rest: delta^2's 2 L (H' + E) + (H + E)^2, delta^3 - L^3 (at most
// (l + w)^3 - l^3 for |L| <= l, |H + E| <= w) and g4(xi) D^4 / 24, one-sided
// and economized (below). Each kept coefficient is an interval's midpoint, its radius times the
// term's bound in the remainder. Returns the remainder (inf where not finite or
// where Fns has no fourth derivative), and the magnitude of the kept cube in
// kept. A form whose remainder plus half its kept cube is not below `beat` is
// not written (inf returned): the caller would not take it.
template <class Fns>
double activation_third(const Long& x, const Rows& rows, const Expansion& ex, double* out, double* kept,
                        double beat) {
  if (!affine_detail::FourthDerivative<Fns>::kHas || rows.mc == 0 || !ex.finite)
    return std::numeric_limits<double>::infinity();
  const Eigen::Index d = rows.d;
  const double l = ex.l, h = ex.h, R = ex.R;
  const affine_detail::Derivatives F = Fns::from_base(Interval(x.a[0]), ex.base_c);
  const Interval F4 = affine_detail::FourthDerivative<Fns>::over_base(ex.base_X);
  const Interval H3 = Fns::g3_at(F) / Interval(6.0);
  const double a0 = F.g.mid(), a1 = F.g1.mid(), a3 = H3.mid();
  auto radius = [](const Interval& I, double m) { return std::max((I - Interval(m)).hi(), (Interval(m) - I).hi()); };
  const double r0 = radius(F.g, a0), r1 = radius(F.g1, a1), r3 = radius(H3, a3);
  const double lq = rows.monomials(x.a, x.D), hp = rows.after_monomials(x.a, x.D);
  const double w = h + x.e, l3 = l * l * l, lw = l + w;
  *kept = std::fabs(a3) * l3;
  const double rest = r0 + r1 * (l + h) + (std::fabs(a1) + r1) * x.e +  // linear
                      r3 * l3 + (std::fabs(a3) + r3) * (lw * lw * lw - l3);  // cube
  // delta^2's rest: 2 L (H' + E), and (H + E)^2 in [0, w^2], whose midpoint
  // times the coefficient joins the centre.
  const double sq_kept = l * l + 2 * l * lq, sq_cross = 2 * l * (hp + x.e), w2 = w * w;
  // The fourth-order term g4(xi) delta^4 / 24, delta^4 in [0, R^4]: for any
  // number gamma, with delta^4 = R^2 delta^2 - R^4 / 8 + R^4 T_4(delta / R) / 8
  // (Chebyshev, |T_4| <= 1),
  //   g4(xi) delta^4 / 24 = gamma R^2 delta^2 / 24 - gamma R^4 / 192
  //                         + gamma R^4 T_4 / 192 + (g4(xi) - gamma) delta^4 / 24:
  // the first joins delta^2's coefficient g2 / 2, the second the centre, the
  // third is at most |gamma| R^4 / 192, and the last, a number of F4 - gamma
  // times one of [0, R^4], lies in [min(0, F4 - gamma), max(0, F4 - gamma)] R^4 / 24,
  // whose midpoint joins the centre. gamma = 0 keeps the plain Taylor rest, one-
  // sided; gamma = the end of F4 nearest 0 halves its width or better where g4
  // keeps its sign. The smaller remainder is taken.
  const Interval R2 = sqr(Interval(R)), R4 = sqr(R2);
  struct Fourth {
    Interval H2;         // delta^2's coefficient
    double a2, m4, rem;  // its midpoint, the centre's share (with a2 w^2 / 2), the remainder
  };
  auto fourth = [&](double g) {
    Fourth q;
    q.H2 = Interval(0.5) * F.g2 + Interval(g) * R2 / Interval(24.0);
    q.a2 = q.H2.mid();
    const Interval dev = F4 - Interval(g);
    const Interval C = Interval(std::min(0.0, dev.lo()), std::max(0.0, dev.hi())) * Interval(R4.hi()) / Interval(24.0) -
                       Interval(g) * R4 / Interval(192.0);
    const double r2 = radius(q.H2, q.a2), sq = q.a2 * w2 * 0.5;
    q.m4 = C.mid() + sq;
    q.rem = rest + r2 * sq_kept + (std::fabs(q.a2) + r2) * sq_cross + (0.5 * std::fabs(q.a2) + r2) * w2 +
            radius(C, C.mid()) + (Interval(std::fabs(g)) * Interval(R4.hi()) / Interval(192.0)).hi() +
            4 * kU * (std::fabs(C.mid()) + std::fabs(sq));  // sq's roundings and the sum's
    return q;
  };
  Fourth q = fourth(0.0);
  const double g4 = F4.lo() > 0 ? F4.lo() : F4.hi() < 0 ? F4.hi() : 0.0;
  if (g4 != 0) {
    const Fourth e = fourth(g4);
    if (e.rem < q.rem) q = e;
  }
  const double rem = q.rem, a2 = q.a2;
  if (!std::isfinite(rem) || !(rem + 0.5 * *kept < beat)) return std::numeric_limits<double>::infinity();
  VMap(out, x.D) = a1 * CMap(x.a, x.D);
  double acc = product_magnitude(a1, l + h) + std::fabs(q.m4);
  double centre = a0 + q.m4;
  acc += affine_detail::add_monomials(x.a + 1, x.a + 1, d, a2, out + 1 + d, centre);
  acc += add_linear_times_monomials(rows, x.a, x.a, 2 * a2, out);
  acc += affine_detail::add_linear_cubed(x.a + 1, d, a3, out + 1, out + 1 + d + rows.md);
  out[0] = centre;
  acc += std::fabs(centre) + abs_sum(out + 1, x.D - 1);
  // At most 16 roundings in each term of rem (the cube's difference: a bound of
  // 3 l^2 w + 3 l w^2 + w^3 computed as lw^3 - l^3, whose rounding is within
  // 16 u of lw^3); the magnitudes' sums within gamma.
  return up((rem + 16 * kU * (lw * lw * lw) * (std::fabs(a3) + r3)) * (1 + gamma(static_cast<double>(x.D + 16))) +
            2 * kU * acc);
}

// out = 1 - t^2 (tanh') or t - t^2 (sigmoid') from the value t, with L_t^2 as
// monomials (and 2 L_t Q_t as cubic symbols in a third-order pass):
// t^2 = c^2 + 2 c (L + H) + L^2 + 2 L Q + 2 L H' + H^2 + [2 (c + L + H) E + E^2],
// H^2 in [0, h^2] centred. Returns the remainder.
double slope_from_value_second(const Long& t, const Rows& rows, bool sigmoid_form, double* out) {
  const Eigen::Index d = rows.d;
  const Eigen::Index n = t.D - 1;
  const double c = t.a[0];
  const double l = abs_sum(t.a + 1, d), rq = abs_sum(t.a + 1 + d, n - d);
  const double g = gamma(static_cast<double>(n + 2));
  const double ru = (Interval(rq) / Interval(1.0 - g)).hi(), lu = (Interval(l) / Interval(1.0 - g)).hi();
  // The part of H that multiplies L in the rest: H' where 2 L Q is kept.
  const double rc = rows.mc > 0 ? (Interval(rows.after_monomials(t.a, t.D)) / Interval(1.0 - g)).hi() : ru;
  const double h = 0.5 * (ru * ru);
  const double quad = std::max(h, ((Interval(ru) * Interval(ru)) - Interval(h)).hi());
  double centre = -(c * c + h);
  double acc = c * c + h + std::fabs(centre);
  if (sigmoid_form) {
    VMap(out + 1, n) = CMap(t.a + 1, n) - (2.0 * c) * CMap(t.a + 1, n);
    acc += product_magnitude(2.0 * c, l + rq) + l + rq;
    centre += c;
  } else {
    VMap(out + 1, n) = (-2.0 * c) * CMap(t.a + 1, n);
    centre += 1.0;
  }
  acc += std::fabs(centre);
  acc += affine_detail::add_monomials(t.a + 1, t.a + 1, d, -1.0, out + 1 + d, centre);
  acc += add_linear_times_monomials(rows, t.a, t.a, -2.0, out);
  out[0] = centre;
  acc += std::fabs(out[0]) + abs_sum(out + 1, n);
  const double rem = quad + 2 * lu * rc + 2.0 * (std::fabs(c) + lu + ru) * t.e + t.e * t.e;
  return up(rem + (sigmoid_form ? t.e : 0.0) + 2 * kU * acc);
}

// out = s * y for a slope s (shared rows only) and a tangent form y (shared rows
// yS, own rows yO). First order: shared part s_c yS + y_c s, own part s_c yO,
// and the bilinear part (ls + es)(ly + ey) by polarization: the slope and the
// tangent follow the same inputs, so their sign patterns are far from
// independent and the range is much narrower than (|ls| + es)(|ly| + ey). The
// slope has no own-row coefficients: those rows are the tangent's tail.
// Second order (rows given): L_s L_y as monomials (and L_s Q_y + Q_s L_y as
// cubic symbols in a third-order pass), and the bilinear rest
// L_s (H'_y + E_y) + (H'_s + E_s) L_y + (H_s + E_s)(H_y + E_y), the last product
// by polarization (H' = H where L Q is not kept); kept where its remainder is
// below the first-order one's. Both forms share the linear part, which is
// written once; the slope's magnitudes are summed once for all its tangents.
SlopeProduct::SlopeProduct(const Long& slope, const Rows* r) : s(slope), rows(r) {
  const Eigen::Index n = s.D - 1;
  all = abs_sum(s.a + 1, n);
  if (rows == nullptr) return;
  const Eigen::Index d = rows->d;
  inputs = abs_sum(s.a + 1, d);
  rest = abs_sum(s.a + 1 + d, n - d);
  after_monomials = rows->mc > 0 ? rows->after_monomials(s.a, s.D) : rest;
}

double SlopeProduct::times(const double* yS, const double* yO, Eigen::Index Do, double ye, double* outS,
                           double* outO) const {
  const double sc = s.a[0], yc = yS[0];
  const Eigen::Index n = s.D - 1;
  const double ss = all;
  const double syS = abs_sum(yS + 1, n);
  VMap(outS + 1, n) = sc * CMap(yS + 1, n) + yc * CMap(s.a + 1, n);
  const double lin = abs_sum(outS + 1, n);
  const double c0 = sc * yc;
  double acc = std::fabs(c0) + product_magnitude(sc, syS) + product_magnitude(yc, ss) + lin;
  double syO = 0;
  if (Do > 0) {
    syO = abs_sum(yO, Do);
    VMap(outO, Do) = sc * CMap(yO, Do);
    acc += product_magnitude(sc, syO);
  }
  const affine_detail::Bilinear bl = affine_detail::bilinear_part(
      s.a + 1, yS + 1, n, 0, syO, ss, syS + syO, s.e, ye, static_cast<std::size_t>(n + Do + 2));
  const double c1 = c0 + bl.mid;
  outS[0] = c1;
  acc += std::fabs(c1) + std::fabs(bl.mid);
  const double rem1 = up(std::fabs(sc) * ye + std::fabs(yc) * s.e + bl.rad + kU * acc);
  if (rows == nullptr) return rem1;

  const Eigen::Index d = rows->d;
  const double ls = inputs, rs = rest;
  const double ly = abs_sum(yS + 1, d), ryS = abs_sum(yS + 1 + d, n - d);
  const affine_detail::Bilinear br = affine_detail::bilinear_part(
      s.a + 1 + d, yS + 1 + d, n - d, 0, syO, rs, ryS + syO, s.e, ye, static_cast<std::size_t>(n + Do + 2));
  const double hs = after_monomials;
  const double hy = rows->mc > 0 ? rows->after_monomials(yS, s.D) : ryS;
  const double g = 1 + gamma(static_cast<double>(n + Do + 4));
  // L_s times the tangent's rest and the slope's rest times L_y, each factor at
  // its own worst vertex, or both at a common one (linear_cross_bound).
  const double rest_y = next_up((hy + syO + ye) * g), rest_s = next_up((hs + s.e) * g);
  const double cross = std::min(ls * g * (hy + syO + ye) * g + (hs + s.e) * g * ly * g,
                                affine_detail::linear_cross_bound(s.a + 1, yS + 1, d, rest_s, rest_y, ls * g, ly * g));
  const double rem = std::fabs(sc) * ye + std::fabs(yc) * s.e + br.rad + cross;
  // The rounding term only adds: a form that cannot beat the first-order one is not made.
  if (!(rem * (1 + 8 * kU) < rem1)) return rem1;
  double centre = c0;
  double acc2 = std::fabs(centre) + product_magnitude(sc, ly + ryS) + product_magnitude(yc, ls + rs);
  if (Do > 0) acc2 += product_magnitude(sc, syO);
  acc2 += lin;
  acc2 += affine_detail::add_monomials(s.a + 1, yS + 1, d, 1.0, outS + 1 + d, centre);
  acc2 += add_linear_times_monomials(*rows, s.a, yS, 1.0, outS);
  acc2 += add_linear_times_monomials(*rows, yS, s.a, 1.0, outS);
  centre += br.mid;
  acc2 += 2 * std::fabs(centre) + std::fabs(br.mid) + abs_sum(outS + 1, n);
  const double rem2 = up(rem * (1 + 8 * kU) + 2 * kU * acc2);
  if (rem2 < rem1) {
    outS[0] = centre;
    return rem2;
  }
  // The rounding term decided for the first-order form: its linear part again.
  VMap(outS + 1, n) = sc * CMap(yS + 1, n) + yc * CMap(s.a + 1, n);
  outS[0] = c1;
  return rem1;
}

// In a third-order pass, the third-order form of the activation Fns into
// scratch; it replaces the form in out (remainder rem) where its remainder,
// counted with half the magnitude of the cube it keeps, is smaller: the
// second-order form bounds the cube economized, in a quarter of it, and the
// kept cube's symbols cancel in part across neurons (half: on the trained PMSM
// and cart-pole models' boxes of 1/16 of the domain per axis, tighter than 0 or
// 1; only tightness depends on it).
template <class Fns>
void third_order_into(const Long& pre, const Rows& rows, const Expansion& ex, double* out, double* scratch,
                      double& rem) {
  if (rows.mc == 0) return;
  double kept = 0;
  const double e3 = activation_third<Fns>(pre, rows, ex, scratch, &kept, rem);
  if (e3 + 0.5 * kept < rem) {
    std::copy(scratch, scratch + pre.D, out);
    rem = e3;
  }
}

// The value's forms of a second-order pass: the first-order linearization
// (activation_long), the second-order Taylor form where its remainder is below
// the first's, then the third-order one (third_order_into). The second-order
// form is made first, into out, and the first-order one only where its
// linearization floor is not above the second's remainder (where it is, so is
// the first-order remainder, which would lose). The first-order form is kept
// where its remainder is not above the second's: the choice, and so the form
// and remainder, are those of making the first-order form first.
template <class Fns>
double value_forms_into(const Long& pre, const Rows& rows, const Expansion& ex, double* out, double* scratch) {
  double rem = activation_second<Fns>(pre, rows, ex, out);
  const double first = activation_long<Fns>(pre, scratch, std::nextafter(rem, std::numeric_limits<double>::infinity()));
  if (!(rem < first)) {
    std::copy(scratch, scratch + pre.D, out);
    rem = first;
  }
  third_order_into<Fns>(pre, rows, ex, out, scratch, rem);
  return rem;
}

template double activation_long<affine_detail::TanhFns>(const Long&, double*, double);
template double activation_long<affine_detail::SigmoidFns>(const Long&, double*, double);
template double activation_long<affine_detail::SoftplusFns>(const Long&, double*, double);
template double activation_long<affine_detail::TanhSlopeFns>(const Long&, double*, double);
template double activation_long<affine_detail::SigmoidSlopeFns>(const Long&, double*, double);
template double linearization_floor<affine_detail::TanhFns>(const Interval&);
template double linearization_floor<affine_detail::SigmoidFns>(const Interval&);
template double linearization_floor<affine_detail::SoftplusFns>(const Interval&);
template double linearization_floor<affine_detail::TanhSlopeFns>(const Interval&);
template double linearization_floor<affine_detail::SigmoidSlopeFns>(const Interval&);
#define ASNDE_TAYLOR_FORMS(F)                                                                                  \
  template double activation_second<F>(const Long&, const Rows&, const Expansion&, double*, double);          \
  template double activation_third<F>(const Long&, const Rows&, const Expansion&, double*, double*, double); \
  template void third_order_into<F>(const Long&, const Rows&, const Expansion&, double*, double*, double&);  \
  template double value_forms_into<F>(const Long&, const Rows&, const Expansion&, double*, double*);
ASNDE_TAYLOR_FORMS(affine_detail::TanhFns)
ASNDE_TAYLOR_FORMS(affine_detail::SigmoidFns)
ASNDE_TAYLOR_FORMS(affine_detail::SoftplusFns)
ASNDE_TAYLOR_FORMS(affine_detail::TanhSlopeFns)
ASNDE_TAYLOR_FORMS(affine_detail::SigmoidSlopeFns)
#undef ASNDE_TAYLOR_FORMS

}  // namespace asnde::neuron_forms
