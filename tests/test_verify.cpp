// The branch and bound: analytic linear cases are certified / proven violated
// on the whole box, no certified box holds a sampled violation (and no violated
// box a sampled r <= 0), volumes add up, and threads do not change the result.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>

#include "reports/cert_json.hpp"
#include "tests/bound_checks.hpp"
#include "tests/random_model.hpp"
#include "verify/branch_and_bound.hpp"
#include "verify/recheck.hpp"
#include "verify/region.hpp"

namespace asnde {
namespace {

// The box of relative half-width frac around the centre of the model's domain.
Box centred(const Model& model, double frac) {
  const Box dom = model.domain.joint();
  return Box{dom.center() - frac * dom.width(), dom.center() + frac * dom.width()};
}

// A run on a box budget only (its result does not depend on the machine).
VerifyConfig budget(std::size_t boxes, int threads) {
  VerifyConfig c;
  c.max_boxes = boxes;
  c.time_limit = 0;
  c.threads = threads;
  return c;
}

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

class VerifyBounder : public ::testing::TestWithParam<Bounder> {};

TEST_P(VerifyBounder, VerdictsAgreeWithSampledPointsOnRandomModels) {
  int decided = 0;
  for (int t = 0; t < 8; ++t) {
    testing::RandomModelSpec spec = testing::all_specs()[static_cast<std::size_t>(5 * t + 1)];
    spec.lambda = 0.05;
    const Model model = testing::random_model(spec, 200 + t);
    // A small box around the domain's centre (of a random model), so that some boxes get decided.
    const Box region = centred(model, 0.004);
    VerifyConfig c = budget(3000, 2);
    c.bounder = GetParam();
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
    // The region's metric and gain bounds hold at sampled points of the region.
    for (int s = 0; s < 50; ++s) {
      Eigen::VectorXd z(region.size());
      for (Eigen::Index k = 0; k < z.size(); ++k) z[k] = region.lo[k] + w(rng) * (region.hi[k] - region.lo[k]);
      const PointSummary ps = eval.summarize(eval.detail(z.data()));
      EXPECT_GE(ps.metric_eig_min, r.region_bounds.metric_eig_min_lower - 1e-12);
      EXPECT_LE(ps.metric_eig_max, r.region_bounds.metric_eig_max_upper + 1e-12);
      EXPECT_LE(ps.b_u, r.region_bounds.b_u_upper + 1e-12);
      EXPECT_LE(ps.b_w, r.region_bounds.b_w_upper + 1e-12);
    }
    if (r.have_counterexample) {
      EXPECT_GT(lambda_max_sym(eval.detail(r.counterexample.data()).S), 0);
    }
  }
  EXPECT_GT(decided, 50);  // the property was exercised, not vacuous
}

INSTANTIATE_TEST_SUITE_P(EveryBounder, VerifyBounder,
                         ::testing::Values(Bounder::kInterval, Bounder::kAffine, Bounder::kBest),
                         [](const ::testing::TestParamInfo<Bounder>& i) { return std::string(bounder_name(i.param)); });

TEST(Verify, AffineBounderDecidesMoreThanIntervalPropagation) {
  testing::RandomModelSpec spec;
  spec.hidden = 16;
  spec.lambda = 0.05;
  const Model model = testing::random_model(spec, 21);
  const Box region = centred(model, 0.06);
  VerifyConfig c;
  c.max_boxes = 1500;
  c.time_limit = 0;
  c.bounder = Bounder::kInterval;
  const VerifyResult a = verify_region(model, region, c);
  c.bounder = Bounder::kAffine;
  const VerifyResult b = verify_region(model, region, c);
  EXPECT_GT(b.certified_fraction + b.violated_fraction, a.certified_fraction + a.violated_fraction);
  EXPECT_GT(b.certified_fraction + b.violated_fraction, 0.5);
}

TEST(Verify, ARoundStopsAtTheTimeLimitAndReturnsItsUnboundedBoxes) {
  // 64 cells in one round (batch 256) of a model whose boxes are slow: with a
  // time limit far below the round's length, the round stops early, and the
  // cells it did not bound are undecided leaves; the leaves still cover the
  // region. (Before, the whole round was bounded first.)
  testing::RandomModelSpec spec;
  spec.n = 8;
  spec.hidden = 24;
  spec.depth = 3;
  const Model model = testing::random_model(spec, 31);
  Region region = box_region(model);
  const Box dom = region.domain;
  region.kind = "tube";
  region.cells.clear();
  for (int k = 0; k < 64; ++k) {
    Box b = dom;
    b.lo[0] = dom.lo[0] + (dom.hi[0] - dom.lo[0]) * k / 64;
    b.hi[0] = k == 63 ? dom.hi[0] : dom.lo[0] + (dom.hi[0] - dom.lo[0]) * (k + 1) / 64;
    region.cells.push_back(b);
  }
  VerifyConfig c;
  c.time_limit = 0.3;
  c.max_boxes = 100000;
  const VerifyResult res = verify(model, region, c);
  EXPECT_EQ(res.stop_reason, "time_limit");
  EXPECT_GE(res.boxes, 1u);
  EXPECT_LT(res.boxes, 64u);
  double volume = 0;
  for (const LeafBox& l : res.leaves) volume += l.volume;
  EXPECT_NEAR(volume, 1.0, 1e-12);
  EXPECT_NEAR(res.certified_fraction + res.violated_fraction + res.undecided_fraction, 1.0, 1e-12);
}

TEST(Verify, ResumedRunReachesTheSameResultAsAnUninterruptedOne) {
  testing::RandomModelSpec spec;
  spec.lambda = 0.05;
  const Model model = testing::random_model(spec, 23);
  const Box region = centred(model, 0.2);
  VerifyConfig c;
  c.max_boxes = 2500;
  c.time_limit = 0;
  c.batch = 64;
  const VerifyResult whole = verify_region(model, region, c);
  const std::string state = ::testing::TempDir() + "asnde_verify_state.json";
  c.max_boxes = 1000;
  c.state_file = state;
  const VerifyResult first = verify_region(model, region, c);
  EXPECT_EQ(first.stop_reason, "max_boxes");
  c.max_boxes = 2500;
  c.state_file.clear();
  const VerifyResult rest = resume_verify(model, state, c);
  EXPECT_TRUE(rest.resumed);
  EXPECT_EQ(rest.boxes, whole.boxes);
  EXPECT_EQ(rest.certified_fraction, whole.certified_fraction);
  EXPECT_EQ(rest.violated_fraction, whole.violated_fraction);
  EXPECT_EQ(rest.r_upper_bound, whole.r_upper_bound);
  ASSERT_EQ(rest.leaves.size(), whole.leaves.size());
  for (std::size_t i = 0; i < rest.leaves.size(); ++i) {
    EXPECT_EQ(rest.leaves[i].lo, whole.leaves[i].lo);
    EXPECT_EQ(rest.leaves[i].hi, whole.leaves[i].hi);
    EXPECT_EQ(rest.leaves[i].verdict, whole.leaves[i].verdict);
  }
  std::remove(state.c_str());
}

TEST(Verify, TubeHoldsTheVisitedCellsDilated) {
  testing::RandomModelSpec spec;
  const Model model = testing::random_model(spec, 3);
  const Box dom = model.domain.joint();
  PointTable data;
  data.z = Eigen::MatrixXd::Zero(3, model.point_dim());
  data.z.row(0).head(3) = dom.lo.head(3).transpose();                    // a corner cell
  data.z.row(1).head(3) = (0.5 * (dom.lo + dom.hi)).head(3).transpose();  // a middle cell
  data.z.row(2).head(3) = (dom.hi.head(3) + Eigen::VectorXd::Ones(3)).transpose();  // outside
  TubeStats st;
  const Region t0 = tube_region(model, data, 10, 0, &st);
  EXPECT_EQ(st.outside, 1u);
  EXPECT_EQ(st.marked_cells, 2u);
  EXPECT_EQ(t0.cells.size(), 2u);
  EXPECT_DOUBLE_EQ(t0.volume_fraction_of_domain, 2.0 / 1000);
  const Region t1 = tube_region(model, data, 10, 1, &st);
  EXPECT_EQ(t1.cells.size(), 8u + 27u);  // the corner's 2^3 neighbourhood, the middle's 3^3
  for (const Box& b : t1.cells) {
    for (Eigen::Index k = 0; k < b.size(); ++k) {
      EXPECT_GE(b.lo[k], dom.lo[k]);
      EXPECT_LE(b.hi[k], dom.hi[k]);
    }
    EXPECT_EQ(b.lo.tail(1)[0], dom.lo.tail(1)[0]);  // the full udot range
    EXPECT_EQ(b.hi.tail(1)[0], dom.hi.tail(1)[0]);
  }
  VerifyConfig c;
  c.max_boxes = 200;
  c.time_limit = 0;
  const VerifyResult r = verify(model, t1, c);
  EXPECT_NEAR(r.certified_fraction + r.violated_fraction + r.undecided_fraction, 1.0, 1e-12);
}

TEST(Verify, SameResultForOneAndTwoThreads) {
  testing::RandomModelSpec spec;
  const Model model = testing::random_model(spec, 9);
  const Box region = centred(model, 0.05);
  VerifyConfig c = budget(2000, 1);
  const VerifyResult a = verify_region(model, region, c);
  c.threads = 2;
  const VerifyResult b = verify_region(model, region, c);
  EXPECT_EQ(a.certified_fraction, b.certified_fraction);
  EXPECT_EQ(a.violated_fraction, b.violated_fraction);
  EXPECT_EQ(a.r_upper_bound, b.r_upper_bound);
  EXPECT_EQ(a.leaves.size(), b.leaves.size());
}

// --refine-constants: the certified volume is unchanged, every proven constant
// over the certified set is at least as tight and one is tighter, every refined
// leaf is certified by its own bounds (so recheck confirms it), and its bounds
// hold at sampled points.
TEST(Verify, RefiningTheConstantsTightensThemAndKeepsTheVerdicts) {
  testing::RandomModelSpec spec;
  spec.lambda = -4;  // a margin: certified everywhere
  const Model model = testing::random_model(spec, 12);
  const Box region = centred(model, 0.3);
  VerifyConfig c;
  c.time_limit = 0;
  c.threads = 2;
  const VerifyResult a = verify_region(model, region, c);
  ASSERT_EQ(a.certified_fraction, 1.0);
  c.refine_boxes = 400;
  const VerifyResult b = verify_region(model, region, c);
  EXPECT_EQ(b.certified_fraction, 1.0);
  EXPECT_EQ(b.boxes, a.boxes + 400);
  const BoxBounds &x = a.certified_bounds, &y = b.certified_bounds;
  EXPECT_GE(y.metric_eig_min_lower, x.metric_eig_min_lower);
  EXPECT_LE(y.metric_eig_max_upper, x.metric_eig_max_upper);
  EXPECT_LE(y.b_u_upper, x.b_u_upper);
  EXPECT_LE(y.b_w_upper, x.b_w_upper);
  EXPECT_TRUE(y.metric_eig_min_lower > x.metric_eig_min_lower || y.metric_eig_max_upper < x.metric_eig_max_upper ||
              y.b_u_upper < x.b_u_upper || y.b_w_upper < x.b_w_upper);
  EXPECT_GT(b.leaves.size(), a.leaves.size());
  double volume = 0;
  const ResidualEvaluator eval(model);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> w(0, 1);
  for (const LeafBox& l : b.leaves) {
    volume += l.volume;
    ASSERT_EQ(l.verdict, Verdict::kCertified);
    EXPECT_LE(bound_box(model, l.lo, l.hi, c.bounder, {}).r_upper, 0);
    for (int s = 0; s < 3; ++s) {
      Eigen::VectorXd z(l.lo.size());
      for (Eigen::Index i = 0; i < z.size(); ++i) z[i] = l.lo[i] + w(rng) * (l.hi[i] - l.lo[i]);
      const PointDetail d = eval.detail(z.data());
      testing::expect_bounds_hold_at(d, eval.summarize(d), l.bounds, "refined leaf");
    }
  }
  EXPECT_NEAR(volume, 1.0, 1e-12);
}

}  // namespace
}  // namespace asnde

namespace asnde {
namespace {

// Parent forms: the leaves decided by their parent's forms lie in their forms box,
// hold their verdicts at sampled points, and recheck confirms the certificate.
TEST(Verify, ParentFormsLeavesHoldTheirVerdictsAndRecheck) {
  testing::RandomModelSpec spec;
  spec.lambda = -1;
  const Model model = testing::random_model(spec, 31);
  const Box region = centred(model, 0.2);
  VerifyConfig c = budget(3000, 2);
  const VerifyResult r = verify_region(model, region, c);
  EXPECT_GT(r.sub_boxes, 0u);
  const ResidualEvaluator eval(model);
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> w(0, 1);
  int from_forms = 0, queued = 0;
  for (const LeafBox& l : r.leaves) {
    if (l.forms_lo.size() == 0) continue;
    for (Eigen::Index k = 0; k < l.lo.size(); ++k) {
      EXPECT_LE(l.forms_lo[k], l.lo[k]);
      EXPECT_GE(l.forms_hi[k], l.hi[k]);
    }
    // An undecided leaf with a forms box: a box left queued at the stop, whose
    // bounds came from its parent's forms.
    if (l.verdict == Verdict::kUndecided) {
      ++queued;
      continue;
    }
    ++from_forms;
    for (int s = 0; s < 5; ++s) {
      Eigen::VectorXd z(l.lo.size());
      for (Eigen::Index k = 0; k < z.size(); ++k) z[k] = l.lo[k] + w(rng) * (l.hi[k] - l.lo[k]);
      const double rr = lambda_max_sym(eval.detail(z.data()).S);
      if (l.verdict == Verdict::kCertified) {
        EXPECT_LE(rr, 1e-12);
      } else {
        EXPECT_GT(rr, -1e-12);
      }
    }
  }
  EXPECT_GT(from_forms, 100);
  EXPECT_GT(queued, 0);
  const std::string path = ::testing::TempDir() + "parent_forms_cert.json";
  std::ofstream(path) << cert_json(model, r, true).dump();
  const RecheckResult ok = recheck_certificate(model, path);
  EXPECT_TRUE(ok.confirmed);
  EXPECT_GT(ok.certified_confirmed, 0u);
  std::remove(path.c_str());
}

// A box that its parent's forms decide but its own bounds do not (rare: found
// by search over random models and halves of random boxes) is confirmed by
// recheck through the recorded forms box, and not without it or with a forms
// box that does not hold it.
TEST(Recheck, ConfirmsABoxOnlyItsFormsBoxDecides) {
  int found = 0;
  const auto specs = testing::all_specs();
  for (std::size_t si = 0; si < specs.size() && found < 2; ++si) {
    const Model model = testing::random_model(specs[si], 7000 + static_cast<int>(si));
    const Box dom = model.domain.joint();
    std::mt19937_64 rng(si);
    std::uniform_real_distribution<double> w(0, 1);
    for (int rep = 0; rep < 60 && found < 2; ++rep) {
      const double frac = rep % 4 == 0 ? 0.01 : rep % 4 == 1 ? 0.05 : rep % 4 == 2 ? 0.2 : 0.1;
      Eigen::VectorXd c(dom.size());
      for (Eigen::Index i = 0; i < c.size(); ++i) c[i] = dom.lo[i] + w(rng) * (dom.hi[i] - dom.lo[i]);
      const Eigen::VectorXd lo = (c - frac * dom.width()).cwiseMax(dom.lo), hi = (c + frac * dom.width()).cwiseMin(dom.hi);
      const LongBoxForms forms(model, lo, hi);
      const BoxBounds box = forms.bounds();
      for (Eigen::Index k = 0; k < lo.size() && found < 2; ++k)
        for (int side = 0; side < 2 && found < 2; ++side) {
          Eigen::VectorXd slo = lo, shi = hi;
          (side ? slo : shi)[k] = 0.5 * (lo[k] + hi[k]);
          const BoxBounds sb = forms.sub_box_bounds(slo, shi, box);
          if (!(sb.r_upper <= 0 || sb.r_lower > 0)) continue;
          const bool certified = sb.r_upper <= 0;
          const BoxBounds own = bound_box(model, slo, shi, Bounder::kBest, {});
          if (certified ? own.r_upper <= 0 : own.r_lower > 0) continue;
          ++found;
          auto vec = [](const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); };
          auto recheck = [&](const nlohmann::json& forms_box) {
            nlohmann::json b = {{"lo", vec(slo)}, {"hi", vec(shi)}, {"verdict", certified ? "certified" : "violated"}};
            if (!forms_box.is_null()) b["forms_box"] = forms_box;
            // The forms were the default bounder's; recheck takes the order and
            // the frame from the settings (absent: first order and the
            // coordinates' frame, as older runs).
            // The region is the box itself; a violated box names a point in it.
            nlohmann::json domain = nlohmann::json::array();
            for (Eigen::Index q = 0; q < dom.size(); ++q) domain.push_back({dom.lo[q], dom.hi[q]});
            const Eigen::VectorXd mid = 0.5 * (slo + shi);
            nlohmann::json doc = {
                {"format", "asnde-cert/1"},
                {"checkpoint", {{"sha256", model.sha256}}},
                {"settings",
                 {{"second_order", BounderOptions{}.second_order},
                  {"third_order_inputs", BounderOptions{}.third_order_inputs},
                  {"eigen_frame", BounderOptions{}.eigen_frame}}},
                {"region", {{"kind", "box"}, {"domain", domain}, {"box_cells", {{{"lo", vec(slo)}, {"hi", vec(shi)}}}}}},
                {"boxes", nlohmann::json::array({b})}};
            if (!certified)
              doc["counterexample"] = {{"x", vec(mid.head(model.n))},
                                       {"u", vec(mid.segment(model.n, model.m))},
                                       {"udot", vec(mid.tail(model.m))},
                                       {"r_lower_bound", 1e-300}};
            const std::string path = ::testing::TempDir() + "forms_box_cert.json";
            std::ofstream(path) << doc.dump();
            // Without halving: the forms box alone must decide it.
            RecheckOptions no_split;
            no_split.split_depth = 0;
            const RecheckResult r = recheck_certificate(model, path, no_split);
            std::remove(path.c_str());
            return r.confirmed;
          };
          EXPECT_TRUE(recheck({{"lo", vec(lo)}, {"hi", vec(hi)}})) << "spec " << si;
          EXPECT_FALSE(recheck(nullptr)) << "spec " << si;
          EXPECT_FALSE(recheck({{"lo", vec(slo)}, {"hi", vec(shi)}})) << "spec " << si;
          // A forms box that misses a quarter of the box's range on axis k,
          // on the side of the half: it does not hold the half.
          Eigen::VectorXd flo = lo, fhi = hi;
          (side ? fhi : flo)[k] = side ? 0.25 * lo[k] + 0.75 * hi[k] : 0.75 * lo[k] + 0.25 * hi[k];
          EXPECT_FALSE(recheck({{"lo", vec(flo)}, {"hi", vec(fhi)}})) << "spec " << si;
        }
    }
  }
  EXPECT_GE(found, 1) << "no box that only its forms box decides: the recheck path is not exercised";
}


// Cuts: undecided leaves' cut parts count as certified and violated volume (the
// fractions still add up to 1), recheck proves them again, and rejects a cut
// whose threshold or claimed share was raised.
// The running sums that progress (and bench_verify's table) report are what a
// run stopped there counts: at the end they equal the result's fractions.
TEST(Verify, ProgressEndsAtTheResult) {
  testing::RandomModelSpec spec;
  spec.lambda = -1;
  const Model model = testing::random_model(spec, 31);
  const Box region = centred(model, 0.2);
  VerifyConfig c = budget(3000, 2);
  VerifyProgress last;
  int calls = 0;
  c.progress = [&](const VerifyProgress& p) { last = p, ++calls; };
  const VerifyResult r = verify_region(model, region, c);
  ASSERT_GT(calls, 1);
  EXPECT_GT(r.cut_certified_fraction, 0);
  EXPECT_NEAR(last.certified, r.certified_fraction, 1e-9);
  EXPECT_NEAR(last.violated, r.violated_fraction, 1e-9);
  EXPECT_NEAR(last.undecided, r.undecided_fraction, 1e-9);
}

// Cuts of both kinds (joint: a plane in (x, u, udot), the default; sliced: a
// plane in (x, u) per udot slice) count as the undecided leaves' shares, decide
// more at the same budget than no cuts, and recheck; a tampered cut does not.
TEST(Verify, CutPartsCountAndRecheck) {
  testing::RandomModelSpec spec;
  spec.lambda = -1;
  const Model model = testing::random_model(spec, 31);
  ASSERT_EQ(model.n, 2);
  const Box region = centred(model, 0.2);
  const int dim = model.n + 2 * model.m, nu = model.n + model.m;
  // Without cuts, for the comparison below.
  VerifyConfig no_cuts = budget(1200, 2);
  no_cuts.cuts = false;
  const VerifyResult without = verify_region(model, region, no_cuts);
  EXPECT_EQ(without.cut_certified_fraction, 0);
  EXPECT_EQ(without.cut_violated_fraction, 0);
  for (int slices : {0, 4}) {
    SCOPED_TRACE("cut_slices " + std::to_string(slices));
    VerifyConfig c = budget(1200, 2);
    c.cut_slices = slices;
    const VerifyResult r = verify_region(model, region, c);
    EXPECT_NEAR(r.certified_fraction + r.violated_fraction + r.undecided_fraction, 1.0, 1e-12);
    EXPECT_GT(r.cut_certified_fraction, 0);
    EXPECT_GT(r.cut_violated_fraction, 0);
    // The cut parts are the undecided leaves' shares, on top of the decided leaves.
    double leaves_certified = 0, leaves_violated = 0, cut_certified = 0, cut_violated = 0;
    for (const LeafBox& l : r.leaves) {
      if (l.verdict == Verdict::kCertified) leaves_certified += l.volume;
      if (l.verdict == Verdict::kViolated) leaves_violated += l.volume;
      if (l.verdict == Verdict::kUndecided) cut_certified += l.volume * l.cut_certified, cut_violated += l.volume * l.cut_violated;
      if (l.cut) {
        for (const FormsCut& k : *l.cut) EXPECT_EQ(static_cast<int>(k.h.size()), slices == 0 ? dim : nu);
        if (slices == 0) {
          EXPECT_EQ(l.cut->size(), 1u);
        }
      }
    }
    EXPECT_NEAR(r.certified_fraction - r.cut_certified_fraction, leaves_certified, 1e-12);
    EXPECT_NEAR(r.violated_fraction - r.cut_violated_fraction, leaves_violated, 1e-12);
    EXPECT_NEAR(r.cut_certified_fraction, cut_certified, 1e-12);
    EXPECT_NEAR(r.cut_violated_fraction, cut_violated, 1e-12);
    // Cuts steer the queue (a box goes by the volume its cut leaves undecided), and
    // at the same budget they decide more.
    EXPECT_LT(r.undecided_fraction, without.undecided_fraction);
    const std::string path = ::testing::TempDir() + "cuts_cert.json";
    nlohmann::json doc = cert_json(model, r, true);
    std::ofstream(path) << doc.dump();
    const RecheckResult ok = recheck_certificate(model, path);
    EXPECT_TRUE(ok.confirmed);
    EXPECT_GT(ok.cuts_claimed, 10u);
    EXPECT_EQ(ok.cuts_confirmed, ok.cuts_claimed);
    std::size_t first = 0;
    while (first < doc["boxes"].size() && !doc["boxes"][first].contains("cut")) ++first;
    ASSERT_LT(first, doc["boxes"].size());
    // Each tampering costs a recheck of every box (slow under the sanitizers):
    // all four on joint cuts; on sliced ones the two about their slices' forms
    // boxes (two slices over the same volume, a forms box short in x_0).
    for (int tamper = 0; tamper < 4; ++tamper) {
      if (slices != 0 && tamper != 2 && tamper != 3) continue;
      nlohmann::json bad = doc;
      nlohmann::json& cut = bad["boxes"][first]["cut"];
      nlohmann::json& s0 = cut["slices"][0];
      if (tamper == 0) {
        cut["certified_share"] = cut["certified_share"].get<double>() + 0.1;
      } else if (tamper == 2) {
        cut["slices"].push_back(s0);  // two slices over the same volume
      } else if (tamper == 3) {
        // A forms box that does not hold the box: along udot for a joint cut
        // (whose plane runs in udot), along x_0 for a sliced one.
        const std::size_t q = slices == 0 ? static_cast<std::size_t>(nu) : 0;
        const double blo = bad["boxes"][first]["lo"][q], bhi = bad["boxes"][first]["hi"][q];
        s0["forms_box"]["hi"][q] = 0.5 * (blo + bhi);
      } else if (s0["certified_below"].is_number()) {
        s0["certified_below"] = 2.5;  // the whole box, which is undecided
      } else {
        s0["violated_above"] = -2.5;
      }
      std::ofstream(path) << bad.dump();
      const RecheckResult no = recheck_certificate(model, path);
      EXPECT_FALSE(no.confirmed) << "tamper " << tamper;
      EXPECT_EQ(no.cuts_confirmed + 1, no.cuts_claimed) << "tamper " << tamper;
    }
    std::remove(path.c_str());
  }
}

}  // namespace
}  // namespace asnde

namespace asnde {
namespace {

// The streamed certificate (write_cert, what verify and audit write) is the JSON
// tree's dump byte for byte: leaves with cuts, forms boxes, every verdict.
TEST(Verify, StreamedCertificateIsTheTreesDump) {
  // The demo in the sanitizers' build (the trained model's 1024 boxes took 118 s
  // there; at 256 it had decided nothing).
#ifdef ASNDE_SANITIZED
  const Model model = load_checkpoint(ASNDE_EXAMPLES_DIR "/duffing-demo.json");
  VerifyConfig c;
  c.max_boxes = 256;
#else
  const Model model = load_checkpoint(ASNDE_EXAMPLES_DIR "/trained/duffing-asnde-adaptive.json");
  VerifyConfig c;
  c.max_boxes = 1024;
#endif
  c.time_limit = 0;
  c.threads = 2;
  const VerifyResult r = verify(model, box_region(model), c);
  std::size_t cuts = 0, forms = 0, undecided = 0, decided = 0;
  for (const LeafBox& l : r.leaves) {
    cuts += l.cut && (l.cut_certified > 0 || l.cut_violated > 0);
    forms += l.forms_lo.size() > 0;
    (l.verdict == Verdict::kUndecided ? undecided : decided) += 1;
  }
  EXPECT_GT(cuts, 0u);
  EXPECT_GT(forms, 0u);
  EXPECT_GT(undecided, 0u);
  EXPECT_GT(decided, 0u);
  for (bool boxes : {true, false}) {
    std::ostringstream streamed;
    write_cert(streamed, model, r, boxes);
    EXPECT_EQ(streamed.str(), cert_json(model, r, boxes).dump(1) + "\n") << "with boxes: " << boxes;
  }
  VerifyResult none = r;
  none.leaves.clear();
  std::ostringstream streamed;
  write_cert(streamed, model, none, true);
  EXPECT_EQ(streamed.str(), cert_json(model, none, true).dump(1) + "\n");
}

}  // namespace
}  // namespace asnde
