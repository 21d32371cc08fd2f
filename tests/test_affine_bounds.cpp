// Soundness of the affine bounder: the forms contain the exact values at sampled
// points of the box (evaluated at the point's own symbols, which is stronger than
// containing them in the forms' ranges); the eigenvalue, metric and gain bounds
// hold at every sampled point; the scalar operations contain their real results.
#include <gtest/gtest.h>

#include <limits>
#include <random>

#include "tests/bound_checks.hpp"
#include "tests/random_model.hpp"
#include "verify/affine_bounds.hpp"

namespace asnde {
namespace {

// The symbols of z in the box, as Affine::symbol laid them out.
std::vector<double> symbols_at(const Eigen::VectorXd& z, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) {
  std::vector<double> eps(kAffineSymbols, 0.0);
  for (Eigen::Index k = 0; k < z.size(); ++k) {
    if (lo[k] == hi[k]) continue;
    const Affine s = Affine::symbol(lo[k], hi[k], static_cast<int>(k));
    eps[k] = (z[k] - s.c) / s.a[k];
  }
  return eps;
}

// |value - form(eps)| <= e, up to the rounding of this check.
void expect_contains(const Affine& form, const std::vector<double>& eps, double value, const char* what) {
  double lin = form.c, mag = std::fabs(form.c);
  for (int k = 0; k < kAffineSymbols; ++k) lin += form.a[k] * eps[k], mag += std::fabs(form.a[k]);
  const double tol = 1e-12 * (1 + mag + std::fabs(value));
  EXPECT_LE(std::fabs(value - lin), form.e + tol) << what << ": value " << value << " form " << lin << " +- " << form.e;
}

class AffineBounds : public ::testing::TestWithParam<int> {};

TEST_P(AffineBounds, FormsContainSampledResiduals) {
  // Every fresh-symbol mode, and an order reduction that folds most of them.
  const FreshSymbols modes[] = {FreshSymbols::kNone, FreshSymbols::kValues, FreshSymbols::kAll, FreshSymbols::kAll};
  const int mode_index = GetParam() % 4;
  EvalOptions opts;
  opts.bounder.fresh_symbols = modes[mode_index];
  opts.bounder.fresh_symbol_budget = mode_index == 3 ? 5 : 2048;
  const auto spec = testing::all_specs()[static_cast<std::size_t>(GetParam())];
  const Model model = testing::random_model(spec, 9100 + GetParam());
  const ResidualEvaluator eval(model);
  const Box dom = model.domain.joint();
  std::mt19937_64 rng(GetParam());
  std::uniform_real_distribution<double> w(0, 1);
  for (double frac : {1e-5, 1e-3, 0.05, 0.5}) {
    Eigen::VectorXd c(dom.size()), lo, hi;
    for (Eigen::Index i = 0; i < c.size(); ++i) c[i] = dom.lo[i] + w(rng) * (dom.hi[i] - dom.lo[i]);
    lo = c - frac * dom.width();
    hi = c + frac * dom.width();
    const ResidualParts<Affine> p = affine_residual(model, lo, hi, opts);
    const BoxBounds b = affine_box_bounds(model, lo, hi, opts);
    ASSERT_LE(b.r_lower, b.r_upper);
    for (int s = 0; s < 30; ++s) {
      Eigen::VectorXd z(c.size());
      for (Eigen::Index i = 0; i < z.size(); ++i) z[i] = lo[i] + w(rng) * (hi[i] - lo[i]);
      if (s == 0) z = lo;  // a vertex
      const auto eps = symbols_at(z, lo, hi);
      const PointDetail d = eval.detail(z.data());
      const PointSummary ps = eval.summarize(d);
      for (int i = 0; i < model.n; ++i) {
        expect_contains(p.f[i], eps, d.f[i], "f");
        for (int j = 0; j < model.n; ++j) {
          expect_contains(p.A(i, j), eps, d.A(i, j), "A");
          expect_contains(p.M(i, j), eps, d.M(i, j), "M");
          expect_contains(p.Mdot(i, j), eps, d.Mdot(i, j), "Mdot");
          expect_contains(p.S(i, j), eps, d.S(i, j), "S");
          for (int k = 0; k < model.n; ++k) expect_contains(p.dM_dx[k](i, j), eps, d.dM_dx[k](i, j), "dM/dx");
        }
        for (int j = 0; j < model.m; ++j) expect_contains(p.B(i, j), eps, d.B(i, j), "B");
      }
      testing::expect_bounds_hold_at(d, ps, b, "frac " + std::to_string(frac));
    }
  }
}

INSTANTIATE_TEST_SUITE_P(EveryKind, AffineBounds, ::testing::Range(0, static_cast<int>(testing::all_specs().size())));

TEST(AffineBounds, TightenQuadraticallyOnSmallBoxes) {
  // The remainder is second order in the box width: a box 10x smaller gives an
  // overestimate (upper bound minus the centre value) at least 20x smaller.
  testing::RandomModelSpec spec;
  spec.hidden = 16;
  const Model model = testing::random_model(spec, 5);
  const ResidualEvaluator eval(model);
  const Box dom = model.domain.joint();
  const Eigen::VectorXd c = 0.5 * (dom.lo + dom.hi);
  auto gap = [&](double frac) {
    const BoxBounds b = affine_box_bounds(model, c - frac * dom.width(), c + frac * dom.width());
    return b.r_upper - b.r_lower;
  };
  const double g3 = gap(1e-3), g4 = gap(1e-4);
  EXPECT_GT(g3, 0);
  EXPECT_LT(g4, g3 / 5);  // the first-order part shrinks linearly: the gap is O(w)
  const double rem3 = affine_residual(model, c - 1e-3 * dom.width(), c + 1e-3 * dom.width()).S(0, 0).e;
  const double rem4 = affine_residual(model, c - 1e-4 * dom.width(), c + 1e-4 * dom.width()).S(0, 0).e;
  EXPECT_LT(rem4, rem3 / 20);  // the remainder is O(w^2)
}

TEST(AffineBounds, LinearCaseEqualsTheClosedFormToRounding) {
  const testing::LinearCase lc = testing::linear_case();
  const Model& model = lc.model;
  const double r = lc.r;
  const Box dom = model.domain.joint();
  const BoxBounds b = affine_box_bounds(model, dom.lo, dom.hi);
  EXPECT_LE(b.r_lower, r);
  EXPECT_GE(b.r_upper, r);
  EXPECT_LT(b.r_upper - b.r_lower, 1e-13);
  const Eigen::Vector2d em = lc.metric_eigs;
  EXPECT_LE(b.metric_eig_min_lower, em[0]);
  EXPECT_GT(b.metric_eig_min_lower, em[0] - 1e-13);
  EXPECT_GE(b.metric_eig_max_upper, em[1]);
  EXPECT_LT(b.metric_eig_max_upper, em[1] + 1e-13);
}

TEST(AffineScalar, OperationsContainTheirRealResults) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> w(-1, 1);
  auto random_form = [&](double scale) {
    Affine x(scale * g(rng));
    for (int k = 0; k < 4; ++k) x.a[k] = 0.3 * scale * g(rng);
    x.e = 0.01 * std::fabs(g(rng));
    return x;
  };
  auto at = [](const Affine& x, const double* eps, double rem) {
    double v = x.c;
    for (int k = 0; k < kAffineSymbols; ++k) v += x.a[k] * eps[k];
    return v + rem * x.e;
  };
  for (int t = 0; t < 2000; ++t) {
    const Affine x = random_form(t % 3 == 0 ? 5.0 : 1.0), y = random_form(1.0);
    double eps[kAffineSymbols] = {};
    for (int k = 0; k < 4; ++k) eps[k] = w(rng);
    const double rx = w(rng), ry = w(rng);
    const double vx = at(x, eps, rx), vy = at(y, eps, ry);
    const std::vector<double> e(eps, eps + kAffineSymbols);
    expect_contains(x + y, e, vx + vy, "x + y");
    expect_contains(x - y, e, vx - vy, "x - y");
    expect_contains(x * y, e, vx * vy, "x * y");
    expect_contains(sqr(x), e, vx * vx, "x^2");
    expect_contains(scaled(x, 0.7), e, 0.7 * vx, "0.7 x");
    expect_contains(divided(x, 3.0), e, vx / 3.0, "x / 3");
    expect_contains(tanh(x), e, std::tanh(vx), "tanh");
    expect_contains(sigmoid(x), e, 1 / (1 + std::exp(-vx)), "sigmoid");
    expect_contains(softplus(x), e, std::log1p(std::exp(-std::fabs(vx))) + std::max(vx, 0.0), "softplus");
  }
}

// The magnitude-sum kernels: within gamma_n of the long-double sums, for every
// length around the kernels' block sizes, and bit for bit the same whatever the
// data's address (the verifier's results must not depend on where they lie).
TEST(AffineScalar, MagnitudeSumKernelsAreAccurateAndAddressIndependent) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0, 1);
  const Eigen::Index P = 3;
  for (Eigen::Index n : {0, 1, 7, 8, 9, 31, 32, 33, 40, 63, 64, 65, 100, 1100}) {
    std::vector<double> x(static_cast<std::size_t>(P * n + 9)), y(static_cast<std::size_t>(n + 9));
    for (double& v : x) v = g(rng);
    for (double& v : y) v = g(rng);
    const double alpha[P] = {0.3, -1.25, 0.7}, a = 1.5, b = 0.375;
    long double s = 0, sp = 0, sm = 0, sc = 0, mc = 0;
    for (Eigen::Index j = 0; j < n; ++j) {
      const std::size_t i = static_cast<std::size_t>(j);
      s += std::fabs(static_cast<long double>(x[i]));
      sp += std::fabs(static_cast<long double>(a) * x[i] + static_cast<long double>(b) * y[i]);
      sm += std::fabs(static_cast<long double>(a) * x[i] - static_cast<long double>(b) * y[i]);
      long double t = 0, m = 0;
      for (Eigen::Index p = 0; p < P; ++p) {
        t += static_cast<long double>(alpha[p]) * x[static_cast<std::size_t>(p * n + j)];
        m += std::fabs(static_cast<long double>(alpha[p]) * x[static_cast<std::size_t>(p * n + j)]);
      }
      sc += std::fabs(t);
      mc += m;
    }
    const double tol = 4 * static_cast<double>(n + 4) * 0x1p-53;
    const double got = affine_detail::abs_sum(x.data(), n);
    EXPECT_NEAR(got, static_cast<double>(s), tol * static_cast<double>(s)) << "abs_sum, n = " << n;
    double plus = 0, minus = 0;
    affine_detail::polar_abs_sums(x.data(), y.data(), n, a, b, plus, minus);
    EXPECT_NEAR(plus, static_cast<double>(sp), tol * static_cast<double>(sp)) << "polar +, n = " << n;
    EXPECT_NEAR(minus, static_cast<double>(sm), tol * static_cast<double>(sm)) << "polar -, n = " << n;
    const double comb = affine_detail::combination_abs_sum(x.data(), n, alpha, P, n);
    EXPECT_NEAR(comb, static_cast<double>(sc), tol * static_cast<double>(mc)) << "combination, n = " << n;
    // The same data at every offset of a cache line give the same bits.
    for (std::size_t off = 1; off < 9; ++off) {
      std::vector<double> xs(x.size() + off), ys(y.size() + off);
      std::copy(x.begin(), x.end(), xs.begin() + static_cast<std::ptrdiff_t>(off));
      std::copy(y.begin(), y.end(), ys.begin() + static_cast<std::ptrdiff_t>(off));
      EXPECT_EQ(affine_detail::abs_sum(xs.data() + off, n), got) << "n = " << n << ", offset " << off;
      double p2 = 0, m2 = 0;
      affine_detail::polar_abs_sums(xs.data() + off, ys.data() + off, n, a, b, p2, m2);
      EXPECT_EQ(p2, plus);
      EXPECT_EQ(m2, minus);
      EXPECT_EQ(affine_detail::combination_abs_sum(xs.data() + off, n, alpha, P, n), comb);
    }
  }
}

// The bilinear part's scalar end without intervals gives the bits of the
// interval reference, over magnitudes from subnormal to near overflow, zeros and
// remainders of infinity included.
TEST(AffineScalar, BilinearScalarEndMatchesTheIntervalReference) {
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> mant(0.5, 1.0);
  std::uniform_int_distribution<int> expo(-1074, 1023), pick(0, 9);
  const double specials[] = {0.0, std::numeric_limits<double>::denorm_min(), 1e-300, 1.0, 3.5, 1e300,
                             std::numeric_limits<double>::max(), std::numeric_limits<double>::infinity()};
  auto value = [&]() {
    const int p = pick(rng);
    if (p < 2) return specials[static_cast<std::size_t>(rng() % 8)];
    if (p < 5) return std::ldexp(mant(rng), expo(rng));
    return std::ldexp(mant(rng), expo(rng) / 8);  // mostly moderate magnitudes
  };
  auto same = [](double x, double y) { return (std::isnan(x) && std::isnan(y)) || x == y; };
  int compared = 0;
  for (int t = 0; t < 200000; ++t) {
    const double sx = value(), sy = value(), ex = value(), ey = value();
    const double a = sy + ey, b = sx + ex;
    if (!(a > 0) || !(b > 0)) continue;
    const double plus = value(), minus = value(), g = std::ldexp(mant(rng), -40 - static_cast<int>(rng() % 10));
    const affine_detail::Bilinear f = affine_detail::bilinear_from_sums(plus, minus, a, b, sx, sy, ex, ey, g);
    const affine_detail::Bilinear r =
        affine_detail::bilinear_from_sums_intervals(plus, minus, a, b, sx, sy, ex, ey, g);
    ASSERT_TRUE(same(f.mid, r.mid) && same(f.rad, r.rad))
        << "plus " << plus << " minus " << minus << " sx " << sx << " sy " << sy << " ex " << ex << " ey " << ey
        << ": mid " << f.mid << " vs " << r.mid << ", rad " << f.rad << " vs " << r.rad;
    ++compared;
  }
  EXPECT_GT(compared, 150000);
}

}  // namespace
}  // namespace asnde

namespace asnde {
namespace {

// A metric network output that is exactly zero (a diagonal L, or a pruned
// output): its forms carry only rounding terms near 1e-301, whose products
// made the polarization's 4 a b underflow to 0 and every bound NaN or inf
// (issue 21, part 6). Now the bounds are finite, as tight as with 1e-12 in its
// place, and hold at sampled points.
TEST(AffineBounds, ZeroMetricOutputGivesFiniteBoundsThatHold) {
  for (MetricKind kind : {MetricKind::kNetwork, MetricKind::kNetworkFull}) {
    testing::RandomModelSpec spec;
    spec.metric = kind;
    Model model = testing::random_model(spec, 4242);
    Layer& out = model.metric.net.layers.back();
    out.weight.row(1).setZero();
    out.bias[1] = 0;
    Model tiny = model;
    tiny.metric.net.layers.back().bias[1] = 1e-12;
    const ResidualEvaluator eval(model);
    const Box dom = model.domain.joint();
    const Eigen::VectorXd c = dom.center(), h = 0.01 * dom.width();
    const Eigen::VectorXd lo = c - h, hi = c + h;
    for (bool order2 : {true, false}) {
      EvalOptions opts;
      opts.bounder.second_order = order2;
      const BoxBounds b = LongBoxForms(model, lo, hi, opts).bounds();
      const BoxBounds t = LongBoxForms(tiny, lo, hi, opts).bounds();
      ASSERT_TRUE(std::isfinite(b.r_upper) && std::isfinite(b.r_lower)) << metric_kind_name(kind);
      ASSERT_TRUE(std::isfinite(b.metric_eig_min_lower) && std::isfinite(b.metric_eig_max_upper));
      EXPECT_LE(b.r_upper - b.r_lower, 1.5 * (t.r_upper - t.r_lower) + 1e-9) << metric_kind_name(kind);
      const BoxBounds f = affine_box_bounds(model, lo, hi, opts);
      ASSERT_TRUE(std::isfinite(f.r_upper)) << metric_kind_name(kind);
      std::mt19937_64 rng(5);
      std::uniform_real_distribution<double> w(0, 1);
      for (int s = 0; s < 20; ++s) {
        Eigen::VectorXd z(lo.size());
        for (Eigen::Index i = 0; i < z.size(); ++i) z[i] = lo[i] + w(rng) * (hi[i] - lo[i]);
        const PointDetail d = eval.detail(z.data());
        testing::expect_bounds_hold_at(d, eval.summarize(d), b, metric_kind_name(kind));
        testing::expect_bounds_hold_at(d, eval.summarize(d), f, metric_kind_name(kind));
      }
    }
  }
}

// The bilinear part of two forms of magnitude 1e-301 (4 a b would underflow)
// and of 1e-300 by 1e300 (a b would be fine, a or b alone extreme): finite, and
// it contains the products of the forms' extreme points.
TEST(AffineScalar, BilinearPartOfTinyAndHugeFactorsIsFinite) {
  for (const auto& [sxv, syv] : {std::pair{1e-301, 1e-301}, std::pair{1e-300, 1e300}, std::pair{5e-324, 1.0}}) {
    const double x[2] = {sxv, -0.5 * sxv}, y[2] = {syv, 0.25 * syv};
    const double sx = 1.5 * sxv, sy = 1.25 * syv;
    const affine_detail::Bilinear b = affine_detail::bilinear_part(x, y, 2, 0, 0, sx, sy, 0, 0, 2);
    ASSERT_TRUE(std::isfinite(b.mid) && std::isfinite(b.rad)) << sxv << " " << syv;
    // The product at the vertices eps = (+-1, +-1), in long double.
    for (int e0 : {-1, 1})
      for (int e1 : {-1, 1}) {
        const long double p = (static_cast<long double>(x[0]) * e0 + static_cast<long double>(x[1]) * e1) *
                              (static_cast<long double>(y[0]) * e0 + static_cast<long double>(y[1]) * e1);
        EXPECT_LE(static_cast<long double>(b.mid) - b.rad, p) << sxv << " " << syv;
        EXPECT_GE(static_cast<long double>(b.mid) + b.rad, p) << sxv << " " << syv;
      }
  }
}

}  // namespace
}  // namespace asnde
