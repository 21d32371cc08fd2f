// Point sets, statistics and the sampler: known values, set properties, and
// identical results for any thread count.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "models/error.hpp"
#include "sampling/point_set.hpp"
#include "sampling/quantile_sketch.hpp"
#include "sampling/sample_audit.hpp"
#include "sampling/sampler.hpp"
#include "sampling/sobol.hpp"
#include "sampling/statistics.hpp"
#include "tests/random_model.hpp"

namespace asnde {
namespace {

Box unit_box(int d) { return Box{Eigen::VectorXd::Zero(d), Eigen::VectorXd::Ones(d)}; }

TEST(Sobol, UnscrambledMatchesJoeKuoReferencePoints) {
  // scipy.stats.qmc.Sobol(6, scramble=False).random(16) (Joe-Kuo 6.21201 numbers).
  const double expected[16][6] = {
      {0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
      {0.5, 0.5, 0.5, 0.5, 0.5, 0.5},
      {0.75, 0.25, 0.25, 0.25, 0.75, 0.75},
      {0.25, 0.75, 0.75, 0.75, 0.25, 0.25},
      {0.375, 0.375, 0.625, 0.875, 0.375, 0.125},
      {0.875, 0.875, 0.125, 0.375, 0.875, 0.625},
      {0.625, 0.125, 0.875, 0.625, 0.625, 0.875},
      {0.125, 0.625, 0.375, 0.125, 0.125, 0.375},
      {0.1875, 0.3125, 0.9375, 0.4375, 0.5625, 0.3125},
      {0.6875, 0.8125, 0.4375, 0.9375, 0.0625, 0.8125},
      {0.9375, 0.0625, 0.6875, 0.1875, 0.3125, 0.5625},
      {0.4375, 0.5625, 0.1875, 0.6875, 0.8125, 0.0625},
      {0.3125, 0.1875, 0.3125, 0.5625, 0.9375, 0.4375},
      {0.8125, 0.6875, 0.8125, 0.0625, 0.4375, 0.9375},
      {0.5625, 0.4375, 0.0625, 0.8125, 0.1875, 0.6875},
      {0.0625, 0.9375, 0.5625, 0.3125, 0.6875, 0.1875},
  };
  const Sobol s(6, false, 0);
  double p[6];
  for (int i = 0; i < 16; ++i) {
    s.point(static_cast<std::uint64_t>(i), p);
    for (int j = 0; j < 6; ++j) EXPECT_EQ(p[j], expected[i][j]) << i << "," << j;
  }
}

TEST(Sobol, ScrambledPointsStayStratifiedInEveryCoordinate) {
  // A scrambled Sobol net of 2^k points has exactly one point in each interval
  // [j / 2^k, (j + 1) / 2^k) of every one-dimensional projection.
  const int d = 12, k = 10, N = 1 << k;
  for (std::uint64_t seed : {1u, 2u, 12345u}) {
    const Sobol s(d, true, seed);
    std::vector<std::vector<int>> hits(d, std::vector<int>(N, 0));
    std::vector<double> p(d);
    for (int i = 0; i < N; ++i) {
      s.point(static_cast<std::uint64_t>(i), p.data());
      for (int j = 0; j < d; ++j) {
        ASSERT_GE(p[j], 0.0);
        ASSERT_LT(p[j], 1.0);
        ++hits[j][static_cast<int>(p[j] * N)];
      }
    }
    for (int j = 0; j < d; ++j) EXPECT_EQ(*std::max_element(hits[j].begin(), hits[j].end()), 1) << "dim " << j;
  }
  // Different seeds give different points; the same seed the same.
  double a[3], b[3], c[3];
  Sobol(3, true, 1).point(5, a);
  Sobol(3, true, 1).point(5, b);
  Sobol(3, true, 2).point(5, c);
  EXPECT_EQ(a[0], b[0]);
  EXPECT_NE(a[0], c[0]);
}

TEST(PointSets, GridHitsEndpointsAndCountsPoints) {
  Box box{Eigen::Vector3d(-1, 0, 2), Eigen::Vector3d(1, 4, 2)};
  const GridPoints g(box, 5);
  ASSERT_EQ(g.size(), 125u);
  std::vector<double> z(125 * 3);
  g.fill(0, 125, z.data());
  EXPECT_EQ(z[0], -1);
  EXPECT_EQ(z[1], 0);
  EXPECT_EQ(z[124 * 3 + 0], 1);
  EXPECT_EQ(z[124 * 3 + 1], 4);
  EXPECT_EQ(z[1 * 3 + 2], 2);  // zero-width axis
  EXPECT_EQ(z[1 * 3 + 1], 0);  // the last axis varies fastest
  EXPECT_EQ(z[5 * 3 + 1], 1);
  EXPECT_THROW(GridPoints(box, 0), InputError);
}

TEST(PointSets, ShellPointsLieInTheShell) {
  Box box{Eigen::Vector3d(-1, 0, 2), Eigen::Vector3d(1, 4, 3)};
  for (double delta : {0.05, 0.3}) {
    const ShellPoints s(box, 5000, delta, 9);
    std::vector<double> z(5000 * 3);
    s.fill(0, 5000, z.data());
    double dmax = 0;
    for (int i = 0; i < 5000; ++i) {
      const double d = ShellPoints::normalized_distance(box, &z[3 * i]);
      EXPECT_GT(d, 0);
      EXPECT_LE(d, delta);
      dmax = std::max(dmax, d);
    }
    EXPECT_GT(dmax, 0.9 * delta);  // the whole thickness is reached
  }
  EXPECT_THROW(ShellPoints(box, 10, 0.0, 1), InputError);
}

TEST(PointSets, HullPointsAreConvexCombinations) {
  Eigen::MatrixXd obs(4, 2);
  obs << 0, 0, 1, 0, 0, 1, 1, 1;
  Box udot{Eigen::VectorXd::Constant(1, -2), Eigen::VectorXd::Constant(1, 2)};
  const HullPoints h(obs, false, udot, 2000, 3, "obs");
  ASSERT_EQ(h.dim(), 3);
  std::vector<double> z(2000 * 3);
  h.fill(0, 2000, z.data());
  for (int i = 0; i < 2000; ++i) {
    EXPECT_GE(z[3 * i], 0);
    EXPECT_LE(z[3 * i], 1);
    EXPECT_GE(z[3 * i + 1], 0);
    EXPECT_LE(z[3 * i + 1], 1);
    EXPECT_GE(z[3 * i + 2], -2);
    EXPECT_LE(z[3 * i + 2], 2);
  }
}

TEST(PointSets, AnyBlockGivesTheSamePoints) {
  const Box box = unit_box(4);
  const UniformPoints u(box, 1000, 5);
  std::vector<double> all(1000 * 4), part(100 * 4);
  u.fill(0, 1000, all.data());
  u.fill(300, 100, part.data());
  for (int i = 0; i < 400; ++i) EXPECT_EQ(all[300 * 4 + i], part[i]);
}

TEST(Statistics, QuantilesAreType7) {
  std::vector<double> x = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  EXPECT_DOUBLE_EQ(quantile_sorted(x, 0.5), 5.5);
  EXPECT_DOUBLE_EQ(quantile_sorted(x, 0.9), 9.1);
  EXPECT_DOUBLE_EQ(quantile_sorted(x, 0.95), 9.55);
  EXPECT_DOUBLE_EQ(quantile_sorted(x, 0.99), 9.91);
  EXPECT_DOUBLE_EQ(quantile_sorted(x, 0.0), 1);
  EXPECT_DOUBLE_EQ(quantile_sorted(x, 1.0), 10);
  EXPECT_DOUBLE_EQ(quantile_sorted({4.0}, 0.3), 4.0);
}

TEST(Statistics, WilsonIntervalHandValues) {
  // Hand-computed from the formula; 4-digit values as in Newcombe (1998), Table I.
  auto [lo0, hi0] = wilson_interval(0, 10);
  EXPECT_EQ(lo0, 0.0);
  EXPECT_NEAR(hi0, 0.2775327998628892, 1e-15);  // 0.2775
  auto [lo5, hi5] = wilson_interval(5, 10);
  EXPECT_NEAR(lo5, 0.236593090512564, 1e-15);   // 0.2366
  EXPECT_NEAR(hi5, 0.7634069094874361, 1e-15);  // 0.7634
  auto [lo1, hi1] = wilson_interval(1, 20);
  EXPECT_NEAR(lo1, 0.008881448800795402, 1e-15);
  EXPECT_NEAR(hi1, 0.23613119344674205, 1e-15);
  auto [loN, hiN] = wilson_interval(20, 20);
  EXPECT_NEAR(loN, 0.8388748419471806, 1e-15);
  EXPECT_EQ(hiN, 1.0);
}

void expect_same(const RegionStats& a, const RegionStats& b) {
  EXPECT_EQ(a.count, b.count);
  EXPECT_EQ(a.r_max, b.r_max);
  EXPECT_EQ(a.r_argmax, b.r_argmax);
  EXPECT_NEAR(a.r_mean, b.r_mean, 1e-14 * std::fabs(b.r_mean));
  EXPECT_EQ(a.r_p50, b.r_p50);
  EXPECT_EQ(a.r_p99, b.r_p99);
  EXPECT_EQ(a.violations, b.violations);
  EXPECT_EQ(a.metric_eig_min, b.metric_eig_min);
  EXPECT_EQ(a.metric_cond_p95, b.metric_cond_p95);
  EXPECT_EQ(a.b_u_max, b.b_u_max);
  EXPECT_EQ(a.b_w_max, b.b_w_max);
  EXPECT_EQ(a.rate_min, b.rate_min);
}

TEST(Sampler, SameNumbersForOneAndTwoThreads) {
  testing::RandomModelSpec spec;
  const Model model = testing::random_model(spec, 31);
  SampleAuditConfig c;
  c.count = 5000;
  c.shell_delta = 0.05;
  c.seed = 17;
  c.threads = 1;
  const SampleAudit one = run_sample_audit(model, c);
  c.threads = 2;
  const SampleAudit two = run_sample_audit(model, c);
  ASSERT_EQ(one.regions.size(), 2u);
  for (std::size_t i = 0; i < one.regions.size(); ++i) {
    expect_same(one.regions[i], two.regions[i]);
    EXPECT_EQ(one.regions[i].r_mean, two.regions[i].r_mean);  // bitwise, not only close
  }
  // Nor does the chunking, but for the rounding of the mean.
  const ResidualEvaluator eval(model);
  const SobolPoints pts(model.domain.joint(), 5000, true, 17);
  SampleOptions small;
  small.chunk = 300;
  small.block = 7;
  small.threads = 2;
  expect_same(sample_region(eval, pts, "interior", 17, small), one.regions[0]);
}

TEST(Sampler, StatisticsMatchABruteForcePass) {
  testing::RandomModelSpec spec;
  spec.metric = MetricKind::kNetworkFull;
  const Model model = testing::random_model(spec, 5);
  const ResidualEvaluator eval(model);
  const UniformPoints pts(model.domain.joint(), 2001, 3);
  const RegionStats st = sample_region(eval, pts, "interior", 3);
  std::vector<double> z(2001 * 4), r;
  pts.fill(0, 2001, z.data());
  std::vector<PointSummary> all(2001);
  eval.summarize_block(z.data(), 2001, all.data());
  std::size_t k = 0;
  double rmax = -1e300;
  for (int i = 0; i < 2001; ++i) {
    const PointSummary& s = all[static_cast<std::size_t>(i)];
    r.push_back(s.r);
    k += s.r > 0;
    rmax = std::max(rmax, s.r);
  }
  std::sort(r.begin(), r.end());
  EXPECT_EQ(st.violations, k);
  EXPECT_EQ(st.r_max, rmax);
  EXPECT_EQ(st.r_p50, r[1000]);  // h = 2000 * 0.5 is an integer rank
  EXPECT_DOUBLE_EQ(st.violation_rate, double(k) / 2001);
  PointSummary at;
  eval.summarize_block(st.r_argmax.data(), 1, &at);
  EXPECT_EQ(at.r, st.r_max);
}

}  // namespace
}  // namespace asnde

namespace asnde {
namespace {

TEST(Sobol, IncrementalPointsEqualDirectPoints) {
  const Sobol s(5, true, 3);
  std::vector<double> a(1000 * 5), b(5);
  s.points(77, 1000, a.data());
  for (int i = 0; i < 1000; i += 37) {
    s.point(77 + static_cast<std::uint64_t>(i), b.data());
    for (int j = 0; j < 5; ++j) EXPECT_EQ(a[static_cast<std::size_t>(5 * i + j)], b[static_cast<std::size_t>(j)]);
  }
}

TEST(QuantileSketch, ExactModeIsType7) {
  QuantileSketch q;
  for (int i = 10; i >= 1; --i) q.add(i);
  EXPECT_TRUE(q.exact());
  EXPECT_DOUBLE_EQ(q.quantile(0.9), 9.1);
  EXPECT_DOUBLE_EQ(q.quantile(0.5), 5.5);
  EXPECT_DOUBLE_EQ(q.quantile(0.99), 9.91);
  EXPECT_EQ(q.rank_error_bound(), 0);
}

TEST(QuantileSketch, SketchModeStaysWithinItsStatedRankError) {
  // A small exact capacity and compactor force many compactions.
  QuantileSketch q(1000, 256);
  const int N = 200000;
  std::vector<double> v(N);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(0, 1);
  for (double& x : v) x = u(rng);
  for (double x : v) q.add(x);
  EXPECT_FALSE(q.exact());
  std::vector<double> sorted = v;
  std::sort(sorted.begin(), sorted.end());
  const double bound = q.rank_error_bound();
  EXPECT_GT(bound, 0);
  EXPECT_LT(bound, 0.05 * N);  // the stated bound is informative, not vacuous
  for (double p : {0.01, 0.5, 0.9, 0.95, 0.99}) {
    const double est = q.quantile(p);
    const auto rank = static_cast<double>(std::lower_bound(sorted.begin(), sorted.end(), est) - sorted.begin());
    EXPECT_LE(std::fabs(rank - p * (N - 1)), bound) << "p = " << p;
  }
}

}  // namespace
}  // namespace asnde
