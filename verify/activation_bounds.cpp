#include "verify/activation_bounds.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <limits>

namespace asnde {

namespace {

// Increasing: the ends, widened.
Interval expm1_over(const Interval& x) {
  const Interval r = Interval::outward(std::expm1(x.lo()), std::expm1(x.hi()), kSpecialUlps);
  return Interval(std::max(r.lo(), -1.0), r.hi());
}
// Decreasing: the ends swapped, widened; erfc lies in [0, 2].
Interval erfc_over(const Interval& x) {
  const Interval r = Interval::outward(std::erfc(x.hi()), std::erfc(x.lo()), kSpecialUlps);
  return Interval(std::max(r.lo(), 0.0), std::min(r.hi(), 2.0));
}
// The constants as intervals that hold the reals (the nearest doubles, one ulp out).
Interval inv_sqrt2() { return Interval::outward(0.70710678118654752440, 0.70710678118654752440); }
Interval inv_sqrt_2pi() { return Interval::outward(0.39894228040143267794, 0.39894228040143267794); }

// s (1 - s) = 1/4 - (s - 1/2)^2, tight in s.
Interval s_one_minus_s(const Interval& s) { return Interval(0.25) - sqr(s - Interval(0.5)); }

// The standard normal CDF and density.
Interval normal_cdf_over(const Interval& x) { return Interval(0.5) * erfc_over(-(x * inv_sqrt2())); }
Interval normal_pdf_over(const Interval& x) { return exp(Interval(-0.5) * sqr(x)) * inv_sqrt_2pi(); }

// Direct interval evaluations of the formulas: sound over any X, tight at points.
Interval silu_f(const Interval& x) { return x * sigmoid(x); }
Interval silu_d(const Interval& x) {
  const Interval s = sigmoid(x);
  return s * (Interval(1.0) + x * (Interval(1.0) - s));
}
Interval silu_d2(const Interval& x) {
  const Interval s = sigmoid(x);
  return s_one_minus_s(s) * (Interval(2.0) + x * (Interval(1.0) - Interval(2.0) * s));
}
Interval gelu_f(const Interval& x) { return x * normal_cdf_over(x); }
Interval gelu_d(const Interval& x) { return normal_cdf_over(x) + x * normal_pdf_over(x); }
Interval gelu_d2(const Interval& x) { return normal_pdf_over(x) * (Interval(2.0) - sqr(x)); }

// A bracket [lo, hi] of a critical point.
struct Bracket {
  double lo, hi;
};
constexpr Bracket kSiluMin{-1.2785, -1.2784};  // silu' = 0
constexpr Bracket kSiluSlopeMin{-2.3994, -2.3993}, kSiluSlopeMax{2.3993, 2.3994};  // silu'' = 0
constexpr Bracket kGeluMin{-0.7518, -0.7517};  // gelu' = 0
constexpr Bracket kGeluSlopeMin{-1.41422, -1.41421}, kGeluSlopeMax{1.41421, 1.41422};  // gelu'' = 0 at +-sqrt 2

// f monotone between the critical points: its range over X is the hull of the
// ends and of f over each bracket that meets X (which holds the critical value
// when the critical point lies in X).
template <class F>
Interval piecewise_monotone(const Interval& x, F f, std::initializer_list<Bracket> critical) {
  if (!std::isfinite(x.lo()) || !std::isfinite(x.hi())) return f(x);
  Interval r = join(f(Interval(x.lo())), f(Interval(x.hi())));
  for (const Bracket& b : critical)
    if (b.hi >= x.lo() && b.lo <= x.hi()) r = join(r, f(Interval(std::max(b.lo, x.lo()), std::min(b.hi, x.hi()))));
  return r;
}

// ---- the elementwise functions of ONNX graphs ----------------------------------

// sin (half_pi_shift 1) or cos (0) over X: the hull of the ends, widened by
// kLibmUlps (glibc's sin and cos stay within 1 ulp, with exact argument
// reduction), and +-1 where X may hold a crest: the crests are at
// (k + shift / 2) pi with value (-1)^k, and every k with its crest in X lies
// between the ceiling of the lower and the floor of the upper end of
// (X - shift pi / 2) / pi computed outward (perhaps one more k: only wider).
Interval periodic_over(const Interval& x, int half_pi_shift) {
  const Interval whole(-1.0, 1.0);
  if (!std::isfinite(x.lo()) || !std::isfinite(x.hi()) || x.hi() - x.lo() > 7.0) return whole;
  const Interval pi = Interval::outward(M_PI, M_PI);  // M_PI is within half an ulp of pi
  const Interval shift = Interval(0.5 * half_pi_shift) * pi;
  const double klo = std::ceil(((Interval(x.lo()) - shift) / pi).lo());
  const double khi = std::floor(((Interval(x.hi()) - shift) / pi).hi());
  if (!(khi - klo < 4)) return whole;
  auto f = [&](double t) { return half_pi_shift ? std::sin(t) : std::cos(t); };
  const double a = f(x.lo()), b = f(x.hi());
  Interval r = Interval::outward(std::min(a, b), std::max(a, b), Interval::kLibmUlps);
  double lo = std::max(r.lo(), -1.0), hi = std::min(r.hi(), 1.0);
  for (double k = klo; k <= khi; k += 1) {
    if (std::fmod(std::fabs(k), 2.0) == 0) hi = 1.0;
    else lo = -1.0;
  }
  return Interval(lo, hi);
}
Interval sin_over(const Interval& x) { return periodic_over(x, 1); }
Interval cos_over(const Interval& x) { return periodic_over(x, 0); }

// log over X (increasing; -inf to +inf where X reaches 0 or below: undefined).
Interval log_over(const Interval& x) {
  if (!(x.lo() > 0)) return Interval::entire();
  return Interval::outward(std::log(x.lo()), std::log(x.hi()), Interval::kLibmUlps);
}
// 1 / X and -1 / X^2 for X > 0.
Interval recip_over(const Interval& x) { return x.lo() > 0 ? Interval(1.0) / x : Interval::entire(); }

// x^e over X for a constant exponent e. Integer e: x^e is monotone on X when e
// is odd, or X lies on one side of 0; even e > 0 over an X holding 0 gives
// [0, the larger end]; e < 0 over an X holding 0 is unbounded. Other e: x^e is
// defined for x >= 0 (x > 0 when e < 0) and monotone there. glibc's pow stays
// within 1 ulp; the ends are widened by kLibmUlps.
Interval pow_over(const Interval& x, double e) {
  if (e == 0) return Interval(1.0);
  if (!std::isfinite(x.lo()) || !std::isfinite(x.hi()) || !std::isfinite(e)) return Interval::entire();
  auto end = [e](double t) { return std::pow(t, e); };
  const bool integer = e == std::trunc(e) && std::fabs(e) < 0x1p52;
  if (!integer) {
    if (!(x.lo() >= 0) || (e < 0 && !(x.lo() > 0))) return Interval::entire();
    const double a = end(x.lo()), b = end(x.hi());
    const Interval r = Interval::outward(std::min(a, b), std::max(a, b), Interval::kLibmUlps);
    return Interval(std::max(r.lo(), 0.0), r.hi());
  }
  const bool even = std::fmod(e, 2.0) == 0;
  const bool holds_zero = x.lo() <= 0 && x.hi() >= 0;
  if (holds_zero && e < 0) return Interval::entire();
  const double a = end(x.lo()), b = end(x.hi());
  if (holds_zero && even) return Interval(0.0, Interval::outward(std::max(a, b), std::max(a, b), Interval::kLibmUlps).hi());
  Interval r = Interval::outward(std::min(a, b), std::max(a, b), Interval::kLibmUlps);
  if (even) r = Interval(std::max(r.lo(), 0.0), r.hi());
  return r;
}
// e - k exactly (TwoSum: the rounding error of the difference is computed
// exactly); false when the difference is not a double.
bool exact_difference(double e, double k, double& d) {
  d = e - k;
  const double bb = d - e;
  const double err = (e - (d - bb)) + (-k - bb);
  return std::isfinite(d) && err == 0;
}
// c x^(e - k) over X for the derivatives of x^e (c the falling factorial).
Interval pow_derivative_over(const Interval& x, double e, int k) {
  Interval c(1.0);
  for (int j = 0; j < k; ++j) {
    double f = 0;
    if (!exact_difference(e, j, f)) return Interval::entire();
    if (f == 0) return Interval(0.0);  // e is an integer below k: the derivative vanishes
    c = c * Interval(f);
  }
  double d = 0;
  if (!exact_difference(e, k, d)) return Interval::entire();
  return c * pow_over(x, d);
}

bool increasing(Activation a) {
  return a == Activation::kIdentity || a == Activation::kTanh || a == Activation::kSigmoid ||
         a == Activation::kSoftplus || a == Activation::kRelu || a == Activation::kLeakyRelu ||
         a == Activation::kElu || a == Activation::kExp || a == Activation::kLog;
}

double width(const affine_detail::Linearization& l) { return l.upper - l.lower; }

// r >= max(h - c, c - l) for the centre c of [l, h].
double half_width_up(const Interval& x, double c) {
  return std::max((Interval(x.hi()) - Interval(c)).hi(), (Interval(c) - Interval(x.lo())).hi());
}

// g(t) - alpha t over X by the mean value form: G(c) - alpha c + (G'(X) - alpha) [-r, r].
affine_detail::Linearization mean_value_form(const Interval& g_c, double c, double r, const Interval& d_over,
                                             double alpha) {
  const Interval A(alpha);
  const Interval T = g_c - A * Interval(c) + (d_over - A) * Interval(-r, r);
  return {alpha, T.lo(), T.hi()};
}

}  // namespace

Interval activation_value_over(Activation a, double p, const Interval& x) {
  switch (a) {
    case Activation::kIdentity: return x;
    case Activation::kTanh: return tanh(x);
    case Activation::kSigmoid: return sigmoid(x);
    case Activation::kSoftplus:
      if (p == 1) return softplus(x);
      return softplus(Interval(p) * x) / Interval(p);
    case Activation::kRelu: return Interval(std::max(x.lo(), 0.0), std::max(x.hi(), 0.0));
    case Activation::kLeakyRelu: {
      auto end = [p](double t) { return t > 0 ? Interval(t) : Interval(p) * Interval(t); };
      return Interval(end(x.lo()).lo(), end(x.hi()).hi());
    }
    case Activation::kElu: {
      auto end = [p](double t) { return t > 0 ? Interval(t) : Interval(p) * expm1_over(Interval(t)); };
      return Interval(std::max(end(x.lo()).lo(), -p), end(x.hi()).hi());
    }
    case Activation::kSilu: return piecewise_monotone(x, silu_f, {kSiluMin});
    case Activation::kGelu: return piecewise_monotone(x, gelu_f, {kGeluMin});
    case Activation::kExp: return exp(x);
    case Activation::kLog: return log_over(x);
    case Activation::kSin: return sin_over(x);
    case Activation::kCos: return cos_over(x);
    case Activation::kPow: return pow_over(x, p);
  }
  return Interval::entire();
}

Interval activation_slope_over(Activation a, double p, const Interval& x) {
  switch (a) {
    case Activation::kIdentity: return Interval(1.0);
    case Activation::kTanh: return tanh_derivative(x);
    case Activation::kSigmoid: return sigmoid_derivative(x);
    case Activation::kSoftplus: return sigmoid(p == 1 ? x : Interval(p) * x);
    case Activation::kRelu:
      if (x.lo() > 0) return Interval(1.0);
      if (x.hi() < 0) return Interval(0.0);
      return Interval(0.0, 1.0);
    case Activation::kLeakyRelu:
      if (x.lo() > 0) return Interval(1.0);
      if (x.hi() < 0) return Interval(p);
      return Interval(std::min(p, 1.0), std::max(p, 1.0));
    case Activation::kElu:
      if (x.lo() > 0) return Interval(1.0);
      if (x.hi() < 0) return Interval(p) * exp(x);
      return join(Interval(p) * exp(Interval(x.lo(), 0.0)), Interval(1.0));
    case Activation::kSilu: return piecewise_monotone(x, silu_d, {kSiluSlopeMin, kSiluSlopeMax});
    case Activation::kGelu: return piecewise_monotone(x, gelu_d, {kGeluSlopeMin, kGeluSlopeMax});
    case Activation::kExp: return exp(x);
    case Activation::kLog: return recip_over(x);
    case Activation::kSin: return cos_over(x);
    case Activation::kCos: return -sin_over(x);
    case Activation::kPow: return pow_derivative_over(x, p, 1);
  }
  return Interval::entire();
}

std::optional<Interval> activation_second_over(Activation a, double p, const Interval& x) {
  const bool holds_kink = x.lo() <= 0 && x.hi() >= 0;
  switch (a) {
    case Activation::kIdentity: return Interval(0.0);
    case Activation::kTanh: {
      const Interval T = tanh(x);
      return Interval(-2.0) * T * (Interval(1.0) - sqr(T));
    }
    case Activation::kSigmoid: {
      const Interval s = sigmoid(x);
      return s_one_minus_s(s) * (Interval(1.0) - Interval(2.0) * s);
    }
    case Activation::kSoftplus: return Interval(p) * s_one_minus_s(sigmoid(p == 1 ? x : Interval(p) * x));
    case Activation::kRelu:
      if (!holds_kink) return Interval(0.0);
      return std::nullopt;
    case Activation::kLeakyRelu:
      if (!holds_kink || p == 1) return Interval(0.0);
      return std::nullopt;
    case Activation::kElu:
      if (x.lo() > 0) return Interval(0.0);
      if (x.hi() < 0) return Interval(p) * exp(x);
      if (p == 1) return join(Interval(0.0), exp(Interval(x.lo(), 0.0)));  // elu' is continuous at 0
      return std::nullopt;
    case Activation::kSilu: return silu_d2(x);
    case Activation::kGelu: return gelu_d2(x);
    case Activation::kExp: return exp(x);
    case Activation::kLog: return x.lo() > 0 ? -sqr(recip_over(x)) : Interval::entire();
    case Activation::kSin: return -sin_over(x);
    case Activation::kCos: return -cos_over(x);
    case Activation::kPow: return pow_derivative_over(x, p, 2);
  }
  return std::nullopt;
}

affine_detail::Linearization linearize_activation(Activation a, double p, const Interval& x) {
  using affine_detail::Linearization;
  const double inf = std::numeric_limits<double>::infinity();
  Linearization best{0, -inf, inf};
  auto consider = [&](const Linearization& l) {
    if (std::isfinite(l.lower) && std::isfinite(l.upper) && std::isfinite(l.alpha) && width(l) < width(best))
      best = l;
  };
  const double c = 0.5 * x.lo() + 0.5 * x.hi();
  const double r = half_width_up(x, c);
  const Interval g_c = activation_value_over(a, p, Interval(c));
  const Interval d_over = activation_slope_over(a, p, x);
  if (std::isfinite(d_over.lo()) && std::isfinite(d_over.hi()))
    consider(mean_value_form(g_c, c, r, d_over, d_over.mid()));
  if (const auto d2 = activation_second_over(a, p, x)) {
    // Centred Taylor: g(c) + g'(c)(t - c) + g''(xi)(t - c)^2 / 2, g' Lipschitz on X.
    const Interval d_c = activation_slope_over(a, p, Interval(c));
    const double alpha = d_c.mid();
    const Interval A(alpha);
    const Interval T = g_c - A * Interval(c) + (d_c - A) * Interval(-r, r) +
                       Interval(0.5) * *d2 * Interval(0.0, (Interval(r) * Interval(r)).hi());
    consider({alpha, T.lo(), T.hi()});
  }
  const Interval g_lo = activation_value_over(a, p, Interval(x.lo()));
  const Interval g_hi = activation_value_over(a, p, Interval(x.hi()));
  if (increasing(a)) {
    // Min-range: alpha <= g' on X, so g(t) - alpha t is nondecreasing.
    const double alpha = std::max(0.0, d_over.lo());
    const Interval A(alpha);
    consider({alpha, (g_lo - A * Interval(x.lo())).lo(), (g_hi - A * Interval(x.hi())).hi()});
  }
  if (a == Activation::kRelu || a == Activation::kLeakyRelu) {
    // Piecewise linear: g(t) - alpha t is extreme at the breakpoints lo, 0, hi.
    const double alpha =
        x.hi() > x.lo() ? (g_hi.mid() - g_lo.mid()) / (x.hi() - x.lo()) : activation_slope_over(a, p, x).mid();
    const Interval A(alpha);
    Interval T = join(g_lo - A * Interval(x.lo()), g_hi - A * Interval(x.hi()));
    if (x.lo() < 0 && x.hi() > 0) T = join(T, Interval(0.0));  // g(0) - alpha 0 = 0
    consider({alpha, T.lo(), T.hi()});
  }
  return best;
}

affine_detail::Linearization linearize_activation_slope(Activation a, double p, const Interval& x) {
  using affine_detail::Linearization;
  const Interval d_over = activation_slope_over(a, p, x);
  Linearization best{0.0, d_over.lo(), d_over.hi()};  // the constant hull
  if (const auto d2 = activation_second_over(a, p, x)) {
    if (std::isfinite(d2->lo()) && std::isfinite(d2->hi())) {
      const double c = 0.5 * x.lo() + 0.5 * x.hi();
      const Linearization m =
          mean_value_form(activation_slope_over(a, p, Interval(c)), c, half_width_up(x, c), *d2, d2->mid());
      if (std::isfinite(m.lower) && std::isfinite(m.upper) && width(m) < width(best)) best = m;
    }
  }
  return best;
}

}  // namespace asnde
