// The 1.1 activations' bounds (verify/activation_bounds.hpp) against MPFR at
// zero tolerance: at points sampled in an interval X (its ends, its centre, the
// kink at 0 and the critical points where X holds them, and random points), the
// 256-bit values of g, g' (both one-sided slopes at a kink) and g'' lie in the
// enclosures over X, and g(t) - alpha t, g'(t) - alpha t lie in the
// linearizations' ranges; the critical points' brackets hold a sign change.
#include <gtest/gtest.h>
#include <mpfr.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "tests/mpfr_big.hpp"
#include "verify/activation_bounds.hpp"
#include "verify/affine.hpp"

namespace asnde {
namespace {

using testing::Big;

bool in(const Big& v, const Interval& x) { return v.ge(x.lo()) && v.le(x.hi()); }

Big operator+(const Big& a, const Big& b) { Big r; mpfr_add(r.get(), a.get(), b.get(), MPFR_RNDN); return r; }
Big operator-(const Big& a, const Big& b) { Big r; mpfr_sub(r.get(), a.get(), b.get(), MPFR_RNDN); return r; }
Big operator*(const Big& a, const Big& b) { Big r; mpfr_mul(r.get(), a.get(), b.get(), MPFR_RNDN); return r; }
Big operator/(const Big& a, const Big& b) { Big r; mpfr_div(r.get(), a.get(), b.get(), MPFR_RNDN); return r; }
Big bexp(const Big& a) { Big r; mpfr_exp(r.get(), a.get(), MPFR_RNDN); return r; }
Big bexpm1(const Big& a) { Big r; mpfr_expm1(r.get(), a.get(), MPFR_RNDN); return r; }
Big blog1p(const Big& a) { Big r; mpfr_log1p(r.get(), a.get(), MPFR_RNDN); return r; }
Big berfc(const Big& a) { Big r; mpfr_erfc(r.get(), a.get(), MPFR_RNDN); return r; }
Big bsqrt(const Big& a) { Big r; mpfr_sqrt(r.get(), a.get(), MPFR_RNDN); return r; }
Big bpi() { Big r; mpfr_const_pi(r.get(), MPFR_RNDN); return r; }
Big blog(const Big& a) { Big r; mpfr_log(r.get(), a.get(), MPFR_RNDN); return r; }
Big bsin(const Big& a) { Big r; mpfr_sin(r.get(), a.get(), MPFR_RNDN); return r; }
Big bcos(const Big& a) { Big r; mpfr_cos(r.get(), a.get(), MPFR_RNDN); return r; }
Big bpow(const Big& a, const Big& b) { Big r; mpfr_pow(r.get(), a.get(), b.get(), MPFR_RNDN); return r; }

Big sig(const Big& t) { return Big(1.0) / (Big(1.0) + bexp(Big(0.0) - t)); }
Big cdf(const Big& t) { return Big(0.5) * berfc((Big(0.0) - t) / bsqrt(Big(2.0))); }
Big pdf(const Big& t) { return bexp(Big(-0.5) * t * t) / bsqrt(Big(2.0) * bpi()); }

// g, the one-sided slopes (left, right) and g'' (nullopt-like: NaN flag) at t.
struct Exact {
  Big g, d_left, d_right, d2;
  bool d2_defined = true;
  bool g_defined = true, d_defined = true;  // false outside the domain (log, pow)
};

Exact exact(Activation a, double p, double t) {
  const Big T(t), P(p), one(1.0), zero(0.0);
  Exact e;
  switch (a) {
    case Activation::kRelu:
      e.g = t > 0 ? T : zero;
      e.d_left = t > 0 ? one : zero;
      e.d_right = t >= 0 ? one : zero;
      e.d2 = zero;
      e.d2_defined = t != 0;
      break;
    case Activation::kLeakyRelu:
      e.g = t > 0 ? T : P * T;
      e.d_left = t > 0 ? one : P;
      e.d_right = t >= 0 ? one : P;
      e.d2 = zero;
      e.d2_defined = t != 0 || p == 1;
      break;
    case Activation::kElu:
      e.g = t > 0 ? T : P * bexpm1(T);
      e.d_left = t > 0 ? one : P * bexp(T);
      e.d_right = t >= 0 ? one : P * bexp(T);
      e.d2 = t > 0 ? zero : P * bexp(T);
      e.d2_defined = t != 0 || p == 1;
      if (t == 0 && p == 1) e.d2 = zero;  // one-sided 0 and 1: either lies in the hull
      break;
    case Activation::kSoftplus: {
      const Big s = sig(P * T);
      e.g = blog1p(bexp(P * T)) / P;
      e.d_left = e.d_right = s;
      e.d2 = P * s * (one - s);
      break;
    }
    case Activation::kSilu: {
      const Big s = sig(T);
      e.g = T * s;
      e.d_left = e.d_right = s * (one + T * (one - s));
      e.d2 = s * (one - s) * (Big(2.0) + T * (one - Big(2.0) * s));
      break;
    }
    case Activation::kGelu:
      e.g = T * cdf(T);
      e.d_left = e.d_right = cdf(T) + T * pdf(T);
      e.d2 = pdf(T) * (Big(2.0) - T * T);
      break;
    case Activation::kExp:
      e.g = e.d_left = e.d_right = e.d2 = bexp(T);
      break;
    case Activation::kLog:
      e.g_defined = e.d_defined = e.d2_defined = t > 0;
      if (t > 0) {
        e.g = blog(T);
        e.d_left = e.d_right = one / T;
        e.d2 = zero - one / (T * T);
      }
      break;
    case Activation::kSin:
      e.g = bsin(T);
      e.d_left = e.d_right = bcos(T);
      e.d2 = zero - bsin(T);
      break;
    case Activation::kCos:
      e.g = bcos(T);
      e.d_left = e.d_right = zero - bsin(T);
      e.d2 = zero - bcos(T);
      break;
    case Activation::kPow: {
      // d^k/dt^k t^p = p (p - 1) ... (p - k + 1) t^(p - k); undefined where t^(p - k) is
      // (t < 0 with p not an integer; t = 0 with p - k < 0 and a factor that does not vanish).
      const bool integer = p == std::trunc(p);
      auto derivative = [&](int k, Big& out) {
        Big c(1.0);
        bool vanishes = false;
        for (int j = 0; j < k; ++j) {
          c = c * Big(p - j);
          vanishes = vanishes || p - j == 0;
        }
        if (vanishes) {
          out = zero;
          return true;
        }
        if ((t < 0 && !integer) || (t == 0 && p - k < 0)) return false;
        out = c * bpow(T, Big(p - k));
        return true;
      };
      e.g_defined = derivative(0, e.g);
      e.d_defined = derivative(1, e.d_left);
      e.d_right = e.d_left;
      e.d2_defined = derivative(2, e.d2);
      break;
    }
    default:
      ADD_FAILURE() << "not a 1.1 activation";
  }
  return e;
}

struct Case {
  Activation a;
  double p;
  const char* name;
};
const Case kCases[] = {{Activation::kRelu, 1, "relu"},         {Activation::kLeakyRelu, 0.01, "leaky 0.01"},
                       {Activation::kLeakyRelu, 0.3, "leaky 0.3"}, {Activation::kElu, 1, "elu 1"},
                       {Activation::kElu, 0.5, "elu 0.5"},         {Activation::kElu, 2, "elu 2"},
                       {Activation::kSilu, 1, "silu"},             {Activation::kGelu, 1, "gelu"},
                       {Activation::kSoftplus, 2, "softplus beta 2"}, {Activation::kSoftplus, 0.5, "softplus beta 0.5"},
                       // The elementwise functions of ONNX graphs.
                       {Activation::kExp, 1, "exp"},               {Activation::kLog, 1, "log"},
                       {Activation::kSin, 1, "sin"},               {Activation::kCos, 1, "cos"},
                       {Activation::kPow, 2, "pow 2"},             {Activation::kPow, 3, "pow 3"},
                       {Activation::kPow, -1, "pow -1"},           {Activation::kPow, -2, "pow -2"},
                       {Activation::kPow, 0.5, "pow 0.5"},         {Activation::kPow, 1.5, "pow 1.5"},
                       {Activation::kPow, -0.5, "pow -0.5"}};

TEST(ActivationBounds, EnclosuresAndLinearizationsHoldTheExactValues) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> centre(-7, 7), unit(0, 1);
  const double widths[] = {0.0, 1e-9, 1e-5, 1e-2, 0.3, 1.5, 6, 20};
  // Intervals around the kink and the critical points, and random ones.
  std::vector<Interval> boxes = {{-1, 1},         {0, 0},           {0, 1e-3},       {-1e-3, 0},     {-1.3, -1.25},
                                 {-2.5, -2.3},    {2.3, 2.5},       {-0.8, -0.7},    {-1.5, -1.4},   {1.4, 1.5},
                                 {-40, -30},      {30, 40},         {-1.2785, -1.2784}, {-700, 700},
                                 // crests of sin and cos, and large arguments
                                 {1.5, 1.6},      {1.5707963267948966, 1.5707963267948966}, {3.1, 3.2},
                                 {-4.8, -4.6},    {4.0, 11.0},      {1e6, 1e6 + 3},  {-3e7 - 0.5, -3e7}, {0.1, 0.2}};
  for (int k = 0; k < 300; ++k) {
    const double c = centre(rng), w = widths[k % 8];
    boxes.push_back({c - w / 2 * unit(rng), c + w / 2 * unit(rng)});
  }
  long checked = 0;
  for (const Case& cs : kCases) {
    for (const Interval& X : boxes) {
      const Interval G = activation_value_over(cs.a, cs.p, X), D = activation_slope_over(cs.a, cs.p, X);
      const auto D2 = activation_second_over(cs.a, cs.p, X);
      const auto L = linearize_activation(cs.a, cs.p, X), Ls = linearize_activation_slope(cs.a, cs.p, X);
      ASSERT_LE(L.lower, L.upper) << cs.name;
      std::vector<double> ts = {X.lo(), X.hi(), 0.5 * X.lo() + 0.5 * X.hi()};
      for (double special : {0.0, -1.27846454276, -2.3993572805, 2.3993572805, -0.7517915247, -1.41421356237,
                             1.41421356237})
        if (X.contains(special)) ts.push_back(special);
      // The crests of sin and cos (k pi / 2) that X holds, to the nearest double.
      if (std::isfinite(X.lo()) && X.hi() - X.lo() < 100)
        for (double k = std::ceil(X.lo() / 1.5707963267948966) - 1; k <= std::floor(X.hi() / 1.5707963267948966) + 1;
             k += 1)
          if (X.contains(k * 1.5707963267948966)) ts.push_back(k * 1.5707963267948966);
      for (int j = 0; j < 12; ++j) ts.push_back(X.lo() + (X.hi() - X.lo()) * unit(rng));
      for (double t : ts) {
        if (!X.contains(t)) continue;
        const Exact e = exact(cs.a, cs.p, t);
        const std::string at = std::string(cs.name) + " on [" + std::to_string(X.lo()) + ", " +
                               std::to_string(X.hi()) + "] at t = " + std::to_string(t);
        if (!e.g_defined) continue;
        EXPECT_TRUE(in(e.g, G)) << at << ": g = " << e.g.approx() << " not in " << to_string(G);
        for (const Big* d : {&e.d_left, &e.d_right}) {
          if (!e.d_defined) break;
          EXPECT_TRUE(in(*d, D)) << at << ": g' = " << d->approx() << " not in " << to_string(D);
          const Big v = *d - Big(Ls.alpha) * Big(t);
          EXPECT_TRUE(in(v, Interval(Ls.lower, Ls.upper))) << at << ": slope linearization";
        }
        if (D2 && e.d2_defined) {
          EXPECT_TRUE(in(e.d2, *D2)) << at << ": g'' = " << e.d2.approx() << " not in " << to_string(*D2);
        }
        const Big v = e.g - Big(L.alpha) * Big(t);
        EXPECT_TRUE(in(v, Interval(L.lower, L.upper)))
            << at << ": g - alpha t = " << v.approx() << " not in [" << L.lower << ", " << L.upper << "]";
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 30000);
}

// The chord's linearization of tanh, sigmoid and softplus (verify/affine.hpp,
// affine_detail::chord_linearization) and the choice linearize makes, against
// MPFR at zero tolerance: g(t) - alpha t at X's ends, its centre, 0, at the
// stationary points g'(t) = alpha and around them, and at random points lies
// in [lower, upper]. Over [-1, 1] the chord's range for tanh is a quarter of
// min-range's, and linearize takes it.
Big btanh(const Big& a) { Big r; mpfr_tanh(r.get(), a.get(), MPFR_RNDN); return r; }

// The points where a chord's bound is tightest, so most likely to be wrong:
// for a monotone g the stationary points of e on each side of the inflection,
// for a slope function its inflections with their bands' edges and the roots
// of g'(t) = alpha; each with points around it.
template <class Fns>
void chord_points(const affine_detail::Linearization& c, std::vector<double>& ts) {
  auto around = [&](double t0) {
    for (double d : {0.0, 1e-9, -1e-9, 1e-4, -1e-4}) ts.push_back(t0 + d * (1 + std::fabs(t0)));
  };
  if constexpr (Fns::kMonotone) {
    for (bool concave : {true, false}) around(Fns::stationary(c.alpha, concave));
  } else {
    for (double f : Fns::kInflections)
      for (double d : {0.0, 1e-6, -1e-6, 2e-6, -2e-6, 1e-3, -1e-3}) ts.push_back(f + d);
    double roots[3];
    const int n = Fns::stationary(c.alpha, roots);
    for (int i = 0; i < n; ++i) around(roots[i]);
  }
}

// The chord (chord_linearization, or piecewise_chord for a g that is not
// monotone) and linearize's choice hold g(t) - alpha t at X's ends, its centre,
// 0, chord_points and random points.
template <class Fns>
long check_chord(const std::vector<Interval>& boxes, Big (*g)(const Big&), const char* name, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0, 1);
  long checked = 0;
  for (const Interval& X : boxes) {
    affine_detail::Linearization c;
    bool has_chord;
    if constexpr (Fns::kMonotone) has_chord = affine_detail::chord_linearization<Fns>(X, c);
    else has_chord = affine_detail::piecewise_chord<Fns>(X, c);
    const affine_detail::Linearization L = affine_detail::linearize<Fns>(X);
    std::vector<double> ts = {X.lo(), X.hi(), 0.5 * X.lo() + 0.5 * X.hi(), 0.0};
    if (has_chord) chord_points<Fns>(c, ts);
    for (int j = 0; j < 16; ++j) ts.push_back(X.lo() + (X.hi() - X.lo()) * unit(rng));
    for (double t : ts) {
      if (!std::isfinite(t) || !X.contains(t)) continue;
      const Big gt = g(Big(t));
      const std::string at = std::string(name) + " on [" + std::to_string(X.lo()) + ", " + std::to_string(X.hi()) +
                             "] at t = " + std::to_string(t);
      if (has_chord) {
        const Big v = gt - Big(c.alpha) * Big(t);
        EXPECT_TRUE(in(v, Interval(c.lower, c.upper)))
            << at << ": chord " << v.approx() << " not in [" << c.lower << ", " << c.upper << "]";
      }
      const Big v = gt - Big(L.alpha) * Big(t);
      EXPECT_TRUE(in(v, Interval(L.lower, L.upper))) << at << ": linearize";
      ++checked;
    }
  }
  return checked;
}

// The ranges the chord tests take: `fixed`, then 400 random ones of centres in
// [-spread, spread] and widths from 1e-9 to 80.
std::vector<Interval> chord_ranges(std::vector<Interval> fixed, double spread, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> centre(-spread, spread), unit(0, 1);
  const double widths[] = {1e-9, 1e-5, 1e-2, 0.3, 1.5, 6, 20, 80};
  for (int k = 0; k < 400; ++k) {
    const double c = centre(rng), w = widths[k % 8];
    fixed.push_back({c - w / 2 * unit(rng), c + w / 2 * unit(rng)});
  }
  return fixed;
}

Big exact_tanh(const Big& t) { return btanh(t); }
Big exact_sigmoid(const Big& t) { return sig(t); }
Big exact_softplus(const Big& t) { return blog1p(bexp(t)); }

TEST(ActivationBounds, ChordLinearizationsHoldTheExactValues) {
  std::mt19937_64 rng(17);
  const std::vector<Interval> boxes =
      chord_ranges({{-1, 1}, {-0.5, 0.5}, {0, 3}, {-3, 0}, {1, 2}, {-2, -1}, {-40, 30}, {-700, 700},
                    {-1e-300, 1e-300}, {30, 40}, {-40, -30}, {0.2, 0.2000001}},
                   6, rng);
  long checked = check_chord<affine_detail::TanhFns>(boxes, exact_tanh, "tanh", rng);
  checked += check_chord<affine_detail::SigmoidFns>(boxes, exact_sigmoid, "sigmoid", rng);
  checked += check_chord<affine_detail::SoftplusFns>(boxes, exact_softplus, "softplus", rng);
  EXPECT_GT(checked, 30000);

  affine_detail::Linearization c;
  ASSERT_TRUE(affine_detail::chord_linearization<affine_detail::TanhFns>(Interval(-1, 1), c));
  EXPECT_LT(c.upper - c.lower, 2 * 0.0820);  // max of tanh t - tanh(1) t is 0.0818 (t = 0.53)
  EXPECT_GT(c.upper - c.lower, 2 * 0.0817);
  const affine_detail::Linearization L = affine_detail::linearize<affine_detail::TanhFns>(Interval(-1, 1));
  EXPECT_EQ(L.alpha, c.alpha);
}

Big exact_tanh_slope(const Big& t) {
  const Big T = btanh(t);
  return Big(1.0) - T * T;
}
Big exact_sigmoid_slope(const Big& t) {
  const Big s = sig(t);
  return s * (Big(1.0) - s);
}

TEST(ActivationBounds, SlopeChordsHoldTheExactValues) {
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> unit(0, 1);
  const std::vector<Interval> boxes =
      chord_ranges({{-1, 1}, {-3, 3}, {0, 2}, {-2, 0}, {1, 1.5}, {0.6, 0.7}, {1.3, 1.35}, {-0.6584795, -0.6584785},
                    {-40, 30}, {-700, 700}, {30, 40}, {0.2, 0.2000001}},
                   4, rng);
  // The slopes tanh' = 1 - tanh^2 and sigmoid' = s (1 - s), which are not
  // monotone, by the piecewise chord.
  long checked = check_chord<affine_detail::TanhSlopeFns>(boxes, exact_tanh_slope, "tanh'", rng);
  checked += check_chord<affine_detail::SigmoidSlopeFns>(boxes, exact_sigmoid_slope, "sigmoid'", rng);
  EXPECT_GT(checked, 20000);

  // The stationary points are where the slope's derivative is alpha.
  double roots[3];
  ASSERT_EQ(affine_detail::TanhSlopeFns::stationary(0.3, roots), 2);  // the third has |tanh t| > 1
  for (double t : {roots[0], roots[1]}) EXPECT_NEAR(-2 * std::tanh(t) / std::cosh(t) / std::cosh(t), 0.3, 1e-12);
  ASSERT_EQ(affine_detail::SigmoidSlopeFns::stationary(-0.05, roots), 2);
  for (double t : {roots[0], roots[1]}) {
    const double s = 1 / (1 + std::exp(-t));
    EXPECT_NEAR(s * (1 - s) * (1 - 2 * s), -0.05, 1e-12);
  }
  // The tangent bound holds for any t0 of a piece where e's curvature has one
  // sign, not only at the stationary point (where it is flat): random pieces and
  // random t0, against MPFR.
  std::uniform_real_distribution<double> wide(-3, 3);
  int tangents = 0;
  for (int k = 0; k < 3000; ++k) {
    double a = wide(rng), b = wide(rng);
    if (a > b) std::swap(a, b);
    const Interval P(a, b), G2 = affine_detail::TanhSlopeFns::g2_over_x(P);
    if (!(G2.lo() >= 0 || G2.hi() <= 0)) continue;
    const double alpha = 2 * unit(rng) - 1, t0 = a + (b - a) * unit(rng);
    const Interval T = affine_detail::tangent_over<affine_detail::TanhSlopeFns>(a, b, t0, Interval(alpha));
    for (int j = 0; j < 4; ++j) {
      const double t = a + (b - a) * unit(rng);
      const Big v = exact_tanh_slope(Big(t)) - Big(alpha) * Big(t);
      if (G2.lo() >= 0) EXPECT_TRUE(in(v, Interval(T.lo(), INFINITY))) << "convex on [" << a << ", " << b << "]";
      else EXPECT_TRUE(in(v, Interval(-INFINITY, T.hi()))) << "concave on [" << a << ", " << b << "]";
      ++tangents;
    }
  }
  EXPECT_GT(tangents, 1000);

  // Over [0, 2] tanh' lies within 0.098 of its chord; the centred Taylor
  // form's remainder there is 1.39. linearize takes the chord.
  affine_detail::Linearization c;
  ASSERT_TRUE(affine_detail::piecewise_chord<affine_detail::TanhSlopeFns>(Interval(0, 2), c));
  EXPECT_LT(c.upper - c.lower, 2 * 0.0976);
  EXPECT_GT(c.upper - c.lower, 2 * 0.0970);
  EXPECT_EQ(affine_detail::linearize<affine_detail::TanhSlopeFns>(Interval(0, 2)).alpha, c.alpha);
}

// A kink inside X: the slope's enclosure is the whole Clarke hull, and no
// second derivative is claimed where g' jumps.
TEST(ActivationBounds, KinksGiveTheClarkeHullAndNoSecondDerivative) {
  const Interval X(-0.5, 0.25);
  EXPECT_EQ(activation_slope_over(Activation::kRelu, 1, X).lo(), 0.0);
  EXPECT_EQ(activation_slope_over(Activation::kRelu, 1, X).hi(), 1.0);
  EXPECT_EQ(activation_slope_over(Activation::kLeakyRelu, 0.2, X).lo(), 0.2);
  EXPECT_FALSE(activation_second_over(Activation::kRelu, 1, X).has_value());
  EXPECT_FALSE(activation_second_over(Activation::kElu, 0.5, X).has_value());
  EXPECT_TRUE(activation_second_over(Activation::kElu, 1, X).has_value());  // elu with alpha 1 is C1
  EXPECT_TRUE(activation_second_over(Activation::kRelu, 1, Interval(0.1, 0.2)).has_value());
  // On one side of the kink the linearization is exact up to rounding.
  const auto L = linearize_activation(Activation::kLeakyRelu, 0.2, Interval(-3, -1));
  EXPECT_EQ(L.alpha, 0.2);
  EXPECT_LT(L.upper - L.lower, 1e-15);
  // Across it, the breakpoint hull: relu on [-1, 1] is 0.5 t + [0, 0.5].
  const auto R = linearize_activation(Activation::kRelu, 1, Interval(-1, 1));
  EXPECT_EQ(R.alpha, 0.5);
  EXPECT_NEAR(R.lower, 0.0, 1e-15);
  EXPECT_NEAR(R.upper, 0.5, 1e-15);
}

// Each bracket of a critical point holds a sign change of the derivative that
// vanishes there (the enclosures' piecewise monotonicity rests on them).
TEST(ActivationBounds, CriticalPointBracketsHoldASignChange) {
  auto silu_d = [](double t) { return exact(Activation::kSilu, 1, t).d_left.approx(); };
  auto silu_d2 = [](double t) { return exact(Activation::kSilu, 1, t).d2.approx(); };
  auto gelu_d = [](double t) { return exact(Activation::kGelu, 1, t).d_left.approx(); };
  auto gelu_d2 = [](double t) { return exact(Activation::kGelu, 1, t).d2.approx(); };
  EXPECT_LT(silu_d(-1.2785), 0);
  EXPECT_GT(silu_d(-1.2784), 0);
  EXPECT_LT(silu_d2(-2.3994), 0);
  EXPECT_GT(silu_d2(-2.3993), 0);
  EXPECT_GT(silu_d2(2.3993), 0);
  EXPECT_LT(silu_d2(2.3994), 0);
  EXPECT_LT(gelu_d(-0.7518), 0);
  EXPECT_GT(gelu_d(-0.7517), 0);
  EXPECT_LT(gelu_d2(-1.41422), 0);
  EXPECT_GT(gelu_d2(-1.41421), 0);
  EXPECT_GT(gelu_d2(1.41421), 0);
  EXPECT_LT(gelu_d2(1.41422), 0);
}

}  // namespace
}  // namespace asnde
