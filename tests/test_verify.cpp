// The branch and bound: analytic linear cases are certified / proven violated
// on the whole box, no certified box holds a sampled violation (and no violated
// box a sampled r <= 0), volumes add up, and threads do not change the result.
#include <gtest/gtest.h>

#include <random>

#include "tests/random_model.hpp"
#include "verify/branch_and_bound.hpp"

namespace asnde {
namespace {

Model linear(double a11) {
  testing::RandomModelSpec spec;
  spec.metric = MetricKind::kConstant;
  Model model = testing::random_model(spec, 3);
  model.f.net.layers.clear();
  model.f.A0 << a11, 2, 0, -3;
  model.metric.constant << 0.5, 0.25, 0.25, 1.0 / 3.0;
  model.lambda = 0.4;
  return model;
}

TEST(Verify, ContractingLinearModelIsCertifiedOnTheWholeBox) {
  const Model model = linear(-1);  // A^T P + P A = -I, S = -I + 0.8 P < 0
  VerifyConfig c;
  c.threads = 1;
  const VerifyResult r = verify_region(model, model.domain.joint(), c);
  EXPECT_EQ(r.certified_fraction, 1.0);
  EXPECT_EQ(r.undecided_fraction, 0.0);
  EXPECT_LT(r.r_upper_bound, 0);
  EXPECT_EQ(r.stop_reason, "complete");
}

TEST(Verify, ViolatingLinearModelIsProvenViolatedOnTheWholeBox) {
  const Model model = linear(+1.0);  // unstable
  VerifyConfig c;
  c.threads = 1;
  const VerifyResult r = verify_region(model, model.domain.joint(), c);
  EXPECT_EQ(r.violated_fraction, 1.0);
  EXPECT_EQ(r.certified_fraction, 0.0);
}

TEST(Verify, VerdictsAgreeWithSampledPointsOnRandomModels) {
  int decided = 0;
  for (int t = 0; t < 8; ++t) {
    testing::RandomModelSpec spec = testing::all_specs()[static_cast<std::size_t>(5 * t + 1)];
    spec.lambda = 0.05;
    const Model model = testing::random_model(spec, 200 + t);
    // A small box around a random centre, so that some boxes get decided.
    const Box dom = model.domain.joint();
    Box region{dom.center() - 0.004 * dom.width(), dom.center() + 0.004 * dom.width()};
    VerifyConfig c;
    c.max_boxes = 3000;
    c.time_limit = 0;
    c.threads = 2;
    const VerifyResult r = verify_region(model, region, c);
    EXPECT_NEAR(r.certified_fraction + r.violated_fraction + r.undecided_fraction, 1.0, 1e-12);
    const ResidualEvaluator eval(model);
    std::mt19937_64 rng(t);
    std::uniform_real_distribution<double> w(0, 1);
    for (const LeafBox& l : r.leaves) {
      if (l.verdict == Verdict::kUndecided) continue;
      for (int s = 0; s < 5; ++s) {
        Eigen::VectorXd z(l.lo.size());
        for (Eigen::Index k = 0; k < z.size(); ++k) z[k] = l.lo[k] + w(rng) * (l.hi[k] - l.lo[k]);
        const double rr = lambda_max_sym(eval.detail(z.data()).S);
        if (l.verdict == Verdict::kCertified) {
          EXPECT_LE(rr, 1e-12) << "certified box holds r = " << rr;
        } else {
          EXPECT_GT(rr, -1e-12) << "violated box holds r = " << rr;
        }
        ++decided;
        EXPECT_LE(rr, r.r_upper_bound + 1e-12);
      }
    }
    if (r.have_counterexample) {
      EXPECT_GT(lambda_max_sym(eval.detail(r.counterexample.data()).S), 0);
    }
  }
  EXPECT_GT(decided, 50);  // the property was exercised, not vacuous
}

TEST(Verify, SameResultForOneAndTwoThreads) {
  testing::RandomModelSpec spec;
  const Model model = testing::random_model(spec, 9);
  const Box dom = model.domain.joint();
  const Box region{dom.center() - 0.05 * dom.width(), dom.center() + 0.05 * dom.width()};
  VerifyConfig c;
  c.max_boxes = 2000;
  c.time_limit = 0;
  c.threads = 1;
  const VerifyResult a = verify_region(model, region, c);
  c.threads = 2;
  const VerifyResult b = verify_region(model, region, c);
  EXPECT_EQ(a.certified_fraction, b.certified_fraction);
  EXPECT_EQ(a.violated_fraction, b.violated_fraction);
  EXPECT_EQ(a.r_upper_bound, b.r_upper_bound);
  EXPECT_EQ(a.leaves.size(), b.leaves.size());
}

}  // namespace
}  // namespace asnde
