// The worst-case search: exact gradients (finite differences and Ipopt's own
// derivative checker), closed-form linear cases, a known interior maximum, and
// never being beaten by a dense grid.
#include <gtest/gtest.h>

#include <random>

#include "models/batched_residual.hpp"
#include "sampling/point_set.hpp"
#include "tests/random_model.hpp"
#include "verify/contraction_objective.hpp"
#include "verify/worst_case.hpp"

namespace asnde {
namespace {

constexpr double kStep = 1e-6;
constexpr double kNumericalTolerance = 1e-6;

Eigen::VectorXd random_point(const Box& box, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  Eigen::VectorXd z(box.size());
  for (Eigen::Index k = 0; k < z.size(); ++k) z[k] = box.lo[k] + u(rng) * (box.hi[k] - box.lo[k]);
  return z;
}

class SearchGradient : public ::testing::TestWithParam<int> {};

TEST_P(SearchGradient, MatchesFiniteDifferences) {
  const auto spec = testing::all_specs()[static_cast<std::size_t>(GetParam())];
  const Model model = testing::random_model(spec, 500 + GetParam());
  const ContractionObjective obj(model);
  std::mt19937_64 rng(GetParam());
  const Box box = model.domain.joint();
  for (int trial = 0; trial < 3; ++trial) {
    Eigen::VectorXd z = random_point(box, rng), v = Eigen::VectorXd::Random(model.n).normalized();
    Eigen::VectorXd gz(z.size()), gv(model.n);
    obj.value_and_gradient(z.data(), v.data(), gz.data(), gv.data());
    for (Eigen::Index k = 0; k < z.size(); ++k) {
      Eigen::VectorXd zp = z, zm = z;
      zp[k] += kStep;
      zm[k] -= kStep;
      const double fd = (obj.value(zp.data(), v.data()) - obj.value(zm.data(), v.data())) / (2 * kStep);
      EXPECT_NEAR(gz[k], fd, kNumericalTolerance * std::max(1.0, std::fabs(fd))) << "dz_" << k;
    }
    for (int k = 0; k < model.n; ++k) {
      Eigen::VectorXd vp = v, vm = v;
      vp[k] += kStep;
      vm[k] -= kStep;
      const double fd = (obj.value(z.data(), vp.data()) - obj.value(z.data(), vm.data())) / (2 * kStep);
      EXPECT_NEAR(gv[k], fd, kNumericalTolerance * std::max(1.0, std::fabs(fd))) << "dv_" << k;
    }
  }
}

TEST_P(SearchGradient, IpoptDerivativeCheckerFindsNoErrors) {
  const auto spec = testing::all_specs()[static_cast<std::size_t>(GetParam())];
  const Model model = testing::random_model(spec, 900 + GetParam());
  std::mt19937_64 rng(7 + GetParam());
  const Box box = model.domain.joint();
  // Inside the box, away from the bounds (the checker perturbs each variable).
  Eigen::VectorXd z = box.center() + 0.5 * (random_point(box, rng) - box.center());
  const Eigen::VectorXd v = Eigen::VectorXd::Random(model.n).normalized();
  const std::string out = ipopt_derivative_check(model, box, z, v);
  EXPECT_NE(out.find("No errors detected by derivative checker."), std::string::npos) << out.substr(0, 4000);
}

INSTANTIATE_TEST_SUITE_P(EveryKind, SearchGradient,
                         ::testing::Range(0, static_cast<int>(testing::all_specs().size())));

SearchConfig small_config() {
  SearchConfig c;
  c.seed_points = 2048;
  c.top_starts = 6;
  c.random_starts = 2;
  c.threads = 1;
  return c;
}

TEST(Search, LinearSystemGivesTheClosedFormAndSurvivesAFlatObjective) {
  testing::RandomModelSpec spec;
  spec.metric = MetricKind::kConstant;
  Model model = testing::random_model(spec, 3);
  model.f.net.layers.clear();  // the prior alone: S is the same everywhere
  model.f.A0 << -1, 2, 0, -3;
  model.metric.constant << 0.5, 0.25, 0.25, 1.0 / 3.0;  // A^T P + P A = -I
  model.lambda = 0.4;
  const Eigen::Matrix2d S = -Eigen::Matrix2d::Identity() + 0.8 * model.metric.constant;
  const double expected = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(S).eigenvalues()[1];
  const SearchResult res = worst_case_search(model, small_config());
  EXPECT_NEAR(res.r_max, expected, 1e-12);
  for (const StartResult& s : res.starts) EXPECT_NEAR(s.r, expected, 1e-12) << s.status;
}

// The model of testing::known_maximum_model: the maximum exactly at x1 = p.
TEST(Search, FindsAKnownInteriorMaximum) {
  const double a = 0.8, w = 2.5, p = 0.3137;
  const Model model = testing::known_maximum_model(a, w, p);
  const SearchResult res = worst_case_search(model, small_config());
  EXPECT_NEAR(res.r_max, 2 * (-1 + a * w) + 2 * 0.1, 1e-12);
  EXPECT_NEAR(res.argmax[0], p, 1e-8);
  EXPECT_FALSE(res.on_boundary && res.active_bounds.front().rfind("x1", 0) == 0);
}

double dense_grid_max(const Model& model, long per_axis) {
  const GridPoints grid(model.domain.joint(), per_axis);
  const BatchedResidual br(model, {}, false);
  const std::size_t N = grid.size(), d = static_cast<std::size_t>(model.point_dim());
  std::vector<double> z(N * d);
  grid.fill(0, N, z.data());
  std::vector<PointSummary> s(N);
  br.evaluate(z.data(), N, s.data());
  double best = -1e300;
  for (const PointSummary& p : s) best = std::max(best, p.r);
  return best;
}

TEST(Search, NeverBeatenByADenseGrid) {
  for (int t = 0; t < 6; ++t) {
    testing::RandomModelSpec spec = testing::all_specs()[static_cast<std::size_t>(7 * t + 3)];
    spec.n = 2;
    spec.m = 1;
    const Model model = testing::random_model(spec, 40 + t);
    const double grid = dense_grid_max(model, 18);  // 18^4 = 104976 points
    const SearchResult res = worst_case_search(model, small_config());
    EXPECT_GE(res.r_max, grid - 1e-9) << "model " << t;
  }
}

TEST(Search, NeverBeatenByADenseGridOnTrainedCheckpoints) {
  for (const char* name : {"duffing-asnde-adaptive", "duffing-input-node", "pmsm-asnde-adaptive"}) {
    const Model model = load_checkpoint(std::string(ASNDE_EXAMPLES_DIR) + "/trained/" + name + ".json");
    // At least 10^5 grid points: 18^4 for Duffing (d = 4), 5^8 for the PMSM (d = 8).
    const long per_axis = model.point_dim() == 4 ? 18 : 5;
    const double grid = dense_grid_max(model, per_axis);
    SearchConfig c = small_config();
    c.threads = 2;
    const SearchResult res = worst_case_search(model, c);
    EXPECT_GE(res.r_max, grid - 1e-9) << name;
  }
}

TEST(Search, SameResultForOneAndTwoWorkers) {
  testing::RandomModelSpec spec;
  const Model model = testing::random_model(spec, 8);
  SearchConfig c = small_config();
  const SearchResult one = worst_case_search(model, c);
  c.threads = 2;
  const SearchResult two = worst_case_search(model, c);
  EXPECT_EQ(one.r_max, two.r_max);
  EXPECT_EQ(one.argmax, two.argmax);
  ASSERT_EQ(one.starts.size(), two.starts.size());
  for (std::size_t i = 0; i < one.starts.size(); ++i) {
    EXPECT_EQ(one.starts[i].r, two.starts[i].r);
    EXPECT_EQ(one.starts[i].iterations, two.starts[i].iterations);
  }
}

TEST(Search, NloptMethodsReachTheIpoptOptimumOnTheDemoShape) {
  testing::RandomModelSpec spec;
  const Model model = testing::random_model(spec, 21);
  SearchConfig c = small_config();
  const double ipopt = worst_case_search(model, c).r_max;
  for (auto m : {SearchConfig::Method::kDirect, SearchConfig::Method::kMlsl}) {
    c.method = m;
    c.nlopt_max_evals = 5000;
    const SearchResult r = worst_case_search(model, c);
    EXPECT_GE(r.r_max, r.seed_r_max - 1e-12);
    EXPECT_NEAR(r.r_max, ipopt, 1e-6 * (1 + std::fabs(ipopt))) << SearchConfig::method_name(m);
  }
}

}  // namespace
}  // namespace asnde
