// The proven maximum of r (verify/max_bound.hpp) and the search portfolio: the
// bracket holds a known maximum and every sampled point's proven value, reaches
// its tolerance, does not depend on the thread count; the portfolio's result is
// never below one of its own methods.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "models/checkpoint.hpp"
#include "models/error.hpp"
#include "sampling/point_set.hpp"
#include "tests/random_model.hpp"
#include "verify/affine_bounds.hpp"
#include "verify/max_bound.hpp"
#include "verify/residual_bounds.hpp"
#include "verify/worst_case.hpp"

namespace asnde {
namespace {

// The sanitizers' build runs ten times slower: smaller budgets there.
#ifdef ASNDE_SANITIZED
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif

Model trained(const char* name) {
  return load_checkpoint(std::string(ASNDE_EXAMPLES_DIR) + "/trained/" + name + ".json");
}

MaxBoundConfig budget_config(std::size_t boxes, int threads) {
  MaxBoundConfig c;
  c.time_limit = 0;
  c.max_boxes = boxes;
  c.threads = threads;
  return c;
}

TEST(MaxBound, BracketsAKnownInteriorMaximumWithinTheTolerance) {
  const double a = 0.8, w = 2.5, p = 0.3137;
  const Model model = testing::known_maximum_model(a, w, p);
  const double exact = 2 * (-1 + a * w) + 2 * 0.1;
  const Box box = model.domain.joint();
  // Started far from the maximum (x1 = -0.9): the branch and bound itself must find it.
  Eigen::VectorXd start = box.center();
  start[0] = -0.9;
  MaxBoundConfig c = budget_config(200000, 2);
  c.rel_tol = 1e-6;
  const MaxBoundResult r = prove_max_r(model, box, start, c);
  EXPECT_EQ(r.stop_reason, "tolerance");
  EXPECT_LE(r.r_max_lower_bound, exact);
  EXPECT_GE(r.r_max_upper_bound, exact);
  EXPECT_LE(r.r_max_upper_bound - r.r_max, 1e-6 * std::fabs(r.r_max));
  EXPECT_NEAR(r.r_max, exact, 2e-6 * exact);
  EXPECT_NEAR(r.argmax[0], p, 1e-2);
  EXPECT_GT(r.pruned, 0u);
}

TEST(MaxBound, UpperBoundHoldsAtEverySampledPointOfTrainedModels) {
  for (const char* name : {"duffing-asnde-adaptive", "duffing-node"}) {
    const Model model = trained(name);
    const Box box = model.domain.joint();
    const MaxBoundResult r = prove_max_r(model, box, box.center(), budget_config(kSanitized ? 800 : 8000, 2));
    ASSERT_TRUE(std::isfinite(r.r_max_upper_bound)) << name;
    EXPECT_LE(r.r_max_lower_bound, r.r_max) << name;
    EXPECT_LE(r.r_max, r.r_max_upper_bound) << name;
    // Zero tolerance: the proven value at each sampled point (an interval evaluation
    // at the point) must lie below the proven maximum.
    const std::size_t P = kSanitized ? 512 : 4096;
    const SobolPoints pts(box, P, true, 5);
    std::vector<double> z(P * static_cast<std::size_t>(box.size()));
    pts.fill(0, P, z.data());
    double worst = -1e300;
    for (std::size_t i = 0; i < P; ++i) {
      const Eigen::VectorXd zi = Eigen::Map<const Eigen::VectorXd>(&z[i * box.size()], box.size());
      worst = std::max(worst, enclose_residual(model, zi, zi).r_lower);
    }
    EXPECT_LE(worst, r.r_max_upper_bound) << name;
    // The bracket closes on the search's value: the tolerance is reached within the
    // budget on these models (1e-3 relative, the default).
    if (!kSanitized) {
      EXPECT_EQ(r.stop_reason, "tolerance") << name;
    }
  }
}

TEST(MaxBound, SameResultForOneAndTwoThreadsUnderABoxBudget) {
  const Model model = trained("duffing-asnde-fixed");
  const Box box = model.domain.joint();
  MaxBoundConfig c = budget_config(kSanitized ? 200 : 600, 1);
  c.rel_tol = 0;  // run the whole budget
  const MaxBoundResult one = prove_max_r(model, box, box.center(), c);
  c.threads = 2;
  const MaxBoundResult two = prove_max_r(model, box, box.center(), c);
  EXPECT_EQ(one.stop_reason, "max_boxes");
  EXPECT_EQ(one.boxes, two.boxes);
  EXPECT_EQ(one.r_max, two.r_max);
  EXPECT_EQ(one.argmax, two.argmax);
  EXPECT_EQ(one.r_max_upper_bound, two.r_max_upper_bound);
  EXPECT_EQ(one.open, two.open);
  // More boxes never loosen the bracket.
  EXPECT_LE(one.r_max_upper_bound, one.initial_upper_bound);
}

TEST(MaxBound, LookAheadOnAWideFourStateBoxIsSoundAndThreadIndependent) {
  // The cart-pole's domain is far wider than its networks' scale: its first
  // boxes' bounds saturate, so look-ahead cuts them into 4 or 8 pieces. The
  // bracket must still hold every sampled point's proven value, and not depend
  // on the thread count.
  const Model model = trained("cartpole-asnde-adaptive");
  const Box box = model.domain.joint();
  MaxBoundConfig c = budget_config(kSanitized ? 40 : 150, 1);
  c.rel_tol = 0;
  c.batch = 8;  // rounds of at most 64 pieces: the budget is not overshot much
  const MaxBoundResult one = prove_max_r(model, box, box.center(), c);
  c.threads = 2;
  const MaxBoundResult two = prove_max_r(model, box, box.center(), c);
  EXPECT_EQ(one.boxes, two.boxes);
  EXPECT_EQ(one.open, two.open);
  EXPECT_EQ(one.r_max, two.r_max);
  EXPECT_EQ(one.r_max_upper_bound, two.r_max_upper_bound);
  c.look_ahead = false;
  const MaxBoundResult halving = prove_max_r(model, box, box.center(), c);
  // Cut into more pieces per split: more boxes open for the same boxes bounded.
  EXPECT_GT(one.open, halving.open);
  const std::size_t P = kSanitized ? 256 : 2048;
  const SobolPoints pts(box, P, true, 11);
  std::vector<double> z(P * static_cast<std::size_t>(box.size()));
  pts.fill(0, P, z.data());
  for (std::size_t i = 0; i < P; ++i) {
    const Eigen::VectorXd zi = Eigen::Map<const Eigen::VectorXd>(&z[i * box.size()], box.size());
    const double r = enclose_residual(model, zi, zi).r_lower;
    ASSERT_LE(r, one.r_max_upper_bound) << "sampled point " << i;
    ASSERT_LE(r, halving.r_max_upper_bound) << "sampled point " << i;
  }
}

TEST(MaxBound, TheUpperBoundAloneIsTheBoxBoundsUpperBound) {
  // What the proven max bounds boxes with (LongBoxForms::r_upper_only on forms
  // made for r alone, without the vector field's derivatives along u) is
  // bounds()' upper bound of r and split score, on 2-state models (udot at the
  // vertices; the PMSM's three inputs) and a 4-state one (in the frame), and it
  // claims nothing else.
  for (const char* name : {"duffing-asnde-adaptive", "pmsm-asnde-adaptive", "cartpole-asnde-adaptive"}) {
    const Model model = trained(name);
    const Box box = model.domain.joint();
    const Eigen::VectorXd c = box.center(), h = 0.5 * (box.hi - box.lo);
    for (double s : {1.0, 1.0 / 16, 1.0 / 64}) {
      const Eigen::VectorXd lo = c - s * h, hi = c + s * h;
      const LongBoxForms F(model, lo, hi), Fr(model, lo, hi, {}, LongBoxForms::Use::kROnly);
      Eigen::VectorXd score_all, score_r;
      const BoxBounds all = F.bounds(&score_all), r = Fr.r_upper_only(&score_r);
      // The same bound to rounding: without the derivatives along u the later
      // passes' fresh symbols are numbered lower, so magnitudes are summed in
      // another order. On the full forms, exactly for n = 2; for n > 2
      // bounds() also makes the vertex bound where it could certify (r_upper
      // alone never does), so there bounds()' is at most r_upper alone's.
      const double alone = F.r_upper_only().r_upper;
      if (model.n == 2) {
        EXPECT_EQ(alone, all.r_upper) << name << " scale " << s;
      } else {
        EXPECT_LE(all.r_upper, alone) << name << " scale " << s;
      }
      EXPECT_NEAR(r.r_upper, alone, 1e-12 * std::fabs(alone)) << name << " scale " << s;
      EXPECT_EQ(r.r_lower, -std::numeric_limits<double>::infinity());
      ASSERT_EQ(score_r.size(), score_all.size());
      for (Eigen::Index k = 0; k < score_r.size(); ++k)
        EXPECT_NEAR(score_r[k], score_all[k], 1e-12 * std::fabs(score_all[k])) << name << " scale " << s;
      EXPECT_THROW(Fr.bounds(), InternalError);
      EXPECT_EQ(r.metric_eig_min_lower, -std::numeric_limits<double>::infinity());
      EXPECT_EQ(r.metric_eig_max_upper, std::numeric_limits<double>::infinity());
      EXPECT_EQ(r.b_u_upper, std::numeric_limits<double>::infinity());
    }
  }
}

TEST(MaxBound, AConstantResidualIsBracketedAtOnce) {
  // The prior alone, with the metric solving A^T P + P A = -I: S is the same
  // everywhere, so the first box's bound is already tight.
  testing::RandomModelSpec spec;
  spec.metric = MetricKind::kConstant;
  Model model = testing::random_model(spec, 3);
  model.f.net.layers.clear();
  model.f.A0 << -1, 2, 0, -3;
  model.metric.constant << 0.5, 0.25, 0.25, 1.0 / 3.0;
  model.lambda = 0.4;
  const Eigen::Matrix2d S = -Eigen::Matrix2d::Identity() + 0.8 * model.metric.constant;
  const double exact = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(S).eigenvalues()[1];
  const Box box = model.domain.joint();
  const MaxBoundResult r = prove_max_r(model, box, box.center(), budget_config(1000, 1));
  EXPECT_EQ(r.stop_reason, "tolerance");
  EXPECT_LE(r.boxes, 3u);
  EXPECT_LE(r.r_max_lower_bound, exact);
  EXPECT_GE(r.r_max_upper_bound, exact);
  EXPECT_NEAR(r.r_max, exact, 1e-12);
}

TEST(SearchPortfolio, NeverBelowItsOwnMethodsAndListsEach) {
  const Model model = trained("pmsm-asnde-adaptive");
  SearchConfig c;
  c.seed_points = 2048;
  c.top_starts = 3;
  c.random_starts = 1;
  c.nlopt_max_evals = 3000;
  c.threads = 2;
  const SearchResult all = worst_case_search(model, c);
  ASSERT_EQ(all.methods.size(), 4u);
  for (auto m : {SearchConfig::Method::kIpopt, SearchConfig::Method::kDirect, SearchConfig::Method::kMlsl}) {
    SearchConfig one = c;
    one.method = m;
    const SearchResult alone = worst_case_search(model, one);
    EXPECT_GE(all.r_max, alone.r_max) << SearchConfig::method_name(m);
    // The portfolio runs the same starts: each method's own best is the one it finds alone.
    auto entry = [&](const SearchResult& r) -> const MethodResult* {
      for (const MethodResult& mr : r.methods)
        if (mr.method == SearchConfig::method_name(m)) return &mr;
      return nullptr;
    };
    ASSERT_NE(entry(all), nullptr) << SearchConfig::method_name(m);
    ASSERT_NE(entry(alone), nullptr) << SearchConfig::method_name(m);
    EXPECT_EQ(entry(all)->r_max, entry(alone)->r_max) << SearchConfig::method_name(m);
    EXPECT_EQ(entry(all)->argmax, entry(alone)->argmax) << SearchConfig::method_name(m);
  }
  for (const MethodResult& mr : all.methods) EXPECT_LE(mr.r_max, all.r_max) << mr.method;
}

}  // namespace
}  // namespace asnde
