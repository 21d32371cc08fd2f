#include "verify/rounding.hpp"

#include <cfenv>
#include <cmath>
#include <sstream>

namespace asnde::rounding {

namespace {

// |got - ref| in units of the last place of the double nearest ref.
double ulps(double got, long double ref) {
  const double r = static_cast<double>(ref);
  const double ulp = next_up(std::fabs(r)) - std::fabs(r);
  return static_cast<double>(std::fabs(static_cast<long double>(got) - ref) / ulp);
}

}  // namespace

std::string check_premises() {
  std::ostringstream problems;
  if (std::fegetround() != FE_TONEAREST) problems << "the rounding mode is not round-to-nearest; ";
  // Subnormals: half the smallest normal number is not flushed to zero, and a
  // subnormal operand is not read as zero.
  volatile double smallest_normal = std::numeric_limits<double>::min();
  volatile double half = smallest_normal / 2;
  volatile double sub = std::numeric_limits<double>::denorm_min();
  volatile double twice = sub * 2;
  if (!(half > 0 && half * 2 == smallest_normal)) problems << "subnormal results are flushed to zero (FTZ); ";
  if (!(twice > sub && sub + sub == twice)) problems << "subnormal operands are read as zero (DAZ); ";
  // The library's exp, log1p, tanh within kLibmUlps (with one ulp to spare for
  // the long-double reference) at 201 points each over the ranges the networks
  // use.
  double worst[3] = {0, 0, 0};
  for (int i = 0; i <= 200; ++i) {
    const double t = -1 + i / 100.0;  // [-1, 1]
    const double xe = 700 * t * t * t, xl = std::ldexp(1.0, static_cast<int>(60 * t)) - 0.5, xt = 20 * t * t * t;
    worst[0] = std::fmax(worst[0], ulps(std::exp(xe), std::exp(static_cast<long double>(xe))));
    worst[1] = std::fmax(worst[1], ulps(std::log1p(xl), std::log1p(static_cast<long double>(xl))));
    if (xt != 0) worst[2] = std::fmax(worst[2], ulps(std::tanh(xt), std::tanh(static_cast<long double>(xt))));
  }
  const char* names[3] = {"exp", "log1p", "tanh"};
  for (int k = 0; k < 3; ++k)
    if (!(worst[k] <= kLibmUlps - 1))
      problems << "the library's " << names[k] << " errs by " << worst[k] << " ulp, beyond the " << kLibmUlps - 1
               << " the bounds allow; ";
  std::string s = problems.str();
  if (!s.empty()) s.resize(s.size() - 2);
  return s;
}

}  // namespace asnde::rounding
