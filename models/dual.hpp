#pragma once
// A dual number a + d eps (eps^2 = 0): one forward-mode tangent carried through
// any code written for a generic scalar T. Running the network's own forward-mode
// Jacobian code on Duals gives exact second derivatives, which the worst-case
// search needs for the gradient of v^T S(z) v (S holds first derivatives of both
// networks). Comparisons look at the value only, as in Ceres' jet.h.
#include <Eigen/Core>

#include <cmath>

namespace asnde {

struct Dual {
  double a = 0;  ///< value
  double d = 0;  ///< derivative along the seeded direction
  Dual() = default;
  Dual(double value) : a(value) {}  // NOLINT: implicit from constants, like a double
  Dual(double value, double deriv) : a(value), d(deriv) {}
  Dual& operator+=(const Dual& o) { a += o.a; d += o.d; return *this; }
  Dual& operator-=(const Dual& o) { a -= o.a; d -= o.d; return *this; }
  Dual& operator*=(const Dual& o) { d = d * o.a + a * o.d; a *= o.a; return *this; }
  Dual& operator/=(const Dual& o) { *this = Dual(a / o.a, (d * o.a - a * o.d) / (o.a * o.a)); return *this; }
};

inline Dual operator+(Dual x, const Dual& y) { return x += y; }
inline Dual operator-(Dual x, const Dual& y) { return x -= y; }
inline Dual operator*(Dual x, const Dual& y) { return x *= y; }
inline Dual operator/(Dual x, const Dual& y) { return x /= y; }
inline Dual operator-(const Dual& x) { return Dual(-x.a, -x.d); }
inline Dual operator+(const Dual& x) { return x; }
inline bool operator<(const Dual& x, const Dual& y) { return x.a < y.a; }
inline bool operator>(const Dual& x, const Dual& y) { return x.a > y.a; }
inline bool operator<=(const Dual& x, const Dual& y) { return x.a <= y.a; }
inline bool operator>=(const Dual& x, const Dual& y) { return x.a >= y.a; }
inline bool operator==(const Dual& x, const Dual& y) { return x.a == y.a; }
inline bool operator!=(const Dual& x, const Dual& y) { return x.a != y.a; }

inline Dual exp(const Dual& x) {
  const double e = std::exp(x.a);
  return Dual(e, e * x.d);
}
inline Dual expm1(const Dual& x) { return Dual(std::expm1(x.a), x.d * std::exp(x.a)); }
/// erfc' = -2 / sqrt(pi) e^(-x^2)
inline Dual erfc(const Dual& x) {
  return Dual(std::erfc(x.a), -1.12837916709551257390 * std::exp(-x.a * x.a) * x.d);
}
inline Dual log1p(const Dual& x) { return Dual(std::log1p(x.a), x.d / (1 + x.a)); }
inline Dual tanh(const Dual& x) {
  const double t = std::tanh(x.a);
  return Dual(t, (1 - t * t) * x.d);
}
inline Dual abs(const Dual& x) { return x.a < 0 ? -x : x; }
inline Dual log(const Dual& x) { return Dual(std::log(x.a), x.d / x.a); }
inline Dual sin(const Dual& x) { return Dual(std::sin(x.a), std::cos(x.a) * x.d); }
inline Dual cos(const Dual& x) { return Dual(std::cos(x.a), -std::sin(x.a) * x.d); }
/// x^p for a constant exponent p: (x^p)' = p x^(p - 1).
inline Dual pow(const Dual& x, double p) { return Dual(std::pow(x.a, p), p * std::pow(x.a, p - 1) * x.d); }
inline Dual sqrt(const Dual& x) {
  const double s = std::sqrt(x.a);
  return Dual(s, x.d / (2 * s));
}

}  // namespace asnde

namespace Eigen {
template <>
struct NumTraits<asnde::Dual> : NumTraits<double> {
  using Real = asnde::Dual;
  using NonInteger = asnde::Dual;
  using Nested = asnde::Dual;
  using Literal = asnde::Dual;
  enum { IsComplex = 0, IsInteger = 0, IsSigned = 1, RequireInitialization = 1, ReadCost = 2, AddCost = 2, MulCost = 4 };
};
}  // namespace Eigen
