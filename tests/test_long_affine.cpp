// Soundness of the long-form affine bounder (fresh symbols carried through the
// residual): the scalar operations contain their real results; at sampled points
// every form of the residual, and every random linear combination of them built
// with the forms' own arithmetic, contains the exact value for some value of the
// fresh symbols (a combination would exclude it if two quantities had wrongly
// been given one symbol); the eigenvalue, metric and gain bounds hold at every
// sampled point, with udot a symbol and with udot at the vertices; the 2 x 2
// eigenvalue bound equals the maximum over the symbols'
// vertices to within its tolerance.
#include <gtest/gtest.h>

#include <limits>
#include <random>
#include <string>

#include "tests/bound_checks.hpp"
#include "tests/random_model.hpp"
#include "models/checkpoint.hpp"
#include "verify/affine_bounds.hpp"
#include "verify/affine_bounds_detail.hpp"
#include "verify/long_affine.hpp"

namespace asnde {
namespace {

using testing::expect_contains;
using testing::symbols_at;

// A random sub-cube [a, b] of [-1, 1]^d as eps_k = mid_k + half_k eta_k (half
// outward): trial t makes coordinate t % 7 a point and leaves t % 11 whole.
void random_sub_cube(std::mt19937_64& rng, int t, std::size_t d, std::vector<double>& mid, std::vector<double>& half) {
  std::uniform_real_distribution<double> w(-1, 1);
  mid.assign(d, 0.0);
  half.assign(d, 0.0);
  for (std::size_t k = 0; k < d; ++k) {
    double a = w(rng), b = w(rng);
    if (a > b) std::swap(a, b);
    if (static_cast<std::size_t>(t % 7) == k) a = b;           // a point
    if (static_cast<std::size_t>(t % 11) == k) a = -1, b = 1;  // untouched
    mid[k] = 0.5 * a + 0.5 * b;
    half[k] = std::max((Interval(b) - Interval(mid[k])).hi(), (Interval(mid[k]) - Interval(a)).hi());
  }
}

TEST(LongAffineScalar, OperationsContainTheirRealResults) {
  std::mt19937_64 rng(21);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> w(-1, 1);
  auto random_form = [&](double scale, std::size_t len) {
    LongAffine x(scale * g(rng));
    x.a.resize(len);
    for (double& v : x.a) v = 0.1 * scale * g(rng);
    x.e = 0.01 * std::fabs(g(rng));
    return x;
  };
  auto at = [](const LongAffine& x, const std::vector<double>& eps, double rem) {
    double v = x.c;
    for (std::size_t k = 0; k < x.a.size(); ++k) v += x.a[k] * eps[k];
    return v + rem * x.e;
  };
  for (int t = 0; t < 2000; ++t) {
    // Mismatched lengths: symbols beyond a form's stored ones are 0 in it.
    const LongAffine x = random_form(t % 3 == 0 ? 5.0 : 1.0, 40), y = random_form(1.0, t % 2 ? 7 : 60);
    std::vector<double> eps(60);
    for (double& v : eps) v = w(rng);
    const double vx = at(x, eps, w(rng)), vy = at(y, eps, w(rng));
    // Every symbol is known here: check against the full form.
    auto check = [&](const LongAffine& f, double value, const char* what) {
      double lin = f.c, mag = std::fabs(f.c);
      for (std::size_t k = 0; k < f.a.size(); ++k) lin += f.a[k] * eps[k], mag += std::fabs(f.a[k]);
      EXPECT_LE(std::fabs(value - lin), f.e + 1e-12 * (1 + mag + std::fabs(value))) << what;
    };
    check(x + y, vx + vy, "x + y");
    check(x - y, vx - vy, "x - y");
    check(x * y, vx * vy, "x * y");
    check(scaled(x, 0.7), 0.7 * vx, "0.7 x");
    check(divided(x, 3.0), vx / 3.0, "x / 3");
    check(tanh(x), std::tanh(vx), "tanh");
    check(sigmoid(x), 1 / (1 + std::exp(-vx)), "sigmoid");
    check(softplus(x), std::log1p(std::exp(-std::fabs(vx))) + std::max(vx, 0.0), "softplus");
    check(LongAffine(2.0) * y, 2.0 * vy, "constant * y");
    const double th = std::tanh(vx), sg = 1 / (1 + std::exp(-vx));
    check(affine_detail::activation_form<affine_detail::TanhSlopeFns>(x), 1 - th * th, "tanh' directly");
    check(affine_detail::activation_form<affine_detail::SigmoidSlopeFns>(x), sg * (1 - sg), "sigmoid' directly");
  }
}

// x * y on forms over 5 symbols whose sign patterns agree (y = x), are opposite
// (y = -x), nearly agree, or are independent: the product holds at every vertex
// of the symbols and remainders and at random points, its remainder is never
// wider than the radius product it replaced, and where the patterns agree the
// bilinear part is nearly one-sided (about half as wide).
template <class Form>
void check_products_by_polarization(Form (*make)(double, const double*, double)) {
  constexpr int d = 5;
  std::mt19937_64 rng(33);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> w(-1, 1);
  int narrower = 0;
  for (int t = 0; t < 400; ++t) {
    double xa[d], ya[d];
    for (int k = 0; k < d; ++k) xa[k] = g(rng);
    const int kind = t % 4;
    for (int k = 0; k < d; ++k)
      ya[k] = kind == 0 ? xa[k] : kind == 1 ? -xa[k] : kind == 2 ? xa[k] + 0.2 * g(rng) : g(rng);
    const double xe = t % 5 == 0 ? 0.0 : 0.1 * std::fabs(g(rng)), ye = kind == 0 ? xe : 0.1 * std::fabs(g(rng));
    const double xc = 2 * g(rng), yc = kind == 0 ? xc : 2 * g(rng);
    const Form x = make(xc, xa, xe), y = make(yc, ya, ye);
    const Form p = x * y;
    double sx = 0, sy = 0;
    for (int k = 0; k < d; ++k) sx += std::fabs(xa[k]), sy += std::fabs(ya[k]);
    const double old = std::fabs(xc) * ye + std::fabs(yc) * xe + (sx + xe) * (sy + ye);
    EXPECT_LE(p.e, old * (1 + 1e-10)) << "wider than the radius product, case " << t;
    if (p.e < 0.9 * old) ++narrower;
    if (kind == 0) {
      // The two remainders are independent: the bilinear part lies in [-xe^2, (sx + xe)^2].
      EXPECT_LE(p.e, 2 * std::fabs(xc) * xe + 0.5 * ((sx + xe) * (sx + xe) + xe * xe) * (1 + 1e-10)) << t;
    }
    auto holds = [&](const double* eps, double rx, double ry) {
      double vx = xc + rx * xe, vy = yc + ry * ye, lin = p.c, mag = std::fabs(p.c);
      for (int k = 0; k < d; ++k) vx += xa[k] * eps[k], vy += ya[k] * eps[k];
      if (kind == 0) vy = vx;  // the same quantity, the same remainder
      for (int k = 0; k < d; ++k) lin += p.a[k] * eps[k], mag += std::fabs(p.a[k]);
      const double v = vx * vy;
      EXPECT_LE(std::fabs(v - lin), p.e + 1e-13 * (1 + mag + std::fabs(v))) << "case " << t << ": value " << v;
    };
    double eps[d];
    for (int vtx = 0; vtx < (1 << (d + 2)); ++vtx) {
      for (int k = 0; k < d; ++k) eps[k] = (vtx >> k) & 1 ? 1.0 : -1.0;
      holds(eps, (vtx >> d) & 1 ? 1.0 : -1.0, (vtx >> (d + 1)) & 1 ? 1.0 : -1.0);
    }
    for (int s = 0; s < 100; ++s) {
      for (double& v : eps) v = w(rng);
      holds(eps, w(rng), w(rng));
    }
  }
  EXPECT_GT(narrower, 200) << "polarization should narrow most of these products";
}

TEST(LongAffineScalar, ProductsBoundTheirBilinearPartByPolarization) {
  check_products_by_polarization<LongAffine>([](double c, const double* a, double e) {
    LongAffine x(c);
    x.a.assign(a, a + 5);
    x.e = e;
    return x;
  });
  check_products_by_polarization<Affine>([](double c, const double* a, double e) {
    Affine x(c);
    std::copy(a, a + 5, x.a);
    x.e = e;
    return x;
  });
}

// multiply_into skips the first-order bilinear bound where the second-order one
// is below bilinear_radius_floor; that keeps its result bit for bit only if the
// floor never exceeds the first-order radius. Random pairs of forms (lengths that
// differ, so that one has a tail; coefficients over 12 decades, remainders from 0)
// and the pairs that attain it, (1, 1) x (1, -1) scaled: the floor lies below
// the radius, and on those pairs within 1e-9 of it (a larger factor fails).
TEST(LongAffineScalar, FirstOrderBilinearRadiusIsAtLeastItsFloor) {
  std::mt19937_64 rng(29);
  std::uniform_real_distribution<double> w(-1, 1), mag(-6, 6);
  std::uniform_int_distribution<int> len(1, 300);
  auto radius = [](const LongAffine& x, const LongAffine& y) {
    const std::size_t common = std::min(x.a.size(), y.a.size());
    return affine_detail::bilinear_part(x.a.data(), y.a.data(), static_cast<Eigen::Index>(common),
                                        x.linear_radius_from(common), y.linear_radius_from(common),
                                        x.linear_radius(), y.linear_radius(), x.e, y.e,
                                        std::max(x.a.size(), y.a.size()) + 2)
        .rad;
  };
  auto floor_of = [](const LongAffine& x, const LongAffine& y) {
    return affine_detail::bilinear_radius_floor(x.linear_radius(), y.linear_radius(), x.e, y.e);
  };
  double closest = std::numeric_limits<double>::infinity();
  for (int t = 0; t < 20000; ++t) {
    LongAffine x, y;
    for (LongAffine* f : {&x, &y}) {
      f->a.resize(static_cast<std::size_t>(len(rng)));
      const double scale = std::pow(10.0, mag(rng));
      for (double& v : f->a) v = (t % 5 == 0 && rng() % 2 ? 0.0 : scale * w(rng));
      f->e = t % 3 == 0 ? 0.0 : scale * std::fabs(w(rng)) * (t % 7 == 0 ? 100 : 0.01);
    }
    const double rad = radius(x, y), floor = floor_of(x, y);
    ASSERT_GE(rad, floor) << "trial " << t;
    closest = std::min(closest, rad / floor);
  }
  EXPECT_GT(closest, 1.0);
  for (double s : {1.0, 3.0e-7, 7.5e5}) {
    LongAffine x, y;
    x.a = {s, s};
    y.a = {1, -1};
    const double rad = radius(x, y), floor = floor_of(x, y);
    EXPECT_GE(rad, floor);
    EXPECT_LE(rad, floor * (1 + 1e-9)) << "scale " << s;
  }
}

// A chain of tanh neurons on one input: the tangent of its second layer is the
// product of a slope and a tangent that both follow the input, whose bilinear
// part is one-sided and shifts the centre. The tangent's form holds the exact
// derivative at dense points of the input range (its ends included).
TEST(LongBounds, ChainTangentsHoldTheDerivativeAtDensePoints) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0, 1);
  for (int t = 0; t < 200; ++t) {
    Network net;
    net.inputs = NetworkInputs::kX;
    net.input_mean = Eigen::VectorXd::Zero(1);
    net.input_std = Eigen::VectorXd::Ones(1);
    double w[3], b[3];
    for (int l = 0; l < 3; ++l) {
      w[l] = 1.5 * g(rng);
      b[l] = 0.5 * g(rng);
      Layer layer;
      layer.weight = Eigen::MatrixXd::Constant(1, 1, w[l]);
      layer.bias = Eigen::VectorXd::Constant(1, b[l]);
      layer.activation = l == 2 ? Activation::kIdentity : Activation::kTanh;
      net.layers.push_back(layer);
    }
    net.output_scale = Eigen::VectorXd::Ones(1);
    net.output_offset = Eigen::VectorXd::Zero(1);
    const double lo = g(rng), hi = lo + 0.05 + std::fabs(g(rng));
    Vec<LongAffine> v(1);
    v[0] = LongAffine(Affine::symbol(lo, hi, 0));
    const Mat<LongAffine> dv = Mat<LongAffine>::Identity(1, 1);
    set_next_long_symbol(1);
    Vec<LongAffine> y;
    Mat<LongAffine> dy;
    net.forward<LongAffine>(v, dv, y, dy);
    for (int s = 0; s <= 2000; ++s) {
      const double x = lo + (hi - lo) * s / 2000.0;
      const double p1 = w[0] * x + b[0], t1 = std::tanh(p1);
      const double p2 = w[1] * t1 + b[1], t2 = std::tanh(p2);
      const double deriv = w[2] * (1 - t2 * t2) * w[1] * (1 - t1 * t1) * w[0];
      const std::vector<double> eps = {(x - v[0].c) / v[0].a[0]};
      expect_contains(y[0], eps, w[2] * t2 + b[2], "chain value");
      expect_contains(dy(0, 0), eps, deriv, "chain tangent");
    }
  }
}

class LongBounds : public ::testing::TestWithParam<int> {};

TEST_P(LongBounds, FormsAndTheirCombinationsContainSampledResiduals) {
  const FreshSymbols modes[] = {FreshSymbols::kNone, FreshSymbols::kValues, FreshSymbols::kAll, FreshSymbols::kAll};
  const int mode_index = GetParam() % 4;
  EvalOptions opts;
  opts.bounder.fresh_symbols = modes[mode_index];
  opts.bounder.fresh_symbol_budget = mode_index == 3 ? 5 : 2048;
  const auto spec = testing::all_specs()[static_cast<std::size_t>(GetParam())];
  const Model model = testing::random_model(spec, 9300 + GetParam());
  const ResidualEvaluator eval(model);
  const Box dom = model.domain.joint();
  std::mt19937_64 rng(100 + GetParam());
  std::uniform_real_distribution<double> w(0, 1);
  std::normal_distribution<double> g(0, 1);
  for (double frac : {1e-5, 1e-3, 0.05, 0.5}) {
    Eigen::VectorXd c(dom.size());
    for (Eigen::Index i = 0; i < c.size(); ++i) c[i] = dom.lo[i] + w(rng) * (dom.hi[i] - dom.lo[i]);
    const Eigen::VectorXd lo = c - frac * dom.width(), hi = c + frac * dom.width();
    const ResidualParts<LongAffine> p = long_affine_residual(model, lo, hi, opts);
    const BoxBounds b = long_affine_box_bounds_from(model, p);
    ASSERT_LE(b.r_lower, b.r_upper);
    // udot at the vertices (the branch and bound's bounder), with the splitter's score.
    Eigen::VectorXd score;
    const BoxBounds bv = long_affine_box_bounds(model, lo, hi, opts, &score);
    ASSERT_LE(bv.r_lower, bv.r_upper);
    ASSERT_EQ(score.size(), lo.size());
    // Random combinations: fixed per box, applied to the forms and to each point's values.
    std::vector<const LongAffine*> forms;
    auto add = [&](const Mat<LongAffine>& X) {
      for (Eigen::Index i = 0; i < X.size(); ++i) forms.push_back(&X(i));
    };
    for (Eigen::Index i = 0; i < p.f.size(); ++i) forms.push_back(&p.f[i]);
    add(p.A), add(p.B), add(p.M), add(p.Mdot), add(p.S);
    for (const auto& X : p.dM_dx) add(X);
    for (const auto& X : p.dM_du) add(X);
    std::vector<std::vector<double>> lambdas(6, std::vector<double>(forms.size()));
    std::vector<LongAffine> combos;
    for (auto& l : lambdas) {
      LongAffine sum(0.0);
      for (std::size_t j = 0; j < forms.size(); ++j) sum += scaled(*forms[j], l[j] = g(rng));
      combos.push_back(sum);
    }
    for (int s = 0; s < 30; ++s) {
      Eigen::VectorXd z(c.size());
      for (Eigen::Index i = 0; i < z.size(); ++i) z[i] = lo[i] + w(rng) * (hi[i] - lo[i]);
      if (s == 0) z = lo;
      const auto eps = symbols_at(z, lo, hi);
      const PointDetail d = eval.detail(z.data());
      const PointSummary ps = eval.summarize(d);
      std::vector<double> values;
      for (Eigen::Index i = 0; i < d.f.size(); ++i) values.push_back(d.f[i]);
      auto vals = [&](const Eigen::MatrixXd& X) {
        for (Eigen::Index i = 0; i < X.size(); ++i) values.push_back(X(i));
      };
      vals(d.A), vals(d.B), vals(d.M), vals(d.Mdot), vals(d.S);
      for (const auto& X : d.dM_dx) vals(X);
      for (const auto& X : d.dM_du) vals(X);
      ASSERT_EQ(values.size(), forms.size());
      for (std::size_t j = 0; j < forms.size(); ++j) expect_contains(*forms[j], eps, values[j], "entry");
      for (std::size_t q = 0; q < combos.size(); ++q) {
        double v = 0;
        for (std::size_t j = 0; j < forms.size(); ++j) v += lambdas[q][j] * values[j];
        expect_contains(combos[q], eps, v, "combination");
      }
      const std::string where = "frac " + std::to_string(frac);
      testing::expect_bounds_hold_at(d, ps, b, where + ", udot a symbol");
      testing::expect_bounds_hold_at(d, ps, bv, where + ", udot at the vertices");
    }
  }
}

INSTANTIATE_TEST_SUITE_P(EveryKind, LongBounds, ::testing::Range(0, static_cast<int>(testing::all_specs().size())));

TEST(LongBounds, EachPassAndEachTangentGroupHasSymbolsOfItsOwn) {
  // The layout the consistency of the symbols rests on: inputs first; each
  // network pass's fresh symbols after the previous pass's; within a pass, the
  // activations' symbols (shared by the values and every tangent), then each
  // tangent group's own. Two tangents may share only inputs and activations.
  testing::RandomModelSpec spec;
  spec.hidden = 5;
  const Model model = testing::random_model(spec, 4);
  const Network& net = model.f.net;
  const Eigen::Index k = net.input_width();
  Vec<LongAffine> v(k);
  for (Eigen::Index i = 0; i < k; ++i) v[i] = LongAffine(Affine::symbol(-0.5, 0.7, static_cast<int>(i)));
  const Mat<LongAffine> dv = Mat<LongAffine>::Identity(k, k);
  const std::size_t first = 6;
  set_next_long_symbol(first);
  Vec<LongAffine> y1, y2;
  Mat<LongAffine> d1, d2;
  net.forward<LongAffine>(v, dv, y1, d1);
  const std::size_t mid = next_long_symbol();
  net.forward<LongAffine>(v, dv, y2, d2);
  const std::size_t end = next_long_symbol();
  const std::size_t per_pass = mid - first;
  ASSERT_EQ(end - mid, per_pass);
  // Fresh-all with 2 tanh layers of 5: 10 activation symbols and 10 per tangent.
  ASSERT_EQ(per_pass, 10 + static_cast<std::size_t>(k) * 10);
  auto used = [](const LongAffine& x, std::size_t from, std::size_t to) {
    for (std::size_t j = from; j < to; ++j)
      if (x.coef(j) != 0) return true;
    return false;
  };
  for (Eigen::Index o = 0; o < y1.size(); ++o) {
    EXPECT_FALSE(used(y1[o], static_cast<std::size_t>(k), first));
    EXPECT_FALSE(used(y1[o], first + 10, end));
    EXPECT_TRUE(used(y1[o], first, first + 10));
    EXPECT_FALSE(used(y2[o], first, mid));
    EXPECT_TRUE(used(y2[o], mid, mid + 10));
    for (Eigen::Index q = 0; q < k; ++q) {
      const std::size_t own = first + 10 + static_cast<std::size_t>(q) * 10;
      EXPECT_TRUE(used(d1(o, q), own, own + 10)) << q;
      EXPECT_FALSE(used(d1(o, q), first + 10, own)) << q;
      EXPECT_FALSE(used(d1(o, q), own + 10, end)) << q;
      EXPECT_FALSE(used(d2(o, q), first, mid)) << q;
    }
  }
}

TEST(LongBounds, TwoByTwoUpperBoundIsTheVertexMaximumToItsTolerance) {
  // S = S_c + sum_k a_k eps_k + D, |D_ab| <= e_ab: lambda_max is convex in (eps, D),
  // so its maximum over the set is at a vertex; enumerate them all.
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g(0, 1);
  for (int t = 0; t < 300; ++t) {
    const int K = 1 + t % 7;
    Mat<LongAffine> S(2, 2);
    for (int p = 0; p < 3; ++p) {
      LongAffine x(g(rng));
      x.a.resize(static_cast<std::size_t>(K));
      for (double& v : x.a) v = 0.3 * g(rng);
      x.e = t % 4 == 0 ? 0.0 : 0.05 * std::fabs(g(rng));
      (p == 0 ? S(0, 0) : p == 1 ? S(0, 1) : S(1, 1)) = x;
    }
    S(1, 0) = S(0, 1);
    double lower = 0, upper = 0;
    long_lambda_max_bounds(S, 0, lower, upper);
    double worst = -1e300, least = 1e300;
    for (int mask = 0; mask < (1 << (K + 3)); ++mask) {
      Eigen::Matrix2d X;
      auto val = [&](const LongAffine& x, int dbit) {
        double v = x.c;
        for (int k = 0; k < K; ++k) v += ((mask >> k) & 1 ? 1 : -1) * x.a[static_cast<std::size_t>(k)];
        return v + ((mask >> (K + dbit)) & 1 ? 1 : -1) * x.e;
      };
      X(0, 0) = val(S(0, 0), 0);
      X(0, 1) = X(1, 0) = val(S(0, 1), 1);
      X(1, 1) = val(S(1, 1), 2);
      const double lm = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(X).eigenvalues()[1];
      worst = std::max(worst, lm);
      least = std::min(least, lm);
    }
    EXPECT_GE(upper, worst - 1e-12 * (1 + std::fabs(worst))) << t;
    EXPECT_LE(upper, worst + 1.1e-3 * std::fabs(worst) + 1e-6) << t;
    EXPECT_LE(lower, least + 1e-12 * (1 + std::fabs(least))) << t;
  }
}

TEST(LongBounds, LinearCaseEqualsTheClosedFormToRounding) {
  const testing::LinearCase lc = testing::linear_case();
  const Model& model = lc.model;
  const double r = lc.r;
  const Eigen::Vector2d em = lc.metric_eigs;
  const Box dom = model.domain.joint();
  const BoxBounds b = long_affine_box_bounds_from(model, long_affine_residual(model, dom.lo, dom.hi));
  EXPECT_LE(b.r_lower, r);
  EXPECT_GE(b.r_upper, r);
  EXPECT_LT(b.r_upper - b.r_lower, 1e-8 * (1 + std::fabs(r)));
  EXPECT_LE(b.metric_eig_min_lower, em[0]);
  EXPECT_GT(b.metric_eig_min_lower, em[0] - 1e-8);
  EXPECT_GE(b.metric_eig_max_upper, em[1]);
  EXPECT_LT(b.metric_eig_max_upper, em[1] + 1e-8);
}

TEST(LongBounds, CarryingIsTighterThanFoldingOnATrainedSizeNetwork) {
  // The point of carrying the fresh symbols: on a box of a wide network the
  // upper bound of r is well below the folded one.
  testing::RandomModelSpec spec;
  spec.hidden = 32;
  spec.depth = 3;
  const Model model = testing::random_model(spec, 12);
  const Box dom = model.domain.joint();
  const Eigen::VectorXd c = 0.5 * (dom.lo + dom.hi);
  const Eigen::VectorXd lo = c - 0.01 * dom.width(), hi = c + 0.01 * dom.width();
  const BoxBounds folded = affine_box_bounds(model, lo, hi);
  const BoxBounds carried = long_affine_box_bounds_from(model, long_affine_residual(model, lo, hi));
  const ResidualEvaluator eval(model);
  const double rc = eval.summarize(eval.detail(c.data())).r;
  EXPECT_LT(carried.r_upper - rc, 0.8 * (folded.r_upper - rc));
  EXPECT_GT(carried.r_lower, folded.r_lower - 1e-12);
}

}  // namespace
}  // namespace asnde

namespace asnde {
namespace {

// udot pieces (long_affine_box_bounds with a piece request): on boxes where r
// changes sign across the udot range (lambda shifted so that it does at the box's
// centre), the pieces partition the udot range in order, at least one is decided,
// every piece's bounds hold at points sampled in it, and each decided piece is
// decided again when it is bounded as a box of its own (what recheck does).
TEST(UdotVertices, AVertexLayoutIsTheLayoutOfSAtTheVertexBitForBit) {
  // The vertex bounder lays S + sum_j v_j dM/du_j out for quadratic forms
  // without making that matrix; the layout must be the one made from it.
  for (const char* name : {"cartpole-asnde-adaptive", "pmsm-asnde-adaptive"}) {
    const Model model = load_checkpoint(std::string(ASNDE_EXAMPLES_DIR) + "/trained/" + name + ".json");
    const Box dom = model.domain.joint();
    const int n = model.n, m = model.m;
    for (double frac : {0.5, 1.0 / 16}) {
      const Eigen::VectorXd c = dom.center(), h = frac * 0.5 * (dom.hi - dom.lo);
      Eigen::VectorXd lo = c - h, hi = c + h;
      EvalOptions o;
      o.drop_dMdu_udot = true;
      const ResidualParts<LongAffine> p = long_affine_residual(model, lo, hi, o);
      const UdotVertexBounder V(p, n, m);
      for (unsigned mask = 0; mask < (1u << m); ++mask) {
        std::vector<double> v(static_cast<std::size_t>(m)), scale(static_cast<std::size_t>(m));
        for (int j = 0; j < m; ++j) {
          v[static_cast<std::size_t>(j)] = (mask >> j) & 1u ? hi[n + m + j] : lo[n + m + j];
          scale[static_cast<std::size_t>(j)] = p.udot_sign * v[static_cast<std::size_t>(j)];
        }
        const QuadForms A(V.at(v)), B(p.S, p.dM_du, scale.data());
        ASSERT_EQ(A.K, B.K) << name;
        EXPECT_TRUE(A.coef == B.coef) << name << " vertex " << mask;
        EXPECT_TRUE(A.centre == B.centre) << name << " vertex " << mask;
        EXPECT_TRUE(A.rem == B.rem) << name << " vertex " << mask;
        EXPECT_TRUE(A.absum == B.absum) << name << " vertex " << mask;
        EXPECT_EQ(A.finite, B.finite);
        EXPECT_EQ(A.norm_bound, B.norm_bound);
        EXPECT_EQ(A.spread, B.spread);
        EXPECT_EQ(A.deviation_bound, B.deviation_bound);
        EXPECT_GT(B.K, n + 2 * m);  // the networks' fresh symbols are there
      }
    }
  }
}

TEST(UdotPieces, PartitionTheRangeHoldAtSamplesAndDecideAgainAsBoxes) {
  int boxes_with_pieces = 0, decided_pieces = 0;
  const auto specs = testing::all_specs();
  for (std::size_t si = 0; si < specs.size(); ++si) {
    const auto& spec = specs[si];
    if (spec.metric_inputs != NetworkInputs::kXU ||
        !(spec.metric == MetricKind::kNetwork || spec.metric == MetricKind::kNetworkFull))
      continue;
    Model model = testing::random_model(spec, 5100 + static_cast<int>(si));
    const Box dom = model.domain.joint();
    const int n = model.n, m = model.m;
    std::mt19937_64 rng(700 + si);
    std::uniform_real_distribution<double> w(0, 1);
    for (double frac : {0.002, 0.02, 0.1})
      for (int rep = 0; rep < 4; ++rep) {
        Eigen::VectorXd c(dom.size());
        for (Eigen::Index i = 0; i < c.size(); ++i) c[i] = dom.lo[i] + w(rng) * (dom.hi[i] - dom.lo[i]);
        Eigen::VectorXd lo = c - frac * dom.width(), hi = c + frac * dom.width();
        for (int j = 0; j < m; ++j) lo[n + m + j] = dom.lo[n + m + j], hi[n + m + j] = dom.hi[n + m + j];
        // Shift lambda so that r at the centre is about 0 halfway along udot_0.
        {
          const ResidualEvaluator eval(model);
          Eigen::VectorXd za = c, zb = c;
          za[n + m] = lo[n + m];
          zb[n + m] = hi[n + m];
          const PointSummary a = eval.summarize(eval.detail(za.data())), b = eval.summarize(eval.detail(zb.data()));
          model.lambda -= 0.25 * (a.r + b.r) / a.metric_eig_max;
        }
        const ResidualEvaluator eval(model);
        std::vector<UdotPiece> pieces;
        const Eigen::VectorXd min_width = 1e-9 * dom.width();
        const BoxBounds box = long_affine_box_bounds(model, lo, hi, {}, nullptr, {&pieces, min_width});
        if (pieces.empty()) continue;
        ++boxes_with_pieces;
        EXPECT_FALSE(box.r_upper <= 0 || box.r_lower > 0) << "pieces of a decided box";
        const int axis = pieces.front().axis;
        const Eigen::Index k = n + m + axis;
        EXPECT_EQ(pieces.front().lo, lo[k]);
        EXPECT_EQ(pieces.back().hi, hi[k]);
        bool any = false;
        for (std::size_t q = 0; q < pieces.size(); ++q) {
          const UdotPiece& p = pieces[q];
          EXPECT_EQ(p.axis, axis);
          EXPECT_LT(p.lo, p.hi);
          if (q > 0) {
            EXPECT_EQ(p.lo, pieces[q - 1].hi);
          }
          Eigen::VectorXd plo = lo, phi = hi;
          plo[k] = p.lo;
          phi[k] = p.hi;
          const BoxBounds again = long_affine_box_bounds(model, plo, phi);
          if (p.bounds.r_upper <= 0) {
            any = true;
            ++decided_pieces;
            EXPECT_LE(again.r_upper, 0) << "a certified piece is not certified as a box";
          }
          if (p.bounds.r_lower > 0) {
            any = true;
            ++decided_pieces;
            EXPECT_GT(again.r_lower, 0) << "a violated piece is not violated as a box";
          }
          for (int s = 0; s < 24; ++s) {
            Eigen::VectorXd z(c.size());
            for (Eigen::Index i = 0; i < z.size(); ++i) z[i] = plo[i] + w(rng) * (phi[i] - plo[i]);
            if (s < 2) z[k] = s == 0 ? plo[k] : phi[k];
            const PointDetail d = eval.detail(z.data());
            testing::expect_bounds_hold_at(d, eval.summarize(d), p.bounds,
                                           "spec " + std::to_string(si) + " frac " + std::to_string(frac));
          }
        }
        EXPECT_TRUE(any) << "pieces without a decided one";
      }
  }
  // The test means something only if pieces were made.
  EXPECT_GE(boxes_with_pieces, 10);
  EXPECT_GE(decided_pieces, 10);
}


// Parent forms. A form restricted to eps_k = mid_k + half_k eta_k (k < d) holds,
// at every eta in [-1, 1]^d, the value the original form has at that eps.
TEST(LongAffineScalar, RestrictedFormsHoldTheirValuesOnTheSubCube) {
  std::mt19937_64 rng(77);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> w(-1, 1);
  for (int t = 0; t < 2000; ++t) {
    LongAffine x((t % 3 ? 1.0 : 1e3) * g(rng));
    x.a.resize(t % 2 ? 4 : 30);
    for (double& v : x.a) v = g(rng) * (t % 5 == 0 ? 1e-8 : 1.0);
    x.e = 0.01 * std::fabs(g(rng));
    const std::size_t d = 6;
    std::vector<double> mid, half;
    random_sub_cube(rng, t, d, mid, half);
    const LongAffine r = restricted(x, mid, half);
    ASSERT_EQ(r.a.size(), x.a.size());
    for (int s = 0; s < 8; ++s) {
      std::vector<double> eta(x.a.size()), eps(x.a.size());
      for (std::size_t k = 0; k < eta.size(); ++k) {
        eta[k] = s == 0 ? 1.0 : s == 1 ? -1.0 : w(rng);
        // eps computed in long double, eta exact: the restricted form's claim at eta.
        eps[k] = k < d ? static_cast<double>(static_cast<long double>(mid[k]) + static_cast<long double>(half[k]) * eta[k])
                       : eta[k];
      }
      long double orig = x.c, rest = r.c, mag = std::fabs(x.c);
      for (std::size_t k = 0; k < eta.size(); ++k) {
        const long double ek = k < d ? static_cast<long double>(mid[k]) + static_cast<long double>(half[k]) * eta[k]
                                     : static_cast<long double>(eta[k]);
        orig += static_cast<long double>(x.a[k]) * ek;
        rest += static_cast<long double>(r.a[k]) * eta[k];
        mag += std::fabs(static_cast<long double>(x.a[k]) * ek);
      }
      // Every value of x at eps (its remainder included) lies in r at eta.
      EXPECT_LE(std::fabs(static_cast<double>(orig - rest)) + x.e, r.e + 1e-15 * static_cast<double>(mag))
          << "t " << t << " s " << s;
    }
  }
}

// Random boxes for the parent-forms tests: per network-metric kind (model seed
// model_seed + kind) and per relative half-width, a box at a random place with
// lambda shifted so that r is about 0 at its centre; visit(model, lo, hi, rng,
// where) for each.
template <class Visit>
void for_random_boxes(int model_seed, std::uint64_t rng_seed, Visit visit) {
  const auto specs = testing::all_specs();
  for (std::size_t si = 0; si < specs.size(); ++si) {
    Model model = testing::random_model(specs[si], model_seed + static_cast<int>(si));
    const Box dom = model.domain.joint();
    const Eigen::Index dim = dom.size();
    std::mt19937_64 rng(rng_seed + si);
    std::uniform_real_distribution<double> w(0, 1);
    for (double frac : {0.005, 0.03, 0.1}) {
      Eigen::VectorXd c(dim);
      for (Eigen::Index i = 0; i < dim; ++i) c[i] = dom.lo[i] + w(rng) * (dom.hi[i] - dom.lo[i]);
      const Eigen::VectorXd lo = (c - frac * dom.width()).cwiseMax(dom.lo), hi = (c + frac * dom.width()).cwiseMin(dom.hi);
      {
        const ResidualEvaluator eval(model);
        const PointSummary ps = eval.summarize(eval.detail(c.data()));
        model.lambda -= 0.5 * ps.r / ps.metric_eig_max;
      }
      visit(static_cast<const Model&>(model), lo, hi, rng, "spec " + std::to_string(si) + " frac " + std::to_string(frac));
    }
  }
}

// Sub-box number rep of [lo, hi]: random, but every fourth a half on the box's
// faces, the sixth flat along x_0 and the eighth the whole box.
void random_sub_box(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, int rep, std::mt19937_64& rng,
                    Eigen::VectorXd& slo, Eigen::VectorXd& shi) {
  std::uniform_real_distribution<double> w(0, 1);
  slo = lo, shi = hi;
  for (Eigen::Index k = 0; k < lo.size(); ++k) {
    double a = lo[k] + w(rng) * (hi[k] - lo[k]), b = lo[k] + w(rng) * (hi[k] - lo[k]);
    if (a > b) std::swap(a, b);
    if (rep % 4 == 0) a = 0.5 * (lo[k] + hi[k]), b = hi[k];
    if (rep == 5 && k == 0) b = a;
    if (rep == 7) a = lo[k], b = hi[k];
    slo[k] = a, shi[k] = b;
  }
}

// LongBoxForms::sub_box_bounds on random sub-boxes of random boxes, every
// network-metric kind, lambda shifted so that r is about 0 at the box's centre:
// the bounds hold at points sampled in the sub-box (its corners among them), on
// the whole box they are the box's own r bounds or tighter-or-equal where the
// refinement stopped early only above 0, and some sub-boxes get decided both ways.
TEST(ParentForms, SubBoxBoundsHoldAtSampledPoints) {
  int certified = 0, violated = 0;
  for_random_boxes(6100, 900, [&](const Model& model, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                                  std::mt19937_64& rng, const std::string& where) {
    std::uniform_real_distribution<double> w(0, 1);
    const Eigen::Index dim = lo.size();
    const ResidualEvaluator eval(model);
    const LongBoxForms forms(model, lo, hi);
    const BoxBounds box = forms.bounds();
    const BoxBounds whole = forms.sub_box_bounds(lo, hi, box);
    EXPECT_EQ(whole.r_lower, box.r_lower);
    if (box.r_upper <= 0) {
      EXPECT_EQ(whole.r_upper, box.r_upper);
    }
    for (int rep = 0; rep < 12; ++rep) {
      Eigen::VectorXd slo, shi;
      random_sub_box(lo, hi, rep, rng, slo, shi);
      const BoxBounds sb = forms.sub_box_bounds(slo, shi, box);
      certified += sb.r_upper <= 0;
      violated += sb.r_lower > 0;
      for (int s = 0; s < 20; ++s) {
        Eigen::VectorXd z(dim);
        for (Eigen::Index i = 0; i < dim; ++i) {
          const double t = s < 4 ? ((s >> (i % 2)) & 1) : w(rng);
          z[i] = slo[i] + t * (shi[i] - slo[i]);
        }
        const PointDetail d = eval.detail(z.data());
        testing::expect_bounds_hold_at(d, eval.summarize(d), sb, where);
      }
    }
  });
  EXPECT_GE(certified, 10);
  EXPECT_GE(violated, 10);
}


// SubBoxLimiter on random sub-boxes of random boxes, every network-metric kind,
// r about 0 at the box's centre: no bound the restricted forms give falls below
// its upper_floor or rises above its lower_ceiling (so a sub-box it says cannot
// be decided is not), and it says so of some sub-boxes the restrictions leave
// undecided while letting through all that they decide.
TEST(ParentForms, SubBoxLimitsHoldForTheRestrictedBounds) {
  int skipped = 0, decided = 0, checked = 0;
  for_random_boxes(6300, 700, [&](const Model& model, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                                  std::mt19937_64& rng, const std::string& box_where) {
    const LongBoxForms forms(model, lo, hi);
    const SubBoxLimiter limiter = forms.limiter();
    for (int rep = 0; rep < 16; ++rep) {
      Eigen::VectorXd slo, shi;
      random_sub_box(lo, hi, rep, rng, slo, shi);
      const SubBoxLimiter::Limits L = limiter.limits(slo, shi);
      const BoxBounds sb = forms.sub_box_bounds(slo, shi, BoxBounds{});
      const std::string where = box_where + " rep " + std::to_string(rep);
      ASSERT_TRUE(std::isfinite(L.upper_floor) && std::isfinite(L.lower_ceiling)) << where;
      EXPECT_GT(L.margin, 0) << where;
      EXPECT_GE(sb.r_upper, L.upper_floor - L.margin) << where;
      if (std::isfinite(sb.r_lower)) {
        EXPECT_LE(sb.r_lower, L.lower_ceiling + L.margin) << where;
      }
      ++checked;
      const bool dec = sb.r_upper <= 0 || sb.r_lower > 0;
      decided += dec;
      if (!L.may_decide) {
        ++skipped;
        EXPECT_FALSE(dec) << where;
      }
    }
  });
  EXPECT_GE(decided, 10);
  EXPECT_GE(skipped, 10);
  EXPECT_LT(skipped, checked);
}

// The share of the unit cube below a plane: exact cases, and never above a
// dense grid count (nor far below it).
TEST(Cuts, HalfspaceFractionIsTheCubesShareBelowThePlane) {
  EXPECT_NEAR(halfspace_fraction({1.0, 1.0}, 1.0), 0.5, 1e-8);
  EXPECT_NEAR(halfspace_fraction({1.0, 1.0, 1.0}, 1.0), 1.0 / 6, 1e-8);
  EXPECT_NEAR(halfspace_fraction({-2.0, 0.0, 1.0}, -1.0), 0.25, 1e-8);  // -2y0 + y2 <= -1
  EXPECT_EQ(halfspace_fraction({1.0, 2.0}, -0.1), 0.0);
  EXPECT_EQ(halfspace_fraction({1.0, 2.0}, 3.0), 1.0);
  EXPECT_LE(halfspace_fraction({1.0, 1e-5}, 0.5), 0.5);  // the tiny coefficient at its worst
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> w(0, 1);
  const int G = 40;
  for (int t = 0; t < 200; ++t) {
    const std::size_t d = 1 + t % 3;
    std::vector<double> a(d);
    double sum = 0;
    for (double& v : a) v = g(rng), sum += std::fabs(v);
    const double b = (2 * w(rng) - 1) * sum;
    // Grid cells entirely below the plane (a lower count) and touching it (an upper count).
    long below = 0, touching = 0, cells = 1;
    for (std::size_t k = 0; k < d; ++k) cells *= G;
    for (long c = 0; c < cells; ++c) {
      double lo = 0, hi = 0;
      long q = c;
      for (std::size_t k = 0; k < d; ++k) {
        const double y0 = static_cast<double>(q % G) / G, y1 = static_cast<double>(q % G + 1) / G;
        q /= G;
        lo += std::min(a[k] * y0, a[k] * y1);
        hi += std::max(a[k] * y0, a[k] * y1);
      }
      below += hi <= b;
      touching += lo <= b;
    }
    const double f = halfspace_fraction(a, b);
    EXPECT_GE(f, static_cast<double>(below) / cells - 1e-12) << "t " << t;
    EXPECT_LE(f, static_cast<double>(touching) / cells + 1e-12) << "t " << t;
  }
}

// A random box of `frac` of the domain's width per side (clamped to it), with
// the model's lambda shifted so that r = 0 at the box's centre: r changes sign
// in the box.
void straddled_box(Model& model, double frac, std::mt19937_64& rng, Eigen::VectorXd& lo, Eigen::VectorXd& hi) {
  const Box dom = model.domain.joint();
  std::uniform_real_distribution<double> w(0, 1);
  Eigen::VectorXd c(dom.size());
  for (Eigen::Index i = 0; i < dom.size(); ++i) c[i] = dom.lo[i] + w(rng) * (dom.hi[i] - dom.lo[i]);
  lo = (c - frac * dom.width()).cwiseMax(dom.lo);
  hi = (c + frac * dom.width()).cwiseMin(dom.hi);
  const ResidualEvaluator eval(model);
  const PointSummary ps = eval.summarize(eval.detail(c.data()));
  model.lambda -= ps.r / (2 * ps.metric_eig_max);
}

// LongBoxForms::cut on random boxes of random models (n = 2 and 3, every network
// and metric kind), lambda shifted so that r changes sign in the box, both kinds of
// cut (sliced: a plane in (x, u); joint: in (x, u, udot), where udot is at the
// vertices): at points sampled in the box, every point in the certified part has
// r <= 0 and every point in the violated part r > 0; confirms() proves the cut
// again and not a raised threshold; the shares of the box are those of the
// sampled points.
TEST(Cuts, CutPartsHoldTheirVerdictsAtSampledPoints) {
  for (bool joint : {false, true}) {
    SCOPED_TRACE(joint ? "joint" : "sliced");
    int cuts = 0, certified_points = 0, violated_points = 0, cuts_n3 = 0;
    const auto specs = testing::all_specs();
    for (std::size_t si = 0; si < specs.size(); ++si) {
      Model model = testing::random_model(specs[si], 8100 + static_cast<int>(si));
      const Box dom = model.domain.joint();
      const Eigen::Index dim = dom.size();
      const int nu = model.n + model.m;
      const bool vertices = model.m >= 1 && model.metric.is_network();  // udot at the vertices
      std::mt19937_64 rng(40 + si);
      std::uniform_real_distribution<double> w(0, 1);
      for (double frac : {0.003, 0.01, 0.03}) {
        Eigen::VectorXd lo, hi;
        straddled_box(model, frac, rng, lo, hi);
        const ResidualEvaluator eval(model);
        const LongBoxForms forms(model, lo, hi);
        const BoxBounds box = forms.bounds();
        if (box.r_upper <= 0 || box.r_lower > 0) continue;  // cuts are for undecided boxes
        const FormsCut cut = forms.cut(std::numeric_limits<double>::quiet_NaN(),
                                       std::numeric_limits<double>::quiet_NaN(), joint);
        if (!cut.any()) continue;
        const int hd = static_cast<int>(cut.h.size());
        EXPECT_EQ(hd, joint && vertices ? static_cast<int>(dim) : nu) << "spec " << si;
        ++cuts;
        cuts_n3 += model.n == 3;
        EXPECT_TRUE(forms.confirms(cut));
        FormsCut raised = cut;
        if (raised.certified_below > -1e300) raised.certified_below = 2.5;  // the whole box, which is undecided
        else raised.violated_above = -2.5;
        EXPECT_FALSE(forms.confirms(raised));
        double cs = 0, vs = 0;
        cut_shares(cut, lo, hi, cs, vs);
        int in_c = 0, in_v = 0;
        const int N = 400;
        for (int s = 0; s < N; ++s) {
          Eigen::VectorXd z(dim);
          for (Eigen::Index i = 0; i < dim; ++i) z[i] = lo[i] + w(rng) * (hi[i] - lo[i]);
          if (s % 4 == 0) z[nu] = w(rng) < 0.5 ? lo[nu] : hi[nu];  // udot at its ends too
          double he = 0;
          for (int k = 0; k < hd; ++k) {
            const Affine sym = Affine::symbol(lo[k], hi[k], k);
            if (sym.a[k] > 0) he += cut.h[static_cast<std::size_t>(k)] * (z[k] - sym.c) / sym.a[k];
          }
          const double r = eval.summarize(eval.detail(z.data())).r;
          if (he <= cut.certified_below) {
            ++in_c, ++certified_points;
            EXPECT_LE(r, 1e-12) << "spec " << si << ": r > 0 in the certified part";
          }
          if (he >= cut.violated_above) {
            ++in_v, ++violated_points;
            EXPECT_GT(r, -1e-12) << "spec " << si << ": r <= 0 in the violated part";
          }
        }
        EXPECT_NEAR(cs, static_cast<double>(in_c) / N, 0.1) << "spec " << si;
        EXPECT_NEAR(vs, static_cast<double>(in_v) / N, 0.1) << "spec " << si;
      }
    }
    EXPECT_GE(cuts, 10);
    EXPECT_GE(cuts_n3, 5);
    EXPECT_GE(certified_points, 100);
    EXPECT_GE(violated_points, 100);
  }
}


// A udot piece's cut from the box's forms is the cut the piece's own forms make
// (the networks do not see udot): the same normal and thresholds, bit for bit,
// and the piece's forms confirm it; its forms box is the piece. A "piece" whose
// (x, u) differ from the box's, or whose udot leaves the box's range, gets none.
TEST(Cuts, PieceCutIsThePieceOwnFormsCut) {
  int cuts = 0;
  const auto specs = testing::all_specs();
  for (std::size_t si = 0; si < specs.size(); ++si) {
    Model model = testing::random_model(specs[si], 8300 + static_cast<int>(si));
    if (model.n != 2 || model.m < 1 || !model.metric.is_network()) continue;  // else udot is not at the vertices
    const Box dom = model.domain.joint();
    const Eigen::Index dim = dom.size();
    const int nu = model.n + model.m;
    std::mt19937_64 rng(70 + si);
    for (double frac : {0.003, 0.01, 0.03}) {
      Eigen::VectorXd lo, hi;
      straddled_box(model, frac, rng, lo, hi);
      const LongBoxForms forms(model, lo, hi);
      Eigen::VectorXd plo = lo, phi = hi;
      phi[nu] = lo[nu] + 0.375 * (hi[nu] - lo[nu]);
      const FormsCut cut = forms.piece_cut(plo, phi);
      const LongBoxForms own(model, plo, phi);
      const FormsCut ref = own.cut();
      EXPECT_EQ(cut.h, ref.h) << "spec " << si;
      EXPECT_EQ(cut.certified_below, ref.certified_below) << "spec " << si;
      EXPECT_EQ(cut.violated_above, ref.violated_above) << "spec " << si;
      // The same for the joint cut (a plane in (x, u, udot) over the piece's udot range).
      const double nan = std::numeric_limits<double>::quiet_NaN();
      const FormsCut joint = forms.piece_cut(plo, phi, nan, nan, true);
      const FormsCut joint_ref = own.cut(nan, nan, true);
      EXPECT_EQ(joint.h, joint_ref.h) << "spec " << si;
      EXPECT_EQ(joint.certified_below, joint_ref.certified_below) << "spec " << si;
      EXPECT_EQ(joint.violated_above, joint_ref.violated_above) << "spec " << si;
      if (joint.any()) {
        EXPECT_EQ(static_cast<Eigen::Index>(joint.h.size()), dim);
        EXPECT_TRUE(own.confirms(joint)) << "spec " << si;
      }
      if (!cut.any()) continue;
      ASSERT_EQ(cut.forms_lo.size(), dim);
      ASSERT_EQ(cut.forms_hi.size(), dim);
      EXPECT_TRUE(cut.forms_lo == plo && cut.forms_hi == phi) << "the piece is the cut's forms box";
      ++cuts;
      EXPECT_TRUE(own.confirms(cut)) << "spec " << si;
      Eigen::VectorXd xlo = plo;
      xlo[0] = 0.5 * (lo[0] + hi[0]);
      EXPECT_TRUE(forms.piece_cut(xlo, phi).h.empty());
      Eigen::VectorXd uhi = phi;
      uhi[nu] = hi[nu] + (hi[nu] - lo[nu]);
      EXPECT_TRUE(forms.piece_cut(plo, uhi).h.empty());
    }
  }
  EXPECT_GE(cuts, 5);
}

// slice_cuts: the slices' udot ranges tile the box's along one coordinate, each
// slice's cut is the piece cut of its slice, and the shares of a sub-box are
// the slices' shares weighted by the sub-box's udot overlap with each.
TEST(Cuts, SlicesTileTheUdotRangeAndTheirSharesAdd) {
  int sliced = 0;
  const auto specs = testing::all_specs();
  for (std::size_t si = 0; si < specs.size(); ++si) {
    Model model = testing::random_model(specs[si], 8500 + static_cast<int>(si));
    if (model.n != 2 || model.m != 1 || !model.metric.is_network()) continue;
    const int nu = model.n + model.m;
    std::mt19937_64 rng(90 + si);
    for (double frac : {0.003, 0.01, 0.03}) {
      Eigen::VectorXd lo, hi;
      straddled_box(model, frac, rng, lo, hi);
      const LongBoxForms forms(model, lo, hi);
      const Box dom = model.domain.joint();
      const CutSlices cuts = forms.slice_cuts(lo, hi, 4, dom.width());
      if (cuts.empty()) continue;
      ++sliced;
      for (const FormsCut& c : cuts) {
        for (int k = 0; k < nu; ++k) EXPECT_TRUE(c.forms_lo[k] == lo[k] && c.forms_hi[k] == hi[k]);
        EXPECT_LE(lo[nu], c.forms_lo[nu]);
        EXPECT_LE(c.forms_hi[nu], hi[nu]);
        const FormsCut again = forms.piece_cut(c.forms_lo, c.forms_hi);
        EXPECT_EQ(again.h, c.h);
        EXPECT_EQ(again.certified_below, c.certified_below);
        EXPECT_EQ(again.violated_above, c.violated_above);
      }
      for (std::size_t a = 1; a < cuts.size(); ++a) EXPECT_LE(cuts[a - 1].forms_hi[nu], cuts[a].forms_lo[nu]);
      // A sub-box: the lower half in x_0, udot from a quarter to the top.
      Eigen::VectorXd slo = lo, shi = hi;
      shi[0] = 0.5 * (lo[0] + hi[0]);
      slo[nu] = lo[nu] + 0.25 * (hi[nu] - lo[nu]);
      double cs = 0, vs = 0, want_c = 0, want_v = 0;
      cut_shares(cuts, slo, shi, cs, vs);
      for (const FormsCut& c : cuts) {
        const double o = (std::min(shi[nu], c.forms_hi[nu]) - std::max(slo[nu], c.forms_lo[nu])) / (shi[nu] - slo[nu]);
        if (!(o > 0)) continue;
        double a = 0, b = 0;
        cut_shares(c, slo, shi, a, b);
        want_c += o * a;
        want_v += o * std::min(b, 1 - a);
      }
      EXPECT_NEAR(cs, want_c, 1e-9);
      EXPECT_NEAR(vs, std::min(want_v, 1 - want_c), 1e-9);
      EXPECT_LE(cs, want_c);
    }
  }
  EXPECT_GE(sliced, 5);
}

// The forms of a box are bit-identical whatever the thread evaluated before (a
// larger network, another box): the verifier's results may not depend on the
// thread schedule or on earlier runs in the process.
TEST(LongBounds, SameFormsWhateverTheThreadEvaluatedBefore) {
  testing::RandomModelSpec small, large;
  large.hidden = 48;
  const Model a = testing::random_model(small, 61), b = testing::random_model(large, 62);
  const Box da = a.domain.joint(), db = b.domain.joint();
  const Eigen::VectorXd lo = da.center() - 0.01 * da.width(), hi = da.center() + 0.01 * da.width();
  const ResidualParts<LongAffine> first = long_affine_residual(a, lo, hi);
  (void)long_affine_residual(b, db.lo, db.hi);
  for (int hidden : {5, 9, 13, 21, 27, 35}) {  // workspaces of other row counts
    testing::RandomModelSpec other;
    other.hidden = hidden;
    const Model c = testing::random_model(other, 63 + hidden);
    (void)long_affine_residual(c, c.domain.joint().lo, c.domain.joint().hi);
  }
  (void)long_affine_residual(a, da.lo, da.hi);
  const ResidualParts<LongAffine> again = long_affine_residual(a, lo, hi);
  for (Eigen::Index i = 0; i < first.S.size(); ++i) {
    EXPECT_EQ(first.S(i), again.S(i)) << "S entry " << i;
    EXPECT_EQ(first.M(i), again.M(i)) << "M entry " << i;
  }
  for (Eigen::Index i = 0; i < first.f.size(); ++i) EXPECT_EQ(first.f[i], again.f[i]) << "f " << i;
}

}  // namespace

// The same with monomial symbols of the first nu input symbols (second order):
// at every eta, the restricted form's monomials are those of eta, the original's
// those of eps = mid + half eta, and the values agree within the remainder.
TEST(LongAffineScalar, RestrictedMonomialsHoldTheirValuesOnTheSubCube) {
  std::mt19937_64 rng(78);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> w(-1, 1);
  const std::size_t nu = 3, d = 5, base = 5;
  const LongMonomials layout{base, nu};
  auto monomial = [](const std::vector<long double>& z, std::size_t k, std::size_t l) {
    return k == l ? 2 * z[k] * z[k] - 1 : z[k] * z[l];
  };
  for (int t = 0; t < 2000; ++t) {
    LongAffine x((t % 3 ? 1.0 : 1e3) * g(rng));
    x.a.resize(t % 2 ? 11 : 30);
    for (double& v : x.a) v = g(rng) * (t % 5 == 0 ? 1e-8 : 1.0);
    x.e = 0.01 * std::fabs(g(rng));
    std::vector<double> mid, half;
    random_sub_cube(rng, t, d, mid, half);
    const LongAffine r = restricted(x, mid, half, layout);
    ASSERT_EQ(r.a.size(), x.a.size());
    for (int s = 0; s < 8; ++s) {
      std::vector<long double> eta(x.a.size()), eps(x.a.size());
      for (std::size_t k = 0; k < eta.size(); ++k) {
        eta[k] = s == 0 ? 1.0L : s == 1 ? -1.0L : static_cast<long double>(w(rng));
        eps[k] = k < d ? static_cast<long double>(mid[k]) + static_cast<long double>(half[k]) * eta[k] : eta[k];
      }
      long double orig = x.c, rest = r.c, mag = std::fabs(x.c);
      for (std::size_t k = 0; k < x.a.size(); ++k) {
        long double ve = eps[k], vt = eta[k];
        if (k >= base && k < base + 6) {
          // monomial (p, q) in monomial_index order over nu = 3
          std::size_t p = 0, q = 0, i = k - base;
          for (std::size_t pp = 0, n = 0; pp < nu; ++pp)
            for (std::size_t qq = pp; qq < nu; ++qq, ++n)
              if (n == i) p = pp, q = qq;
          ve = monomial(eps, p, q);
          vt = monomial(eta, p, q);
        }
        orig += static_cast<long double>(x.a[k]) * ve;
        rest += static_cast<long double>(r.a[k]) * vt;
        mag += std::fabs(static_cast<long double>(x.a[k]) * ve) + std::fabs(static_cast<long double>(r.a[k]) * vt);
      }
      EXPECT_LE(std::fabs(static_cast<double>(orig - rest)) + x.e, r.e + 1e-15 * static_cast<double>(mag))
          << "t " << t << " s " << s;
    }
  }
}


// The value of every symbol of a layout with cubic symbols: the input symbols
// eps[0..d) (free values in [-1, 1] where none is given), the monomials and
// cubic symbols of the first nu of them, the rest the free values given.
std::vector<long double> layout_values(const std::vector<long double>& free, const LongMonomials& layout) {
  std::vector<long double> v = free;
  const Eigen::Index nu = static_cast<Eigen::Index>(layout.nu);
  auto T = [&](Eigen::Index k, int j) {
    const long double e = free[static_cast<std::size_t>(k)];
    return j == 1 ? e : j == 2 ? 2 * e * e - 1 : 4 * e * e * e - 3 * e;
  };
  for (Eigen::Index k = 0; k < nu; ++k)
    for (Eigen::Index l = k; l < nu; ++l)
      v[layout.base + static_cast<std::size_t>(affine_detail::monomial_index(k, l, nu))] =
          k == l ? T(k, 2) : T(k, 1) * T(l, 1);
  for (Eigen::Index k = 0; layout.cubic && k < nu; ++k)
    for (Eigen::Index l = k; l < nu; ++l)
      for (Eigen::Index m = l; m < nu; ++m)
        v[layout.cubic_base() + static_cast<std::size_t>(affine_detail::cubic_index(k, l, m, nu))] =
            k == l && l == m ? T(k, 3)
            : k == l         ? T(k, 2) * T(m, 1)
            : l == m         ? T(k, 1) * T(l, 2)
                             : T(k, 1) * T(l, 1) * T(m, 1);
  return v;
}

// The cubic symbols' index is a bijection of the sorted triples onto
// [0, cubic_count(d)), in lexicographic order.
TEST(LongAffineScalar, CubicIndicesNumberTheSortedTriplesInOrder) {
  for (Eigen::Index d = 1; d <= affine_detail::kMaxCubicInputs; ++d) {
    Eigen::Index next = 0;
    for (Eigen::Index k = 0; k < d; ++k)
      for (Eigen::Index l = k; l < d; ++l)
        for (Eigen::Index m = l; m < d; ++m) ASSERT_EQ(affine_detail::cubic_index(k, l, m, d), next++) << d;
    EXPECT_EQ(next, affine_detail::cubic_count(d));
  }
  EXPECT_EQ(affine_detail::cubic_count(affine_detail::kMaxCubicInputs), affine_detail::kMaxCubics);
}

// Products with a layout that keeps cubic symbols: the product of the (x, u)
// parts goes to monomials, L Q + Q L to cubic symbols and linear terms, and at
// every point (the monomials and cubic symbols those of the point, the other
// symbols and both remainders free) the product's form holds x y.
TEST(LongAffineScalar, ProductsWithCubicSymbolsHoldTheProduct) {
  std::mt19937_64 rng(83);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> w(-1, 1);
  const std::size_t nu = 3, base = 5;  // (x, u) symbols 0..2, udot 3..4
  const LongMonomials layout{base, nu, true};
  const std::size_t end = base + static_cast<std::size_t>(layout.symbols());
  set_long_monomials(layout);
  int with_cubic = 0;
  for (int t = 0; t < 3000; ++t) {
    auto random_form = [&](double scale) {
      LongAffine x(scale * g(rng));
      x.a.resize(end + 4);
      // The (x, u) part first, the rest smaller (as a network's outputs on a
      // small box: then the second-order split of the product is the tighter).
      // Every third pair has only (x, u) and monomial parts, where the kept
      // L Q terms are the whole error; every third has positive (x, u) and
      // fresh parts only, where L R' reaches its bound at eps = 1.
      const int kind = t % 3;
      for (std::size_t k = 0; k < x.a.size(); ++k) {
        const bool monomial = k >= base && k < layout.cubic_base();
        const bool input = k < nu, fresh = k >= end;
        double c = (input ? 0.3 : 0.03) * scale * g(rng) * (t % 4 == 0 ? 1e-6 : 1.0);
        if (kind == 1 && !input && !monomial) c = 0;
        if (kind == 2) c = input || fresh ? std::fabs(c) : 0.0;
        x.a[k] = c;
      }
      x.e = kind == 0 ? 0.001 * std::fabs(g(rng)) : 0.0;
      return x;
    };
    const LongAffine x = random_form(t % 5 == 0 ? 4.0 : 1.0), y = random_form(1.0);
    const LongAffine p = x * y;
    for (std::size_t j = layout.cubic_base(); j < end; ++j)
      if (p.coef(j) != x.c * y.coef(j) + y.c * x.coef(j)) {
        ++with_cubic;
        break;
      }
    for (int s = 0; s < 8; ++s) {
      std::vector<long double> free(end + 4);
      for (std::size_t k = 0; k < free.size(); ++k) free[k] = s == 0 ? 1.0L : s == 1 ? -1.0L : w(rng);
      const std::vector<long double> v = layout_values(free, layout);
      auto at = [&](const LongAffine& f, long double& mag) {
        long double r = f.c;
        mag = std::fabs(f.c);
        for (std::size_t k = 0; k < f.a.size(); ++k) r += f.a[k] * v[k], mag += std::fabs(f.a[k] * v[k]);
        return r;
      };
      long double mx, my, mp;
      const long double ex = w(rng) * x.e, ey = w(rng) * y.e;
      const long double vx = at(x, mx) + ex, vy = at(y, my) + ey, vp = at(p, mp);
      EXPECT_LE(static_cast<double>(std::fabs(vx * vy - vp)), p.e + 1e-15 * static_cast<double>(mp + mx * my))
          << "t " << t << " s " << s;
    }
  }
  set_long_monomials(LongMonomials{});
  EXPECT_GT(with_cubic, 1000);  // the cubic terms are kept in many products
}

// Restriction with cubic symbols: at every eta, the restricted form's
// monomials and cubic symbols are those of eta, the original's those of
// eps = mid + half eta, and the values agree within the remainder.
TEST(LongAffineScalar, RestrictedCubicSymbolsHoldTheirValuesOnTheSubCube) {
  std::mt19937_64 rng(84);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> w(-1, 1);
  const std::size_t nu = 3, d = 5, base = 5;
  const LongMonomials layout{base, nu, true};
  const std::size_t end = base + static_cast<std::size_t>(layout.symbols());
  for (int t = 0; t < 2000; ++t) {
    LongAffine x((t % 3 ? 1.0 : 1e3) * g(rng));
    x.a.resize(t % 2 ? end : end + 14);
    for (double& v : x.a) v = g(rng) * (t % 5 == 0 ? 1e-8 : 1.0);
    x.e = 0.01 * std::fabs(g(rng));
    std::vector<double> mid, half;
    random_sub_cube(rng, t, d, mid, half);
    const LongAffine r = restricted(x, mid, half, layout);
    ASSERT_EQ(r.a.size(), x.a.size());
    for (int s = 0; s < 8; ++s) {
      std::vector<long double> eta(x.a.size()), eps(x.a.size());
      for (std::size_t k = 0; k < eta.size(); ++k) {
        eta[k] = s == 0 ? 1.0L : s == 1 ? -1.0L : static_cast<long double>(w(rng));
        eps[k] = k < d ? static_cast<long double>(mid[k]) + static_cast<long double>(half[k]) * eta[k] : eta[k];
      }
      const std::vector<long double> ve = layout_values(eps, layout), vt = layout_values(eta, layout);
      long double orig = x.c, rest = r.c, mag = std::fabs(x.c);
      for (std::size_t k = 0; k < x.a.size(); ++k) {
        orig += static_cast<long double>(x.a[k]) * ve[k];
        rest += static_cast<long double>(r.a[k]) * vt[k];
        mag += std::fabs(static_cast<long double>(x.a[k]) * ve[k]) + std::fabs(static_cast<long double>(r.a[k]) * vt[k]);
      }
      EXPECT_LE(std::fabs(static_cast<double>(orig - rest)) + x.e, r.e + 1e-15 * static_cast<double>(mag))
          << "t " << t << " s " << s;
    }
  }
}

}  // namespace asnde

namespace asnde {
namespace {

// The splitter's weights (nonlinear_axis_weights): per (x, u) coordinate, the
// first layers' column sums |W_:k|_1 over input_std_k, summed over the networks
// that read the coordinate; one over the domain's width when no network does.
TEST(Splitter, AxisWeightsAreTheFirstLayersColumnSumsOverTheirStd) {
  for (const MetricKind kind : {MetricKind::kNetwork, MetricKind::kConstant}) {
    testing::RandomModelSpec spec;
    spec.n = 3;
    spec.m = 2;
    spec.metric = kind;
    spec.metric_inputs = NetworkInputs::kX;
    const Model model = testing::random_model(spec, 31);
    const Eigen::VectorXd w = nonlinear_axis_weights(model);
    ASSERT_EQ(w.size(), 5);
    for (int k = 0; k < 5; ++k) {
      double want = model.f.net.layers.front().weight.col(k).cwiseAbs().sum() / model.f.net.input_std[k];
      if (kind == MetricKind::kNetwork && k < 3)
        want += model.metric.net.layers.front().weight.col(k).cwiseAbs().sum() / model.metric.net.input_std[k];
      EXPECT_NEAR(w[k], want, 1e-14 * want) << "coordinate " << k;
    }
  }
  // A linear plant with a constant metric: no network, so the domain's widths.
  testing::RandomModelSpec spec;
  spec.metric = MetricKind::kConstant;
  Model model = testing::random_model(spec, 32);
  model.f.net = Network{};
  const Eigen::VectorXd w = nonlinear_axis_weights(model);
  const Eigen::VectorXd W = model.domain.joint().width();
  for (int k = 0; k < 3; ++k) EXPECT_DOUBLE_EQ(w[k], 1.0 / W[k]);
}

// On a wide box of a trained model, S's radius is mostly its fresh symbols and
// remainders; which axis shrinks them is the one that moves the networks'
// pre-activations most. A cell of the trained cart-pole's tube (1/16 of the
// domain per axis) is widest in u in physical units and in x4 in the networks'
// units (0.33 against 1.04 standard deviations): the score picks an axis whose
// halving leaves the worse half's proven upper bound of r at most 2/3 of what
// halving u leaves (measured: 52 against 107 for x4, u the splitter's old pick).
TEST(Splitter, HalvesTheAxisThatShrinksAWideBoxsBoundMost) {
  const Model model = load_checkpoint(ASNDE_EXAMPLES_DIR "/trained/cartpole-asnde-adaptive.json");
  const Box dom = model.domain.joint();
  const int cell[5] = {7, 10, 7, 6, 7};
  Eigen::VectorXd lo = dom.lo, hi = dom.hi;
  for (int k = 0; k < 5; ++k) {
    lo[k] = dom.lo[k] + dom.width()[k] * cell[k] / 16.0;
    hi[k] = dom.lo[k] + dom.width()[k] * (cell[k] + 1) / 16.0;
  }
  Eigen::VectorXd score;
  const BoxBounds whole = long_affine_box_bounds(model, lo, hi, {}, &score);
  ASSERT_EQ(score.size(), 6);
  EXPECT_EQ(score[5], 0.0);  // udot: S is bounded at its vertices
  auto worse_half = [&](int k) {
    double worst = -std::numeric_limits<double>::infinity();
    for (int side = 0; side < 2; ++side) {
      Eigen::VectorXd l = lo, h = hi;
      (side == 0 ? h : l)[k] = 0.5 * (lo[k] + hi[k]);
      worst = std::max(worst, long_affine_box_bounds(model, l, h).r_upper);
    }
    return worst;
  };
  int picked = 0, widest = 0;
  for (int k = 1; k < 5; ++k) {
    if (score[k] > score[picked]) picked = k;
    if (hi[k] - lo[k] > hi[widest] - lo[widest]) widest = k;
  }
  ASSERT_EQ(widest, 4);
  ASSERT_NE(picked, widest);
  const double at_picked = worse_half(picked), at_widest = worse_half(widest);
  EXPECT_LT(at_picked, whole.r_upper);
  EXPECT_LT(at_picked, 2.0 / 3.0 * at_widest) << "picked " << picked;
}

}  // namespace
}  // namespace asnde
