// The audit's proven constants, forward-invariance check and rate bracket on
// analytic linear cases; the report's contour, number formatting and gate.
#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "reports/audit_document.hpp"
#include "reports/figures.hpp"
#include "reports/gate.hpp"
#include "reports/report_table.hpp"
#include "models/error.hpp"
#include "models/residual.hpp"
#include "tests/random_model.hpp"
#include "verify/contraction_rate.hpp"
#include "verify/invariance.hpp"
#include "verify/iss_constants.hpp"

namespace asnde {
namespace {

// x' = A x (no network, no input effect, no offset), constant metric P.
Model linear(const Eigen::Matrix2d& A, const Eigen::Matrix2d& P, double lambda) {
  testing::RandomModelSpec spec;
  spec.metric = MetricKind::kConstant;
  Model model = testing::random_model(spec, 3);
  model.f.net.layers.clear();
  model.f.A0 = A;
  model.f.B0.setZero();
  model.f.c.setZero();
  model.metric.constant = P;
  model.lambda = lambda;
  return model;
}

TEST(IssConstants, ProvenBoundsTheExactValuesAndAreTight) {
  // m_lo = 1, m_hi = 4, lambda = 0.5, b_u = 1, b_w = 3: kappa = 2, gamma_u = 2, gamma_w = 6 exactly.
  const IssConstants e = iss_constants_estimate(0.5, 1, 4, 1, 3);
  const IssConstants p = iss_constants_proven(0.5, 1, 4, 1, 3);
  ASSERT_TRUE(e.valid && p.valid);
  EXPECT_EQ(e.kappa, 2);
  EXPECT_EQ(e.gamma_u, 2);
  EXPECT_EQ(e.gamma_w, 6);
  EXPECT_GE(p.kappa, 2);
  EXPECT_GE(p.gamma_u, 2);
  EXPECT_GE(p.gamma_w, 6);
  EXPECT_LE(p.kappa, 2 * (1 + 1e-15));
  EXPECT_LE(p.gamma_u, 2 * (1 + 1e-15));
  // Values whose quotients and roots are not representable: proven >= the real value.
  const double lam = 0.3, mlo = 0.7, mhi = 2.9, bu = 1.1;
  const IssConstants q = iss_constants_proven(lam, mlo, mhi, bu, bu);
  const long double kappa = std::sqrt(static_cast<long double>(mhi) / mlo);
  const long double gu = bu / (lam * std::sqrt(static_cast<long double>(mlo)));
  EXPECT_GE(static_cast<long double>(q.kappa), kappa);
  EXPECT_GE(static_cast<long double>(q.gamma_u), gu);
  EXPECT_FALSE(iss_constants_proven(0, 1, 2, 1, 1).valid);     // lambda = 0: no finite gain
  EXPECT_FALSE(iss_constants_proven(0.5, 0, 2, 1, 1).valid);   // m_lo = 0
}

TEST(Invariance, StableDiagonalSystemIsProvenInwardOnEveryFace) {
  Eigen::Matrix2d A;
  A << -1, 0, 0, -2;
  const Model model = linear(A, Eigen::Matrix2d::Identity(), 0.5);
  const InvarianceResult r = check_forward_invariance(model);
  EXPECT_EQ(r.verdict, "proven");
  EXPECT_TRUE(r.sampled_inward);
  ASSERT_EQ(r.faces.size(), 4u);
  for (const FaceCheck& f : r.faces) {
    EXPECT_EQ(f.verdict, "inward");
    // On x_i = +-1.5 the outward component is -|a_ii| 1.5 exactly.
    const double exact = -std::fabs(A(f.axis, f.axis)) * 1.5;
    EXPECT_NEAR(f.sampled_max_outward, exact, 1e-12);
    EXPECT_GE(f.proven_max_outward_upper, exact - 1e-12);
    EXPECT_LE(f.proven_max_outward_upper, 0);
  }
}

TEST(Invariance, RotationIsRefutedWithAProvenOutwardPoint) {
  Eigen::Matrix2d A;
  A << -0.1, 1, -1, -0.1;  // spirals in, but the flow crosses the box's faces outward near the corners
  const Model model = linear(A, Eigen::Matrix2d::Identity(), 0.05);
  const InvarianceResult r = check_forward_invariance(model);
  EXPECT_EQ(r.verdict, "refuted");
  EXPECT_FALSE(r.sampled_inward);
  bool any = false;
  for (const FaceCheck& f : r.faces) {
    if (f.verdict != "outward") continue;
    any = true;
    ASSERT_EQ(f.outward_point.size(), model.n + model.m);  // (x, u)
    const Eigen::Vector2d x = f.outward_point.head(2);
    const double s = f.upper ? 1 : -1;
    EXPECT_GT(s * (A * x)[f.axis], 0);          // the claim holds at the point
    EXPECT_LE(f.outward_lower, s * (A * x)[f.axis] + 1e-12);
    EXPECT_GE(f.proven_max_outward_upper, f.sampled_max_outward);  // a bound is never below a sample
  }
  EXPECT_TRUE(any);
}

TEST(ContractionRate, LinearSystemIsBracketedAroundTheClosedForm) {
  // A^T P + P A = -I for this pair, so rate = 1 / (2 lambda_max(P)) everywhere.
  Eigen::Matrix2d A, P;
  A << -1, 2, 0, -3;
  P << 0.5, 0.25, 0.25, 1.0 / 3.0;
  const Model model = linear(A, P, 0.4);
  const double exact = 1 / (2 * Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(P).eigenvalues().maxCoeff());
  RateConfig c;
  c.steps = 8;
  c.verify.time_limit = 0;
  c.verify.max_boxes = 4096;
  const RateResult r = bracket_contraction_rate(model, box_region(model), exact, c);
  ASSERT_TRUE(r.have_proven_lower);
  EXPECT_LE(r.proven_lower, exact);
  EXPECT_GE(r.proven_lower, exact - 0.05 * exact);
  ASSERT_FALSE(r.steps.empty());
  // Above the rate the box is proven violated everywhere: rate < that lambda.
  const double above = exact * 1.2;
  const double known = r.proven_lower;
  RateConfig c2 = c;
  c2.steps = 1;
  const RateResult up = bracket_contraction_rate(model, box_region(model), above, c2, &known);
  ASSERT_TRUE(up.have_proven_upper);
  EXPECT_GT(up.proven_upper, exact);
}

TEST(Figures, ZeroContourOfALinearFieldIsTheLine) {
  SliceData s;
  s.a_lo = 0, s.a_hi = 1, s.b_lo = 0, s.b_hi = 1, s.resolution = 20;
  for (int j = 0; j < 20; ++j)
    for (int i = 0; i < 20; ++i) s.r.push_back(s.a_of(i) + 0.5 * s.b_of(j) - 0.6);
  const auto segs = zero_contour(s);
  ASSERT_FALSE(segs.empty());
  for (const auto& g : segs) {
    EXPECT_NEAR(g[0] + 0.5 * g[1], 0.6, 1e-12);  // linear interpolation is exact for a linear r
    EXPECT_NEAR(g[2] + 0.5 * g[3], 0.6, 1e-12);
  }
}

TEST(ReportTable, NumbersAndEscapes) {
  EXPECT_EQ(format_sig(0.056601963), "0.0566");
  EXPECT_EQ(format_sig(-1.5e-5), "-1.5e-05");
  EXPECT_EQ(format_sig(std::numeric_limits<double>::infinity()), "inf");
  EXPECT_EQ(latex_escape("duffing/as_nde 50% & #1"), "duffing/as\\_nde 50\\% \\& \\#1");
  EXPECT_THROW(parse_table_columns("max_r,nope", "--columns"), InputError);
  EXPECT_EQ(parse_table_columns(default_table_columns(), "--columns").size(), 7u);
}

AuditDocument fake_audit(bool verified) {
  AuditDocument d;
  d.file = "fake.json";
  d.name = "fake";
  d.violation_rate = 0.02, d.violation_ci_lo = 0.01, d.violation_ci_hi = 0.03;
  d.r_max = 0.5, d.search_r_max = 0.7;
  d.verified = verified;
  d.region = "box";
  d.certified_fraction = 0.9;
  d.undecided_fraction = 0.1;
  d.r_upper_bound = 2.0;
  return d;
}

TEST(Gate, ThresholdsPassFailAndMissingFiguresAreBadInput) {
  GateThresholds t;
  t.max_violation_rate = 0.05;
  t.max_r = 0.6;  // the search found 0.7 > the sample's 0.5: the gate uses the larger
  t.min_certified_fraction = 0.9;
  const auto checks = run_gate(fake_audit(true), t);
  ASSERT_EQ(checks.size(), 3u);
  EXPECT_TRUE(checks[0].passed);
  EXPECT_FALSE(checks[1].passed);
  EXPECT_EQ(checks[1].value, "0.7");
  EXPECT_TRUE(checks[2].passed);  // >= is inclusive
  EXPECT_THROW(run_gate(fake_audit(false), t), InputError);
  GateThresholds shell;
  shell.max_shell_violation_rate = 0.1;
  EXPECT_THROW(run_gate(fake_audit(true), shell), InputError);
  const AuditDocument d = fake_audit(true);
  const std::string xml = gate_junit({{&d, checks}});
  EXPECT_NE(xml.find("tests=\"3\" failures=\"1\""), std::string::npos);
  EXPECT_NE(xml.find("<failure"), std::string::npos);
}

}  // namespace
}  // namespace asnde

namespace asnde {
namespace {

// The heatmap's colours diverge at r = 0 with a limit for each sign: a small
// violation beside a large negative r is clearly red (issue 22: with one
// symmetric scale r = 0.01 beside r = -5 was almost white), the most negative r
// full blue, the largest positive full red, r = 0 white; ticks have 4 digits.
TEST(Figures, HeatmapColoursDivergeAtZeroWithALimitPerSign) {
  SliceData s;
  s.name_a = "x1";
  s.name_b = "x2";
  s.resolution = 2;
  s.a_lo = 0;
  s.a_hi = 0.123456789;
  s.r = {-5.0, 0.01, 0.0, 0.02};
  const std::string svg = svg_heatmap(s, "t");
  auto fill_of_cell = [&](int k) {
    // The cells are the first rects, row j = 0 first.
    std::size_t at = 0;
    for (int i = 0; i <= k; ++i) at = svg.find("<rect x=", at + 1);
    const std::size_t f = svg.find("fill=\"#", at);
    return svg.substr(f + 6, 7);
  };
  auto rgb = [](const std::string& hex) {
    return std::array<int, 3>{std::stoi(hex.substr(1, 2), nullptr, 16), std::stoi(hex.substr(3, 2), nullptr, 16),
                              std::stoi(hex.substr(5, 2), nullptr, 16)};
  };
  EXPECT_EQ(fill_of_cell(0), "#2166ac");  // r = -5: full blue
  EXPECT_EQ(fill_of_cell(2), "#f7f7f7");  // r = 0: white
  EXPECT_EQ(fill_of_cell(3), "#b2182b");  // r = 0.02, the largest: full red
  const auto small = rgb(fill_of_cell(1));  // r = 0.01: half-way from the tint to full red
  EXPECT_LT(small[1], 150);
  EXPECT_LT(small[2], 150);
  EXPECT_GT(small[0], small[1] + 40);
  EXPECT_NE(svg.find(">0.1235<"), std::string::npos);  // the a axis' last tick, 4 digits
  EXPECT_NE(svg.find(">0.02<"), std::string::npos);    // the bar's positive limit
  EXPECT_NE(svg.find(">-5<"), std::string::npos);      // and its negative one
  const std::string tex = pgf_heatmap(s, "t");
  EXPECT_NE(tex.find("yticklabels={-5,0,$0^+$,0.02}"), std::string::npos);
}

}  // namespace
}  // namespace asnde
