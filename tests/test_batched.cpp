// The batched path returns what the scalar path returns, on random networks of
// every activation, metric kind and size, wherever a point sits in a block.
#include <gtest/gtest.h>

#include <random>

#include "models/batched_residual.hpp"
#include "models/small_eigen.hpp"
#include "tests/random_model.hpp"

namespace asnde {
namespace {

constexpr double kTol = 1e-12;

void expect_rel(double got, double want, double scale, const char* what, int i) {
  EXPECT_LE(std::fabs(got - want), kTol * std::max(std::fabs(want), scale)) << what << " at point " << i;
}

class Batched : public ::testing::TestWithParam<int> {};

TEST_P(Batched, MatchesScalarPath) {
  const auto specs = testing::all_specs();
  testing::RandomModelSpec spec = specs[static_cast<std::size_t>(GetParam())];
  spec.hidden = 9;
  for (std::uint64_t seed : {11u, 12u}) {
    const Model model = testing::random_model(spec, 77 * GetParam() + seed);
    for (bool drop : {false, true}) {
      const ResidualEvaluator scalar(model, EvalOptions{drop, {}});
      const BatchedResidual batched(model, EvalOptions{drop, {}});
      const int d = model.point_dim();
      const int count = 300;  // spans three blocks, the last one partial
      std::mt19937_64 rng(seed);
      std::uniform_real_distribution<double> unif(-2, 2);
      std::vector<double> z(static_cast<std::size_t>(count * d));
      for (double& v : z) v = unif(rng);
      std::vector<PointSummary> out(count);
      batched.evaluate(z.data(), count, out.data());
      for (int i = 0; i < count; ++i) {
        const PointDetail det = scalar.detail(&z[static_cast<std::size_t>(i * d)]);
        const PointSummary ref = scalar.summarize(det);
        const double scale = det.S.cwiseAbs().maxCoeff() + det.T.cwiseAbs().maxCoeff() / ref.metric_eig_min;
        expect_rel(out[i].r, ref.r, scale, "r", i);
        expect_rel(out[i].rate, ref.rate, scale, "rate", i);
        expect_rel(out[i].metric_eig_min, ref.metric_eig_min, ref.metric_eig_max, "eig_min", i);
        expect_rel(out[i].metric_eig_max, ref.metric_eig_max, 0, "eig_max", i);
        // lambda_min(M) is known to about eps ||M|| by any backward-stable solver, so
        // the condition number agrees to about eps cond relative, not better.
        EXPECT_LE(std::fabs(out[i].metric_cond - ref.metric_cond),
                  std::max(kTol, 16 * 2.2e-16 * ref.metric_cond) * ref.metric_cond)
            << "cond at point " << i;
        expect_rel(out[i].b_u, ref.b_u, 0, "b_u", i);
        expect_rel(out[i].b_w, ref.b_w, 0, "b_w", i);
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(EveryKind, Batched, ::testing::Range(0, static_cast<int>(testing::all_specs().size())));

TEST(Batched, PointResultDoesNotDependOnItsBlock) {
  testing::RandomModelSpec spec;
  const Model model = testing::random_model(spec, 3);
  const BatchedResidual batched(model);
  const int d = model.point_dim();
  std::vector<double> z(static_cast<std::size_t>(500 * d));
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> unif(-1, 1);
  for (double& v : z) v = unif(rng);
  std::vector<PointSummary> all(500), one(1), part(77);
  batched.evaluate(z.data(), 500, all.data());
  batched.evaluate(&z[static_cast<std::size_t>(250 * d)], 1, one.data());
  EXPECT_EQ(one[0].r, all[250].r);
  EXPECT_EQ(one[0].rate, all[250].rate);
  batched.evaluate(&z[static_cast<std::size_t>(101 * d)], 77, part.data());
  for (int i = 0; i < 77; ++i) EXPECT_EQ(part[i].r, all[101 + i].r) << i;
}

TEST(SmallEigen, ClosedFormTwoByTwoMatchesSolver) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g;
  for (int t = 0; t < 1000; ++t) {
    Eigen::Matrix2d S;
    S << g(rng), g(rng), 0, g(rng);
    S(1, 0) = S(0, 1);
    if (t % 3 == 0) S *= 1e-8;
    double lo, hi;
    sym_eig_minmax(S, lo, hi);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(S);
    const double scale = S.cwiseAbs().maxCoeff();
    EXPECT_NEAR(lo, es.eigenvalues()[0], 1e-15 * scale);
    EXPECT_NEAR(hi, es.eigenvalues()[1], 1e-15 * scale);
    EXPECT_LE(lo, hi);
  }
}

}  // namespace
}  // namespace asnde
