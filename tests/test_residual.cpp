// The point evaluation: closed-form linear cases, and forward-mode derivatives
// against central finite differences on random networks of every kind.
#include <gtest/gtest.h>

#include <cmath>

#include "models/residual.hpp"
#include "tests/random_model.hpp"

namespace asnde {
namespace {

constexpr double kStep = 1e-6;                 // central-difference step
constexpr double kNumericalTolerance = 2e-6;   // relative, falling back to absolute near zero

void expect_close(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, double tol, const std::string& what) {
  ASSERT_EQ(a.rows(), b.rows()) << what;
  ASSERT_EQ(a.cols(), b.cols()) << what;
  for (Eigen::Index i = 0; i < a.rows(); ++i)
    for (Eigen::Index j = 0; j < a.cols(); ++j)
      EXPECT_NEAR(a(i, j), b(i, j), tol * std::max(1.0, std::fabs(b(i, j)))) << what << "(" << i << "," << j << ")";
}

// Closed form of the eigenvalues of a symmetric 2 x 2 matrix.
double lambda_max_2x2(const Eigen::Matrix2d& S) {
  const double m = (S(0, 0) + S(1, 1)) / 2, d = (S(0, 0) - S(1, 1)) / 2;
  return m + std::sqrt(d * d + S(0, 1) * S(0, 1));
}

// Dynamic-size vectors from a list (GCC 12 warns falsely on fixed-size Eigen
// temporaries converted under AVX-512, so the tests avoid them).
Eigen::VectorXd vec(std::initializer_list<double> v) {
  Eigen::VectorXd out(static_cast<Eigen::Index>(v.size()));
  Eigen::Index i = 0;
  for (double d : v) out[i++] = d;
  return out;
}

Model linear_model(const Eigen::Matrix2d& A, const Eigen::VectorXd& B, const Eigen::Matrix2d& P, double lambda) {
  Model model;
  model.n = 2;
  model.m = 1;
  model.f.A0 = A;
  model.f.B0 = B;
  model.f.c = vec({0.3, -0.1});
  model.metric.n = 2;
  model.metric.kind = MetricKind::kConstant;
  model.metric.constant = P;
  model.lambda = lambda;
  model.E = Eigen::MatrixXd::Identity(2, 2);
  model.domain.x = Box{vec({-1, -1}), vec({1, 1})};
  model.domain.u = Box{Eigen::VectorXd::Constant(1, -1), Eigen::VectorXd::Constant(1, 1)};
  model.domain.udot = Box{Eigen::VectorXd::Constant(1, -1), Eigen::VectorXd::Constant(1, 1)};
  return model;
}

TEST(LinearModel, LyapunovMetricGivesClosedFormResidualEverywhere) {
  // A is Hurwitz; P solves A^T P + P A = -Q for Q = I (solved by hand below), so
  // S = -Q + 2 lambda P at every point and r = lambda_max(2 lambda P - I).
  Eigen::Matrix2d A;
  A << -1, 2, 0, -3;
  // A^T P + P A = -I: with P = [a b; b c]:
  //   -2a = -1 -> a = 1/2;   2a - 4b = 0 -> b = 1/4;   4b - 6c = -1 -> c = 1/3.
  Eigen::Matrix2d P;
  P << 0.5, 0.25, 0.25, 1.0 / 3.0;
  const double lambda = 0.4;
  const Model model = linear_model(A, vec({1, 0.5}), P, lambda);
  const ResidualEvaluator eval(model);
  const Eigen::Matrix2d S_expected = -Eigen::Matrix2d::Identity() + 2 * lambda * P;
  const double r_expected = lambda_max_2x2(S_expected);
  // rate: lambda_max(P^{-1} (-I)) = -1 / lambda_max(P); rate = 1 / (2 lambda_max(P)).
  const double pmid = (P(0, 0) + P(1, 1)) / 2;
  const double prad = std::sqrt(std::pow((P(0, 0) - P(1, 1)) / 2, 2) + P(0, 1) * P(0, 1));
  const double pmin = pmid - prad, pmax = pmid + prad;
  const double rate_expected = 1.0 / (2 * pmax);
  // b_u = sqrt(B^T P B)
  const double bu_expected = std::sqrt(0.5 * 1 + 2 * 0.25 * 0.5 + (1.0 / 3.0) * 0.25);
  for (double t : {-1.0, 0.0, 0.37, 1.0}) {
    Eigen::VectorXd x(2), u(1), ud(1);
    x << t, -0.5 * t;
    u << 0.7 * t;
    ud << -t;
    const PointDetail d = eval.detail(x, u, ud);
    expect_close(d.S, S_expected, 1e-14, "S");
    const PointSummary s = eval.summarize(d);
    EXPECT_NEAR(s.r, r_expected, 1e-14);
    EXPECT_NEAR(s.rate, rate_expected, 1e-13);
    EXPECT_NEAR(s.b_u, bu_expected, 1e-14);
    EXPECT_NEAR(s.metric_eig_min, pmin, 1e-14);
    // The residual at the supported rate is zero: r(rate) = 0 exactly in exact arithmetic.
    EXPECT_EQ(s.r > 0, s.rate < lambda);
  }
}

TEST(LinearModel, IdentityMetricResidualIsSymmetricPartOfA) {
  Eigen::Matrix2d A;
  A << -0.2, 1.5, -1.0, -0.1;
  Model model = linear_model(A, vec({0, 1}), Eigen::Matrix2d::Identity(), 0.25);
  model.metric.kind = MetricKind::kIdentity;
  const ResidualEvaluator eval(model);
  Eigen::VectorXd x = vec({0.2, 0.1}), u = Eigen::VectorXd::Constant(1, 0.3), ud = u;
  const PointSummary s = eval.summarize(eval.detail(x, u, ud));
  const Eigen::Matrix2d S = A + A.transpose() + 0.5 * Eigen::Matrix2d::Identity();
  EXPECT_NEAR(s.r, lambda_max_2x2(S), 1e-15);
  EXPECT_NEAR(s.b_u, 1.0, 1e-15);
  EXPECT_NEAR(s.b_w, 1.0, 1e-15);
  EXPECT_NEAR(s.metric_cond, 1.0, 1e-15);
}

TEST(LinearModel, ViolatingSystemHasPositiveResidual) {
  Eigen::Matrix2d A;
  A << 0.1, 0, 0, -1;  // unstable first mode
  const Model model = linear_model(A, vec({1, 0}), Eigen::Matrix2d::Identity(), 0.1);
  const ResidualEvaluator eval(model);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(2), u = Eigen::VectorXd::Zero(1);
  const PointSummary s = eval.summarize(eval.detail(x, u, u));
  EXPECT_NEAR(s.r, 2 * 0.1 + 2 * 0.1, 1e-15);
  EXPECT_NEAR(s.rate, -0.1, 1e-15);
}

// ---------------------------------------------------------------------------

class Derivatives : public ::testing::TestWithParam<int> {};

TEST_P(Derivatives, ForwardModeMatchesFiniteDifferences) {
  const auto specs = testing::all_specs();
  const testing::RandomModelSpec spec = specs[static_cast<std::size_t>(GetParam())];
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const Model model = testing::random_model(spec, 1000 * GetParam() + seed);
    const ResidualEvaluator eval(model);
    const int n = model.n, m = model.m;
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> unif(-1, 1);
    Eigen::VectorXd x(n), u(m), ud(m);
    for (int i = 0; i < n; ++i) x[i] = unif(rng);
    for (int j = 0; j < m; ++j) u[j] = unif(rng), ud[j] = 2 * unif(rng);
    const PointDetail d = eval.detail(x, u, ud);
    auto f_at = [&](const Eigen::VectorXd& xx, const Eigen::VectorXd& uu) { return eval.detail(xx, uu, ud).f; };
    auto M_at = [&](const Eigen::VectorXd& xx, const Eigen::VectorXd& uu) { return eval.detail(xx, uu, ud).M; };
    for (int i = 0; i < n; ++i) {
      Eigen::VectorXd xp = x, xm = x;
      xp[i] += kStep;
      xm[i] -= kStep;
      expect_close(d.A.col(i), (f_at(xp, u) - f_at(xm, u)) / (2 * kStep), kNumericalTolerance, "A col");
      expect_close(d.dM_dx[i], (M_at(xp, u) - M_at(xm, u)) / (2 * kStep), kNumericalTolerance, "dM/dx");
    }
    for (int j = 0; j < m; ++j) {
      Eigen::VectorXd up = u, um = u;
      up[j] += kStep;
      um[j] -= kStep;
      expect_close(d.B.col(j), (f_at(x, up) - f_at(x, um)) / (2 * kStep), kNumericalTolerance, "B col");
      expect_close(d.dM_du[j], (M_at(x, up) - M_at(x, um)) / (2 * kStep), kNumericalTolerance, "dM/du");
    }
    // Mdot is the derivative of M along (x', u') = (f, udot).
    const Eigen::MatrixXd Mdot_fd =
        (M_at(x + kStep * d.f, u + kStep * ud) - M_at(x - kStep * d.f, u - kStep * ud)) / (2 * kStep);
    expect_close(d.Mdot, Mdot_fd, kNumericalTolerance, "Mdot");
    // M is symmetric positive definite.
    EXPECT_EQ(d.M, d.M.transpose());
    EXPECT_GT(eval.summarize(d).metric_eig_min, 0);
  }
}

INSTANTIATE_TEST_SUITE_P(EveryKind, Derivatives,
                         ::testing::Range(0, static_cast<int>(testing::all_specs().size())));

TEST(Ablation, DroppingTheInputTermRemovesExactlyDMduUdot) {
  testing::RandomModelSpec spec;
  const Model model = testing::random_model(spec, 7);
  const ResidualEvaluator full(model), ablated(model, EvalOptions{true, {}});
  Eigen::VectorXd x = vec({0.3, -0.4}), u = Eigen::VectorXd::Constant(1, 0.5),
                  ud = Eigen::VectorXd::Constant(1, 1.7);
  const PointDetail a = full.detail(x, u, ud), b = ablated.detail(x, u, ud);
  expect_close(a.Mdot - b.Mdot, a.dM_du[0] * ud[0], 1e-13, "dM/du udot");
  // With udot = 0 the two agree exactly.
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(1);
  EXPECT_EQ(full.detail(x, u, zero).S, ablated.detail(x, u, zero).S);
}

TEST(Rate, ResidualAtTheSupportedRateIsZero) {
  // r(lambda) = lambda_max(T + 2 lambda M) crosses zero exactly at lambda = rate.
  for (const auto& spec : testing::all_specs()) {
    const Model model = testing::random_model(spec, 99);
    const ResidualEvaluator eval(model);
    Eigen::VectorXd z = Eigen::VectorXd::Constant(model.point_dim(), 0.2);
    const PointDetail d = eval.detail(z.data());
    const PointSummary s = eval.summarize(d);
    const double r_at_rate = lambda_max_sym(d.T + 2 * s.rate * d.M);
    EXPECT_NEAR(r_at_rate, 0.0, 1e-11 * (1 + d.T.norm()));
  }
}

}  // namespace
}  // namespace asnde
