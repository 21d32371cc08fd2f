// The rounding terms checked at zero tolerance: every kernel's enclosure must
// contain the exact (rational, GMP) result of the operation on its operands'
// real values, with no slack at all. The cases include those where the rounding
// term is the enclosure's only width (a form times a constant, sums with
// cancellation, intervals of points), so that deleting a rounding term makes
// these tests fail (verify/rounding.hpp; issue 21, part 14).
#include <gmpxx.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "verify/affine.hpp"
#include "verify/affine_bounds.hpp"
#include "verify/interval.hpp"
#include "verify/rounding.hpp"

namespace asnde {
namespace {

mpq_class q(double v) { return mpq_class(v); }

// A form with random coefficients over several binades, some symbols unused,
// sometimes a constant, sometimes with a remainder.
Affine random_form(std::mt19937_64& rng, int kind) {
  std::uniform_real_distribution<double> u(-1, 1);
  std::uniform_int_distribution<int> ex(-30, 30);
  Affine x;
  x.c = std::ldexp(u(rng), ex(rng) / 3);
  if (kind == 0) return x;  // a constant
  for (int i = 0; i < kAffineSymbols; ++i)
    if (rng() % 3) x.a[i] = std::ldexp(u(rng), ex(rng) / 2);
  if (kind == 2) x.e = std::ldexp(std::fabs(u(rng)), ex(rng) / 2 - 4);
  return x;
}

// The real value of x at eps with its remainder's part `rem` (in [-1, 1] x e).
mpq_class value(const Affine& x, const std::vector<double>& eps, double rem) {
  mpq_class v = q(x.c) + q(rem) * q(x.e);
  for (int i = 0; i < kAffineSymbols; ++i) v += q(x.a[i]) * q(eps[static_cast<std::size_t>(i)]);
  return v;
}

// |exact - r(eps)| <= r.e, exactly.
::testing::AssertionResult holds(const Affine& r, const std::vector<double>& eps, const mpq_class& exact) {
  const mpq_class centre = value(r, eps, 0);
  mpq_class d = exact - centre;
  if (d < 0) d = -d;
  if (d <= q(r.e)) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "exact value off the form's centre by " << d.get_d() << " > remainder " << r.e;
}

std::vector<double> random_eps(std::mt19937_64& rng, int vertex) {
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<double> e(kAffineSymbols);
  for (double& v : e) v = vertex ? (rng() % 2 ? 1.0 : -1.0) : u(rng);
  return e;
}

TEST(ExactRounding, AffineOperationsContainTheExactResult) {
  std::mt19937_64 rng(2026);
  int cases = 0;
  for (int t = 0; t < 1500; ++t) {
    const Affine x = random_form(rng, t % 3), y = random_form(rng, (t / 3) % 3);
    const double s = std::ldexp(std::uniform_real_distribution<double>(0.5, 1)(rng), static_cast<int>(rng() % 9) - 4) *
                     (rng() % 2 ? 1 : -1);
    const Affine sum = x + y, diff = x - y, prod = x * y, sq = sqr(x), sc = scaled(x, s), dv = divided(x, s);
    for (int k = 0; k < 4; ++k) {
      const std::vector<double> eps = random_eps(rng, k == 0);
      for (double rx : {-1.0, 1.0, 0.3})
        for (double ry : {-1.0, 1.0}) {
          const mpq_class X = value(x, eps, rx), Y = value(y, eps, ry);
          ASSERT_TRUE(holds(sum, eps, X + Y)) << "x + y, case " << t;
          ASSERT_TRUE(holds(diff, eps, X - Y)) << "x - y, case " << t;
          ASSERT_TRUE(holds(prod, eps, X * Y)) << "x * y, case " << t;
          ASSERT_TRUE(holds(sq, eps, X * X)) << "sqr(x), case " << t;
          ASSERT_TRUE(holds(sc, eps, X * q(s))) << "x * s, case " << t;
          ASSERT_TRUE(holds(dv, eps, X / q(s))) << "x / s, case " << t;
          ++cases;
        }
    }
  }
  EXPECT_GT(cases, 25000);
}

// Interval arithmetic on points and on intervals: the exact result of the
// endpoints' operation lies inside, without tolerance.
TEST(ExactRounding, IntervalOperationsContainTheExactResult) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int t = 0; t < 20000; ++t) {
    const double a = std::ldexp(u(rng), static_cast<int>(rng() % 40) - 20);
    const double b = std::ldexp(u(rng), static_cast<int>(rng() % 40) - 20);
    const double w = t % 2 ? 0.0 : std::fabs(std::ldexp(u(rng), -10)) * std::fabs(a);
    const Interval A(a - w, a + w), B(b);
    const mpq_class qa(a), qb(b);
    auto in = [](const Interval& r, const mpq_class& v) { return q(r.lo()) <= v && v <= q(r.hi()); };
    ASSERT_TRUE(in(A + B, qa + qb)) << a << " + " << b;
    ASSERT_TRUE(in(A - B, qa - qb)) << a << " - " << b;
    ASSERT_TRUE(in(A * B, qa * qb)) << a << " * " << b;
    if (b != 0) {
      ASSERT_TRUE(in(A / B, qa / qb)) << a << " / " << b;
    }
    ASSERT_TRUE(in(sqr(A), qa * qa)) << "sqr " << a;
  }
}

// The directed steps: next_up(x) is the least double above x, among the
// subnormals too.
TEST(ExactRounding, NextUpIsTheNeighbour) {
  for (double x : {0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1.0, -1.0, 1e308, -1e308}) {
    EXPECT_EQ(next_up(x), std::nextafter(x, INFINITY)) << x;
    EXPECT_EQ(next_down(x), std::nextafter(x, -INFINITY)) << x;
  }
  EXPECT_EQ(rounding::gamma(2), 2 * rounding::kU / (1 - 2 * rounding::kU));
}

// The premises hold in the test process (round to nearest, subnormals kept,
// the libm's error within its bound).
// The exact share of [0, 1]^d below the plane a . y <= b (a_k > 0), in rationals.
mpq_class exact_halfspace(const std::vector<double>& a, double b) {
  const std::size_t d = a.size();
  mpq_class sum = 0, denom = 1;
  for (std::size_t k = 0; k < d; ++k) denom *= mpq_class(static_cast<double>(k + 1)) * mpq_class(a[k]);
  for (std::size_t mask = 0; mask < (std::size_t{1} << d); ++mask) {
    mpq_class t = b;
    int bits = 0;
    for (std::size_t k = 0; k < d; ++k)
      if ((mask >> k) & 1) t -= mpq_class(a[k]), ++bits;
    if (t <= 0) continue;
    mpq_class p = 1;
    for (std::size_t k = 0; k < d; ++k) p *= t;
    sum += bits % 2 ? -p : p;
  }
  const mpq_class v = sum / denom;
  return v < 0 ? mpq_class(0) : v > 1 ? mpq_class(1) : v;
}

TEST(ExactRounding, HalfspaceFractionNeverExceedsTheExactShare) {
  // The cuts' shares count as certified volume: in every dimension up to 14,
  // halfspace_fraction is at most the exact share (and close to it while few
  // coefficients are dropped). The inclusion-exclusion formula in doubles, with
  // a relative 1e-9 taken off, exceeded the exact share by up to 1.7e-5 for
  // coefficients a thousand times apart (the two cases below, d = 8 and 10: a
  // PMSM joint cut has 8).
  const std::vector<std::pair<std::vector<double>, double>> spread = {
      {{0.6247110201504287, 0.003277518187022298, 0.0014755273915980542, 0.10331673010900597, 0.7698563522434054,
        0.0064856108621144295, 0.0016441137703816662, 0.003130953878888639},
       0.6103278565523459},
      {{0.0012764678069991087, 0.8254746713606141, 0.1725679161676527, 0.003890967915330951, 0.003940185834341258,
        0.037254298649556254, 0.10744438844570814, 0.018125490830372352, 0.0024914378700460036,
        0.020471883855404185},
       0.986655426156288}};
  for (const auto& [a, b] : spread) {
    const mpq_class exact = exact_halfspace(a, b);
    EXPECT_TRUE(mpq_class(halfspace_fraction(a, b)) <= exact) << a.size();
    EXPECT_GT(halfspace_fraction(a, b), exact.get_d() - 0.05) << a.size();  // the cancellation, bounded
  }
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> w(0.05, 1);
  for (std::size_t d = 1; d <= 14; ++d) {
    for (int t = 0; t < (d <= 10 ? 12 : 3); ++t) {
      std::vector<double> a(d);
      double total = 0;
      for (double& v : a) v = w(rng), total += v;
      const double b = total * (0.2 + 0.6 * w(rng));
      const mpq_class exact = exact_halfspace(a, b);
      const double f = halfspace_fraction(a, b);
      EXPECT_TRUE(mpq_class(f) <= exact) << "d " << d << " t " << t << ": " << f << " > " << exact.get_d();
      if (d <= 8) {
        EXPECT_GT(f, exact.get_d() - 1e-9) << "d " << d;
      }
    }
  }
}

TEST(ExactRounding, PremisesHold) { EXPECT_EQ(rounding::check_premises(), ""); }

}  // namespace
}  // namespace asnde
