#pragma once
// Closed intervals of reals with outward rounding: the scalar of the verifier's
// bounds. Every floating-point result is widened outward so that the interval
// contains the exact real result of the operation on any reals in the operands.
//
// Rounding argument. In round-to-nearest, each of + - * / and sqrt returns the
// exact result rounded to the nearest double (IEEE 754), an error of at most half
// an ulp; stepping the lower end down and the upper end up by one ulp (nextafter)
// therefore contains the exact result. Library functions (exp, log1p, tanh) are
// not correctly rounded: glibc's manual ("Known Maximum Errors in Math
// Functions") lists at most 2 ulp for them on x86-64; the ends are widened by
// kLibmUlps = 4 ulp, twice that. Monotone functions are evaluated at the ends.
// Overflow goes to +-inf, which stays sound. The build uses -ffp-contract=off and
// no -ffast-math, so the compiler performs the operations as written.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>

#include "verify/rounding.hpp"

namespace asnde {


class Interval {
 public:
  static constexpr int kLibmUlps = rounding::kLibmUlps;

  Interval() = default;
  Interval(double v) : lo_(v), hi_(v) {}  // NOLINT: a point, exactly
  Interval(double lo, double hi) : lo_(lo), hi_(hi) {}

  double lo() const { return lo_; }
  double hi() const { return hi_; }
  double mid() const { return 0.5 * (lo_ + hi_); }
  double rad() const { return std::max(hi_ - mid(), mid() - lo_); }  // rounded; use for heuristics only
  double width() const { return hi_ - lo_; }
  bool contains(double v) const { return lo_ <= v && v <= hi_; }
  bool is_empty() const { return !(lo_ <= hi_); }

  static Interval hull(double a, double b) { return Interval(std::min(a, b), std::max(a, b)); }
  static Interval entire() {
    return Interval(-std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity());
  }

  /// One ulp outward on each side.
  static Interval outward(double lo, double hi, int ulps = 1) {
    for (int i = 0; i < ulps; ++i) {
      lo = next_down(lo);
      hi = next_up(hi);
    }
    return Interval(lo, hi);
  }

  Interval& operator+=(const Interval& o) { return *this = outward(lo_ + o.lo_, hi_ + o.hi_); }
  Interval& operator-=(const Interval& o) { return *this = outward(lo_ - o.hi_, hi_ - o.lo_); }
  Interval& operator*=(const Interval& o) {
    const double a = lo_ * o.lo_, b = lo_ * o.hi_, c = hi_ * o.lo_, d = hi_ * o.hi_;
    // 0 * inf is NaN: an unbounded factor times a factor containing 0 is unbounded.
    if (std::isnan(a) || std::isnan(b) || std::isnan(c) || std::isnan(d)) return *this = entire();
    return *this = outward(std::min({a, b, c, d}), std::max({a, b, c, d}));
  }
  Interval& operator/=(const Interval& o) {
    if (o.lo_ <= 0 && o.hi_ >= 0) return *this = entire();
    const double a = lo_ / o.lo_, b = lo_ / o.hi_, c = hi_ / o.lo_, d = hi_ / o.hi_;
    return *this = outward(std::min({a, b, c, d}), std::max({a, b, c, d}));
  }

 private:
  double lo_ = 0, hi_ = 0;
};

/// Equal ends (Eigen's products compare a scalar with zero).
inline bool operator==(const Interval& a, const Interval& b) { return a.lo() == b.lo() && a.hi() == b.hi(); }
inline bool operator!=(const Interval& a, const Interval& b) { return !(a == b); }

inline Interval operator+(Interval a, const Interval& b) { return a += b; }
inline Interval operator-(Interval a, const Interval& b) { return a -= b; }
inline Interval operator*(Interval a, const Interval& b) { return a *= b; }
inline Interval operator/(Interval a, const Interval& b) { return a /= b; }
inline Interval operator-(const Interval& a) { return Interval(-a.hi(), -a.lo()); }

/// Union of two intervals.
inline Interval join(const Interval& a, const Interval& b) {
  return Interval(std::min(a.lo(), b.lo()), std::max(a.hi(), b.hi()));
}

/// x^2, tight (not x * x, which loses the dependency).
inline Interval sqr(const Interval& x) {
  const double a = x.lo() * x.lo(), b = x.hi() * x.hi();
  if (x.lo() <= 0 && x.hi() >= 0) return Interval(0.0, Interval::outward(0, std::max(a, b)).hi());
  const Interval r = Interval::outward(std::min(a, b), std::max(a, b));
  return Interval(std::max(0.0, r.lo()), r.hi());
}

/// |x|.
inline Interval abs(const Interval& x) {
  if (x.lo() >= 0) return x;
  if (x.hi() <= 0) return -x;
  return Interval(0.0, std::max(-x.lo(), x.hi()));
}

namespace interval_detail {
// A monotone increasing library function at the ends, widened by kLibmUlps, and
// clipped to the function's known range [range_lo, range_hi].
template <class F>
Interval increasing(const Interval& x, F f, double range_lo, double range_hi) {
  Interval r = Interval::outward(f(x.lo()), f(x.hi()), Interval::kLibmUlps);
  return Interval(std::max(r.lo(), range_lo), std::min(r.hi(), range_hi));
}
}  // namespace interval_detail

inline Interval exp(const Interval& x) {
  return interval_detail::increasing(x, [](double v) { return std::exp(v); }, 0.0,
                                     std::numeric_limits<double>::infinity());
}
inline Interval log1p(const Interval& x) {
  return interval_detail::increasing(x, [](double v) { return std::log1p(v); },
                                     -std::numeric_limits<double>::infinity(),
                                     std::numeric_limits<double>::infinity());
}
inline Interval tanh(const Interval& x) {
  return interval_detail::increasing(x, [](double v) { return std::tanh(v); }, -1.0, 1.0);
}
/// sigmoid = 1 / (1 + e^-x), increasing: exp at the ends, then outward + and /.
inline Interval sigmoid(const Interval& x) {
  const Interval one(1.0);
  const Interval r = one / (one + exp(-x));
  return Interval(std::max(0.0, r.lo()), std::min(1.0, r.hi()));
}
/// softplus = log(1 + e^x) = max(x, 0) + log1p(e^-|x|), increasing: at the ends.
inline Interval softplus(const Interval& x) {
  auto end = [](double v) {
    const Interval p(std::max(v, 0.0));
    return p + log1p(exp(Interval(-std::fabs(v))));
  };
  const Interval a = end(x.lo()), b = end(x.hi());
  return Interval(std::max(0.0, a.lo()), b.hi());
}

/// tanh'(x) = 1 - tanh(x)^2 over x: largest at the point of x nearest 0.
inline Interval tanh_derivative(const Interval& x) {
  const Interval t = tanh(x);
  return Interval(1.0) - sqr(t);
}
/// sigmoid'(x) = s (1 - s): largest where s is nearest 1/2, i.e. x nearest 0.
inline Interval sigmoid_derivative(const Interval& x) {
  const Interval s = sigmoid(x);
  // s (1 - s) = 1/4 - (s - 1/2)^2, tight in s.
  return Interval(0.25) - sqr(s - Interval(0.5));
}

inline std::string to_string(const Interval& x) {
  return "[" + std::to_string(x.lo()) + ", " + std::to_string(x.hi()) + "]";
}

}  // namespace asnde
