// Soundness of the residual enclosure (plain IBP): for seeded random models of
// every activation and metric kind and random boxes, every sampled S lies inside
// the enclosure and every sampled r lies between the proven lower and upper bounds.
#include <gtest/gtest.h>

#include <random>

#include "tests/bound_checks.hpp"
#include "tests/random_model.hpp"
#include "verify/residual_bounds.hpp"

namespace asnde {
namespace {

class ResidualBounds : public ::testing::TestWithParam<int> {};

TEST_P(ResidualBounds, ContainSampledResiduals) {
  const auto spec = testing::all_specs()[static_cast<std::size_t>(GetParam())];
  const Model model = testing::random_model(spec, 7000 + GetParam());
  const ResidualEvaluator eval(model);
  const Box dom = model.domain.joint();
  std::mt19937_64 rng(GetParam());
  std::uniform_real_distribution<double> w(0, 1);
  for (double frac : {1e-5, 1e-3, 0.05}) {
    Eigen::VectorXd c(dom.size()), lo, hi;
    for (Eigen::Index i = 0; i < c.size(); ++i) c[i] = dom.lo[i] + w(rng) * (dom.hi[i] - dom.lo[i]);
    lo = c - frac * dom.width();
    hi = c + frac * dom.width();
    const ResidualEnclosure e = enclose_residual(model, lo, hi);
    ASSERT_LE(e.r_lower, e.r_upper);
    for (int s = 0; s < 30; ++s) {
      Eigen::VectorXd z(c.size());
      for (Eigen::Index i = 0; i < z.size(); ++i) z[i] = lo[i] + w(rng) * (hi[i] - lo[i]);
      const PointDetail d = eval.detail(z.data());
      const double r = lambda_max_sym(d.S);
      const double tol = 1e-12 * (1 + d.S.cwiseAbs().maxCoeff());
      EXPECT_LE(r, e.r_upper + tol) << "frac " << frac;
      EXPECT_GE(r, e.r_lower - tol) << "frac " << frac;
      for (int i = 0; i < model.n; ++i)
        for (int j = 0; j < model.n; ++j) {
          EXPECT_GE(d.S(i, j), e.S(i, j).lo() - tol);
          EXPECT_LE(d.S(i, j), e.S(i, j).hi() + tol);
          EXPECT_GE(d.M(i, j), e.M(i, j).lo() - tol);
          EXPECT_LE(d.M(i, j), e.M(i, j).hi() + tol);
        }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(EveryKind, ResidualBounds, ::testing::Range(0, static_cast<int>(testing::all_specs().size())));

TEST(ResidualBounds, LinearCaseEqualsTheClosedFormToRounding) {
  const testing::LinearCase lc = testing::linear_case();
  const Model& model = lc.model;
  const double r = lc.r;
  const Box dom = model.domain.joint();
  const ResidualEnclosure e = enclose_residual(model, dom.lo, dom.hi);
  EXPECT_LE(e.r_lower, r);
  EXPECT_GE(e.r_upper, r);
  EXPECT_LT(e.r_upper - e.r_lower, 1e-13);
  EXPECT_LT(e.r_upper, 0);  // proven contracting on the whole box
}

}  // namespace
}  // namespace asnde
