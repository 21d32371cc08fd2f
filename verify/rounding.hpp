#pragma once
// The rounding argument's one module. Every bound of the verifier is computed in
// IEEE 754 binary64 arithmetic rounded to nearest and made safe by the terms
// defined here:
//  * kU = 2^-53, the unit roundoff: a correctly rounded operation on normal
//    numbers errs by at most kU times its exact result;
//  * gamma(k) = k u / (1 - k u): a sum or dot product of k terms in any order
//    errs by at most gamma_k times the sum of the terms' magnitudes (Higham,
//    Accuracy and Stability of Numerical Algorithms, 2nd ed., section 3.1);
//  * next_up / next_down: the neighbouring doubles; the rounded-to-nearest
//    result of one operation, stepped once, bounds the exact result from that
//    side, also among the subnormals;
//  * up(x): an upper bound of the exact value of a nonnegative bound computed in
//    round to nearest with up to 400 rounding errors of relative size u, plus
//    2^-1000 for results that fell below the normal range;
//  * kLibmUlps: the error the library's exp, log1p and tanh are trusted to stay
//    within (glibc documents at most 1 to 2 ulp for them on x86-64).
// The premises: rounding to nearest (the default), subnormals kept (no
// flush-to-zero, no denormals-are-zero), no fused or reassociated operations
// (the build's -ffp-contract=off -fno-fast-math) and the libm error bound.
// check_premises() tests the first two and samples the third at start-up
// (main) and in the tests; the build flags are the CMake project's.
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>

namespace asnde {

namespace rounding {
constexpr double kU = 0x1p-53;
inline double gamma(double k) { return k * kU / (1 - k * kU); }
inline double up(double x) { return x * (1.0 + 0x1p-40) + 0x1p-1000; }
constexpr int kLibmUlps = 4;

/// The premises that fail in this process, in words; empty when all hold.
/// Rounding mode and subnormals are tested exactly; exp, log1p and tanh at a
/// few hundred points against long-double references (a sample: evidence).
std::string check_premises();
}  // namespace rounding

/// The next double above x: std::nextafter(x, +inf), inline (the library call
/// was an eighth of the verifier's time). NaN and +inf stay; -inf goes to -max;
/// +-0 to the smallest subnormal. IEEE 754 doubles are ordered like their bit
/// patterns read as sign-magnitude integers, so one step of the magnitude away
/// from (x > 0) or towards (x < 0) zero is the neighbour.
inline double next_up(double x) {
  if (!(x < std::numeric_limits<double>::infinity())) return x;
  if (x == 0) return std::numeric_limits<double>::denorm_min();
  std::uint64_t b;
  std::memcpy(&b, &x, sizeof b);
  b = x > 0 ? b + 1 : b - 1;
  std::memcpy(&x, &b, sizeof b);
  return x;
}
/// The next double below x: std::nextafter(x, -inf).
inline double next_down(double x) { return -next_up(-x); }

}  // namespace asnde
