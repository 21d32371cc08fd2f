// Interval arithmetic: every enclosure contains the values it encloses, with the
// "true" value computed in long double (64-bit mantissa) at sampled points.
#include <gtest/gtest.h>

#include <random>

#include "verify/interval.hpp"

namespace asnde {
namespace {

Interval random_interval(std::mt19937_64& rng, double scale) {
  std::normal_distribution<double> g(0, scale);
  return Interval::hull(g(rng), g(rng));
}

double sample_in(const Interval& x, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  return x.lo() + u(rng) * (x.hi() - x.lo());
}

template <class IF, class RF>
void check_unary(IF interval_f, RF real_f, double scale, const char* name) {
  std::mt19937_64 rng(11);
  for (int t = 0; t < 4000; ++t) {
    const Interval X = random_interval(rng, scale);
    const Interval Y = interval_f(X);
    for (int s = 0; s < 8; ++s) {
      const double x = s == 0 ? X.lo() : s == 1 ? X.hi() : sample_in(X, rng);
      const long double y = real_f(static_cast<long double>(x));
      ASSERT_LE(static_cast<long double>(Y.lo()), y) << name << " at " << x;
      ASSERT_GE(static_cast<long double>(Y.hi()), y) << name << " at " << x;
    }
  }
}

TEST(Interval, ArithmeticContainsTheRealResults) {
  std::mt19937_64 rng(3);
  for (int t = 0; t < 20000; ++t) {
    const Interval A = random_interval(rng, 3), B = random_interval(rng, 3);
    const double a = sample_in(A, rng), b = sample_in(B, rng);
    const long double la = a, lb = b;
    EXPECT_TRUE((A + B).lo() <= la + lb && la + lb <= (A + B).hi());
    EXPECT_TRUE((A - B).lo() <= la - lb && la - lb <= (A - B).hi());
    EXPECT_TRUE((A * B).lo() <= la * lb && la * lb <= (A * B).hi());
    if (!(B.lo() <= 0 && B.hi() >= 0)) {
      EXPECT_TRUE((A / B).lo() <= la / lb && la / lb <= (A / B).hi());
    }
    EXPECT_TRUE(sqr(A).lo() <= la * la && la * la <= sqr(A).hi());
  }
}

TEST(Interval, RoundingIsOutward) {
  // 0.1 + 0.2 is not 0.3 in doubles; the enclosure holds the real sum of the doubles.
  const Interval s = Interval(0.1) + Interval(0.2);
  const long double real = static_cast<long double>(0.1) + static_cast<long double>(0.2);
  EXPECT_LT(static_cast<long double>(s.lo()), real);
  EXPECT_GT(static_cast<long double>(s.hi()), real);
  // Division by an interval holding 0 is unbounded, never wrong.
  const Interval q = Interval(1.0) / Interval(-1.0, 2.0);
  EXPECT_TRUE(std::isinf(q.lo()) && std::isinf(q.hi()));
}

TEST(Interval, ActivationsContainTheRealValues) {
  check_unary([](const Interval& x) { return tanh(x); }, [](long double x) { return std::tanh(x); }, 3, "tanh");
  check_unary([](const Interval& x) { return exp(x); }, [](long double x) { return std::exp(x); }, 5, "exp");
  check_unary([](const Interval& x) { return sigmoid(x); },
              [](long double x) { return 1.0L / (1.0L + std::exp(-x)); }, 6, "sigmoid");
  check_unary([](const Interval& x) { return softplus(x); },
              [](long double x) { return std::log1p(std::exp(x)); }, 6, "softplus");
  check_unary([](const Interval& x) { return tanh_derivative(x); },
              [](long double x) { const long double t = std::tanh(x); return 1.0L - t * t; }, 3, "tanh'");
  check_unary([](const Interval& x) { return sigmoid_derivative(x); },
              [](long double x) { const long double s = 1.0L / (1.0L + std::exp(-x)); return s * (1.0L - s); }, 6,
              "sigmoid'");
}

TEST(Interval, DerivativeBoundsAreTightAtZero) {
  const Interval d = tanh_derivative(Interval(-0.1, 0.2));
  EXPECT_GE(d.hi(), 1.0);
  EXPECT_LT(d.hi(), 1.0 + 1e-12);
  EXPECT_NEAR(d.lo(), 1 - std::tanh(0.2) * std::tanh(0.2), 1e-12);
}

TEST(Interval, NextUpAndDownAreNextafter) {
  const double inf = std::numeric_limits<double>::infinity();
  const double special[] = {0.0, -0.0, 1.0, -1.0, std::numeric_limits<double>::denorm_min(),
                            -std::numeric_limits<double>::denorm_min(), std::numeric_limits<double>::min(),
                            -std::numeric_limits<double>::min(), std::numeric_limits<double>::max(),
                            -std::numeric_limits<double>::max(), inf, -inf, 0x1.fffffffffffffp-1, 1e-310, -1e-310};
  for (double x : special) {
    EXPECT_EQ(next_up(x), std::nextafter(x, inf)) << x;
    EXPECT_EQ(next_down(x), std::nextafter(x, -inf)) << x;
  }
  EXPECT_TRUE(std::isnan(next_up(std::nan(""))));
  std::mt19937_64 rng(5);
  std::uniform_int_distribution<int> e(-1074, 1023);
  std::uniform_real_distribution<double> m(-2, 2);
  for (int i = 0; i < 100000; ++i) {
    const double x = std::ldexp(m(rng), e(rng));
    ASSERT_EQ(next_up(x), std::nextafter(x, inf)) << x;
    ASSERT_EQ(next_down(x), std::nextafter(x, -inf)) << x;
  }
}

}  // namespace
}  // namespace asnde
