// The nonlinear kernels' enclosures against MPFR at zero tolerance (issue 21,
// part 14): each interval kernel (exp, log1p, tanh, sigmoid, softplus and the
// derivatives the forward passes use) contains the correctly rounded 256-bit
// value of the function at points sampled in its argument, and each activation
// on an affine form contains the exact activation at sampled values of its
// symbol, with the form's value at the symbol evaluated exactly; so does a
// neuron's second-order value and tangent in the network pass (the monomials
// evaluated at the point, the fresh symbols free), and so does each of one
// neuron's Taylor forms called directly with every symbol evaluated
// (verify/neuron_forms.hpp); the activations' derivative ranges hold the
// exact derivatives and are tight; the products' cross terms at a common
// vertex (linear_cross_bound) hold the exact vertex maximum. The kernels
// trust the library's exp, log1p and tanh to kLibmUlps (verify/rounding.hpp);
// with that widening set to zero the interval kernels' test fails (exp at a
// point). The activation forms keep holding then: their linearization is
// itself outward-rounded interval arithmetic, a few ulps wider.
#include <gtest/gtest.h>
#include <mpfr.h>

#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "models/network.hpp"
#include "tests/mpfr_big.hpp"
#include "verify/affine_bounds.hpp"
#include "verify/affine.hpp"
#include "verify/interval.hpp"
#include "verify/long_affine.hpp"
#include "verify/neuron_forms.hpp"

namespace asnde {
namespace {

using testing::Big;

using BigFn = std::function<Big(const Big&)>;

Big big_exp(const Big& x) {
  Big r;
  mpfr_exp(r.get(), x.get(), MPFR_RNDN);
  return r;
}
Big big_log1p(const Big& x) {
  Big r;
  mpfr_log1p(r.get(), x.get(), MPFR_RNDN);
  return r;
}
Big big_tanh(const Big& x) {
  Big r;
  mpfr_tanh(r.get(), x.get(), MPFR_RNDN);
  return r;
}
Big big_sigmoid(const Big& x) {  // 1 / (1 + e^-x)
  Big r, t;
  mpfr_neg(t.get(), x.get(), MPFR_RNDN);
  mpfr_exp(t.get(), t.get(), MPFR_RNDN);
  mpfr_add_ui(t.get(), t.get(), 1, MPFR_RNDN);
  mpfr_ui_div(r.get(), 1, t.get(), MPFR_RNDN);
  return r;
}
Big big_softplus(const Big& x) {  // log(1 + e^x)
  Big r;
  mpfr_exp(r.get(), x.get(), MPFR_RNDN);
  mpfr_log1p(r.get(), r.get(), MPFR_RNDN);
  return r;
}
Big big_tanh_derivative(const Big& x) {  // 1 - tanh^2
  Big t = big_tanh(x), r;
  mpfr_sqr(r.get(), t.get(), MPFR_RNDN);
  mpfr_ui_sub(r.get(), 1, r.get(), MPFR_RNDN);
  return r;
}
Big big_sigmoid_derivative(const Big& x) {  // s (1 - s)
  Big s = big_sigmoid(x), r;
  mpfr_ui_sub(r.get(), 1, s.get(), MPFR_RNDN);
  mpfr_mul(r.get(), r.get(), s.get(), MPFR_RNDN);
  return r;
}

// The smooth activations of the network-pass tests, with their exact value and slope.
struct SmoothAct {
  const char* name;
  Activation a;
  BigFn value, slope;
};
const SmoothAct kSmoothActs[] = {
    {"tanh", Activation::kTanh, big_tanh, big_tanh_derivative},
    {"sigmoid", Activation::kSigmoid, big_sigmoid, big_sigmoid_derivative},
    {"softplus", Activation::kSoftplus, big_softplus, big_sigmoid},
};

// The bounder's settings of the network-pass tests: second order, every
// fresh symbol, cubic symbols up to third_order_inputs inputs.
BounderOptions second_order_options(int third_order_inputs) {
  BounderOptions bo;
  bo.second_order = true;
  bo.third_order_inputs = third_order_inputs;
  bo.fresh_symbols = FreshSymbols::kAll;
  return bo;
}

// A network on two inputs, unnormalized, with one output unscaled.
Network two_input_network(std::vector<Layer> layers) {
  Network net;
  net.inputs = NetworkInputs::kX;
  net.input_mean = Eigen::VectorXd::Zero(2);
  net.input_std = Eigen::VectorXd::Ones(2);
  net.layers = std::move(layers);
  net.output_scale = Eigen::VectorXd::Ones(1);
  net.output_offset = Eigen::VectorXd::Zero(1);
  return net;
}

// Random intervals over many scales, including points and wide ones.
Interval random_interval(std::mt19937_64& rng, double scale) {
  std::uniform_real_distribution<double> u(-1, 1);
  std::uniform_int_distribution<int> kind(0, 3);
  const double c = scale * u(rng);
  const int k = kind(rng);
  const double r = k == 0 ? 0.0 : k == 1 ? 1e-9 * scale * std::fabs(u(rng)) : scale * std::fabs(u(rng));
  return Interval(c - r, c + r);
}

struct Kernel {
  const char* name;
  std::function<Interval(const Interval&)> enclose;
  BigFn exact;
  double scale;  // argument scale
};

TEST(MpfrKernels, IntervalKernelsContainTheExactValue) {
  const Kernel kernels[] = {
      {"exp", [](const Interval& x) { return exp(x); }, big_exp, 30},
      {"log1p", [](const Interval& x) { return log1p(x); }, big_log1p, 0},  // arguments > -1, below
      {"tanh", [](const Interval& x) { return tanh(x); }, big_tanh, 20},
      {"sigmoid", [](const Interval& x) { return sigmoid(x); }, big_sigmoid, 40},
      {"softplus", [](const Interval& x) { return softplus(x); }, big_softplus, 40},
      {"tanh'", [](const Interval& x) { return tanh_derivative(x); }, big_tanh_derivative, 10},
      {"sigmoid'", [](const Interval& x) { return sigmoid_derivative(x); }, big_sigmoid_derivative, 20},
  };
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> w(0, 1);
  for (const Kernel& k : kernels) {
    int checked = 0;
    for (int t = 0; t < 4000; ++t) {
      Interval x;
      if (k.scale == 0) {  // log1p: (-1, 1e6]
        const double a = -1 + std::pow(10.0, -12 * w(rng)), b = a + std::pow(10.0, 6 * w(rng) - 6) * (1 + a);
        x = Interval(a, t % 3 == 0 ? a : b);
      } else {
        x = random_interval(rng, k.scale * std::pow(10.0, -4 * w(rng)));
      }
      const Interval y = k.enclose(x);
      for (int s = 0; s < 3; ++s) {
        const double v = s == 0 ? x.lo() : s == 1 ? x.hi() : x.lo() + w(rng) * (x.hi() - x.lo());
        if (!(v >= x.lo() && v <= x.hi())) continue;
        const Big exact = k.exact(Big(v));
        ++checked;
        ASSERT_TRUE(exact.ge(y.lo()) && exact.le(y.hi()))
            << k.name << "(" << v << ") = " << exact.approx() << " outside [" << y.lo() << ", " << y.hi() << "]";
      }
    }
    EXPECT_GT(checked, 10000) << k.name;
  }
}

// The exact value of a short form at eps: c + sum_k a_k eps_k, with its
// remainder e as the allowed distance.
Big form_at(const Affine& f, const std::vector<double>& eps) {
  Big r(f.c), t;
  for (int k = 0; k < kAffineSymbols; ++k) {
    if (f.a[k] == 0) continue;
    mpfr_set_d(t.get(), f.a[k], MPFR_RNDN);
    mpfr_mul_d(t.get(), t.get(), eps[static_cast<std::size_t>(k)], MPFR_RNDN);  // exact at 256 bits
    mpfr_add(r.get(), r.get(), t.get(), MPFR_RNDN);                             // exact at 256 bits
  }
  return r;
}

TEST(MpfrKernels, ActivationFormsContainTheExactActivation) {
  struct Act {
    const char* name;
    std::function<Affine(const Affine&)> form;
    BigFn exact;
    double scale;
  };
  const Act acts[] = {
      {"tanh", [](const Affine& x) { return affine_detail::tanh_form(x); }, big_tanh, 8},
      {"sigmoid", [](const Affine& x) { return affine_detail::sigmoid_form(x); }, big_sigmoid, 16},
      {"softplus", [](const Affine& x) { return affine_detail::softplus_form(x); }, big_softplus, 16},
  };
  std::mt19937_64 rng(78);
  std::uniform_real_distribution<double> u(-1, 1), w(0, 1);
  for (const Act& act : acts) {
    int checked = 0;
    for (int t = 0; t < 3000; ++t) {
      // x = c + a0 eps0 + a1 eps1 + e eps_r over a range of scales.
      const double s = act.scale * std::pow(10.0, -5 * w(rng));
      // Every fifth a point (the enclosure is then as tight as the rounding lets it be).
      Affine x(act.scale * u(rng));
      const bool point = t % 5 == 0;
      x.a[0] = point ? 0.0 : s * u(rng);
      x.a[1] = !point && t % 2 ? s * u(rng) : 0.0;
      x.e = point || t % 3 == 0 ? 0.0 : 0.1 * s * w(rng);
      const Affine y = act.form(x);
      for (int q = 0; q < 4; ++q) {
        std::vector<double> eps(kAffineSymbols, 0.0);
        eps[0] = q == 0 ? -1.0 : q == 1 ? 1.0 : u(rng);
        eps[1] = u(rng);
        // A point of x's set: its linear part at eps plus a share of its remainder.
        const double d = (q == 3 ? u(rng) : 0.0) * x.e;
        Big arg = form_at(x, eps);
        mpfr_add_d(arg.get(), arg.get(), d, MPFR_RNDN);  // exact at 256 bits
        const Big gx = act.exact(arg);
        // y's value at eps is exact in MPFR; y's set holds it within y.e.
        const Big yv = form_at(y, eps);
        Big diff;
        mpfr_sub(diff.get(), gx.get(), yv.get(), MPFR_RNDN);
        mpfr_abs(diff.get(), diff.get(), MPFR_RNDN);
        ++checked;
        ASSERT_TRUE(diff.le(y.e)) << act.name << " at x = " << x.c << " + " << x.a[0] << " eps0 + " << x.a[1]
                                  << " eps1 +- " << x.e << ": off by " << diff.approx() << " > e = " << y.e;
      }
    }
    EXPECT_GT(checked, 10000) << act.name;
  }
}

}  // namespace
}  // namespace asnde

namespace asnde {
namespace {

// A long form's value at the input symbols eps (d of them), their monomials
// (2 eps_k^2 - 1 and eps_k eps_l at the layout's rows from `base`) and, with
// `cubic`, their cubic symbols after those (affine_detail::cubic_index: products
// of T1, T2 = 2 e^2 - 1 and T3 = 4 e^3 - 3 e), exactly; its other symbols are
// free, so `allowed` receives their magnitudes plus its remainder, summed exactly.
Big long_form_at(const LongAffine& f, const std::vector<double>& eps, std::size_t base, Big& allowed,
                 bool cubic = false) {
  const Eigen::Index d = static_cast<Eigen::Index>(eps.size());
  const std::size_t M = static_cast<std::size_t>(affine_detail::monomial_count(d));
  const std::size_t C = cubic ? static_cast<std::size_t>(affine_detail::cubic_count(d)) : 0;
  // T_j(eps_k) for j = 1, 2, 3, exactly.
  auto cheb = [&](Eigen::Index k, int j) {
    const double e = eps[static_cast<std::size_t>(k)];
    Big t(e), e2;
    if (j == 1) return t;
    mpfr_mul_d(e2.get(), t.get(), e, MPFR_RNDN);  // e^2
    if (j == 2) {
      mpfr_mul_ui(e2.get(), e2.get(), 2, MPFR_RNDN);
      mpfr_sub_ui(e2.get(), e2.get(), 1, MPFR_RNDN);
      return e2;
    }
    mpfr_mul_d(e2.get(), e2.get(), e, MPFR_RNDN);  // e^3
    mpfr_mul_ui(e2.get(), e2.get(), 4, MPFR_RNDN);
    mpfr_mul_ui(t.get(), t.get(), 3, MPFR_RNDN);
    mpfr_sub(e2.get(), e2.get(), t.get(), MPFR_RNDN);
    return e2;
  };
  // The value of every symbol the layout evaluates.
  std::vector<Big> value(base + M + C);
  std::vector<char> known(base + M + C, 0);
  for (Eigen::Index k = 0; k < d; ++k) value[static_cast<std::size_t>(k)] = cheb(k, 1), known[static_cast<std::size_t>(k)] = 1;
  for (Eigen::Index k = 0; k < d; ++k)
    for (Eigen::Index l = k; l < d; ++l) {
      const std::size_t j = base + static_cast<std::size_t>(affine_detail::monomial_index(k, l, d));
      if (k == l) {
        value[j] = cheb(k, 2);
      } else {
        value[j] = cheb(k, 1);
        mpfr_mul(value[j].get(), value[j].get(), cheb(l, 1).get(), MPFR_RNDN);
      }
      known[j] = 1;
    }
  for (Eigen::Index k = 0; cubic && k < d; ++k)
    for (Eigen::Index l = k; l < d; ++l)
      for (Eigen::Index m = l; m < d; ++m) {
        const std::size_t j = base + M + static_cast<std::size_t>(affine_detail::cubic_index(k, l, m, d));
        // T3(e_k), T2(e_k) e_m, e_k T2(e_l) or e_k e_l e_m.
        Big& v = value[j];
        if (k == l && l == m) {
          v = cheb(k, 3);
        } else if (k == l) {
          v = cheb(k, 2);
          mpfr_mul(v.get(), v.get(), cheb(m, 1).get(), MPFR_RNDN);
        } else if (l == m) {
          v = cheb(k, 1);
          mpfr_mul(v.get(), v.get(), cheb(l, 2).get(), MPFR_RNDN);
        } else {
          v = cheb(k, 1);
          mpfr_mul(v.get(), v.get(), cheb(l, 1).get(), MPFR_RNDN);
          mpfr_mul(v.get(), v.get(), cheb(m, 1).get(), MPFR_RNDN);
        }
        known[j] = 1;
      }
  Big r(f.c), t;
  mpfr_set_d(allowed.get(), f.e, MPFR_RNDN);
  for (std::size_t j = 0; j < f.a.size(); ++j) {
    if (f.a[j] == 0) continue;
    if (j >= known.size() || !known[j]) {
      mpfr_set_d(t.get(), std::fabs(f.a[j]), MPFR_RNDN);
      mpfr_add(allowed.get(), allowed.get(), t.get(), MPFR_RNDN);  // exact at 256 bits
      continue;
    }
    mpfr_mul_d(t.get(), value[j].get(), f.a[j], MPFR_RNDN);
    mpfr_add(r.get(), r.get(), t.get(), MPFR_RNDN);
  }
  return r;
}

// A neuron form's column at a point: its centre a[0] and rows 1 .. base - 1
// over the input symbols, their monomials and (cubic) cubic symbols, as
// long_form_at evaluates them with the remainder rem.
Big column_at(const double* a, Eigen::Index base, Eigen::Index d, bool cubic, double rem,
              const std::vector<double>& eps, Big& allowed) {
  LongAffine f(a[0]);
  f.a.assign(a + 1, a + base);
  f.e = rem;
  return long_form_at(f, eps, static_cast<std::size_t>(d), allowed, cubic);
}
// v += sum_{i < count} c_i x_i (the rows whose symbols have the values x: fresh
// symbols, a tangent's own rows).
void add_products(Big& v, const double* c, const double* x, Eigen::Index count) {
  Big term;
  for (Eigen::Index i = 0; i < count; ++i) {
    mpfr_set_d(term.get(), c[i], MPFR_RNDN);
    mpfr_mul_d(term.get(), term.get(), x[i], MPFR_RNDN);
    mpfr_add(v.get(), v.get(), term.get(), MPFR_RNDN);
  }
}

// One neuron of each smooth activation in a second-order pass (monomials kept,
// the rest in fresh symbols): its value's form and its tangents' (the slope
// times the weights) contain the exact value and derivative at sampled points
// of the box, at zero tolerance, with the monomials evaluated at the point and
// every fresh symbol free. The boxes' pre-activation radii run from 1e-3 to 4,
// where the economized cubic rest (affine_network.cpp, activation_second) and
// the slope's own second-order form are what the forms use; points include the
// ends and the half-way points of the box, where the Chebyshev rest peaks.
TEST(MpfrKernels, SecondOrderNeuronFormsContainTheExactValueAndSlope) {
  const BounderOptions bo = second_order_options(0);  // second order only (ThirdOrderNetworkForms... has the third)
  const ScopedBounderOptions scope(bo);
  std::mt19937_64 rng(79);
  std::uniform_real_distribution<double> u(-1, 1), w(0, 1);
  const double grid[] = {-1, -0.5, 0, 0.5, 1};
  for (const SmoothAct& act : kSmoothActs) {
    int checked = 0;
    for (int t = 0; t < 600; ++t) {
      Layer hidden, out;
      hidden.weight = Eigen::MatrixXd(1, 2);
      hidden.weight << u(rng), u(rng);
      hidden.bias = Eigen::VectorXd::Constant(1, 3 * u(rng));
      hidden.activation = act.a;
      out.weight = Eigen::MatrixXd::Ones(1, 1);
      out.bias = Eigen::VectorXd::Zero(1);
      const Network net = two_input_network({hidden, out});
      const double half = 4 * std::pow(10.0, -3.6 * w(rng));
      Vec<LongAffine> v(2);
      double lo[2], hi[2];
      for (int k = 0; k < 2; ++k) {
        lo[k] = u(rng);
        hi[k] = lo[k] + half * (0.2 + w(rng));
        v[k] = LongAffine(Affine::symbol(lo[k], hi[k], k));
      }
      Mat<LongAffine> dv(2, 2);
      for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b) dv(a, b) = LongAffine(a == b ? 1.0 : 0.0);
      set_long_monomials(LongMonomials{2, 2});
      set_next_long_symbol(2 + static_cast<std::size_t>(affine_detail::monomial_count(2)));
      Vec<LongAffine> y;
      Mat<LongAffine> dy;
      net.forward<LongAffine>(v, dv, y, dy);
      set_long_monomials(LongMonomials{});
      for (int s = 0; s < 45; ++s) {
        const std::vector<double> eps = s < 25 ? std::vector<double>{grid[s % 5], grid[s / 5]}
                                               : std::vector<double>{u(rng), u(rng)};
        // The pre-activation at the point, exactly: b + sum_k w_k (c_k + a_k eps_k).
        Big p(hidden.bias[0]), term;
        for (int k = 0; k < 2; ++k) {
          Big xk(v[k].c);
          mpfr_set_d(term.get(), v[k].a[static_cast<std::size_t>(k)], MPFR_RNDN);
          mpfr_mul_d(term.get(), term.get(), eps[static_cast<std::size_t>(k)], MPFR_RNDN);
          mpfr_add(xk.get(), xk.get(), term.get(), MPFR_RNDN);
          mpfr_mul_d(xk.get(), xk.get(), hidden.weight(0, k), MPFR_RNDN);
          mpfr_add(p.get(), p.get(), xk.get(), MPFR_RNDN);
        }
        auto check = [&](const LongAffine& form, const Big& exact, const char* what) {
          Big allowed, diff;
          const Big at = long_form_at(form, eps, 2, allowed);
          mpfr_sub(diff.get(), exact.get(), at.get(), MPFR_RNDN);
          mpfr_abs(diff.get(), diff.get(), MPFR_RNDN);
          ++checked;
          ASSERT_LE(mpfr_cmp(diff.get(), allowed.get()), 0)
              << act.name << " " << what << " on a box of half-width " << half << " at eps (" << eps[0] << ", "
              << eps[1] << "): off by " << diff.approx() << " > " << allowed.approx();
        };
        check(y[0], act.value(p), "value");
        const Big g1 = act.slope(p);
        for (int k = 0; k < 2; ++k) {
          Big dk;
          mpfr_mul_d(dk.get(), g1.get(), hidden.weight(0, k), MPFR_RNDN);
          check(dy(0, k), dk, "tangent");
        }
      }
    }
    EXPECT_GT(checked, 50000) << act.name;
  }
}


// Two hidden layers of each smooth activation in a third-order pass (monomials
// and cubic symbols kept, the rest in fresh symbols): the output's value form
// and its tangents contain the exact value and derivative at sampled points of
// the box, at zero tolerance, with the monomials and cubic symbols evaluated at
// the point and every fresh symbol free. The second layer's inputs carry
// monomials, so its neurons' third-order forms keep L Q and L^3 terms, its
// slopes from the value keep 2 L Q, and the slope x tangent products keep
// L_s Q_y + Q_s L_y (affine_network.cpp); half-widths from 1e-3 to 4 reach both
// the third-order forms and the lower-order ones they compete with.
TEST(MpfrKernels, ThirdOrderNetworkFormsContainTheExactValueAndTangents) {
  const BounderOptions bo = second_order_options(2);
  const ScopedBounderOptions scope(bo);
  const LongMonomials layout{2, 2, true};
  std::mt19937_64 rng(80);
  std::uniform_real_distribution<double> u(-1, 1), w(0, 1);
  const double grid[] = {-1, -0.5, 0, 0.5, 1};
  for (const SmoothAct& act : kSmoothActs) {
    int checked = 0, with_cubic = 0;
    for (int t = 0; t < 400; ++t) {
      Layer h1, h2, out;
      h1.weight = Eigen::MatrixXd(2, 2);
      h2.weight = Eigen::MatrixXd(2, 2);
      out.weight = Eigen::MatrixXd(1, 2);
      for (Eigen::Index i = 0; i < 4; ++i) h1.weight(i) = 1.5 * u(rng), h2.weight(i) = 1.5 * u(rng);
      out.weight << u(rng), u(rng);
      h1.bias = Eigen::VectorXd(2);
      h2.bias = Eigen::VectorXd(2);
      h1.bias << 2 * u(rng), 2 * u(rng);
      h2.bias << 2 * u(rng), 2 * u(rng);
      out.bias = Eigen::VectorXd::Zero(1);
      h1.activation = h2.activation = act.a;
      const Network net = two_input_network({h1, h2, out});
      const double half = 4 * std::pow(10.0, -3.6 * w(rng));
      Vec<LongAffine> v(2);
      for (int k = 0; k < 2; ++k) {
        const double lo = u(rng), hi = lo + half * (0.2 + w(rng));
        v[k] = LongAffine(Affine::symbol(lo, hi, k));
      }
      Mat<LongAffine> dv(2, 2);
      for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b) dv(a, b) = LongAffine(a == b ? 1.0 : 0.0);
      set_long_monomials(layout);
      set_next_long_symbol(2 + static_cast<std::size_t>(layout.symbols()));
      Vec<LongAffine> y;
      Mat<LongAffine> dy;
      net.forward<LongAffine>(v, dv, y, dy);
      set_long_monomials(LongMonomials{});
      for (std::size_t j = layout.cubic_base(); j < 2 + static_cast<std::size_t>(layout.symbols()); ++j)
        if (y[0].coef(j) != 0) {
          ++with_cubic;
          break;
        }
      for (int s = 0; s < 45; ++s) {
        const std::vector<double> eps = s < 25 ? std::vector<double>{grid[s % 5], grid[s / 5]}
                                               : std::vector<double>{u(rng), u(rng)};
        // The network at the point, exactly, and its derivative by the chain rule.
        Big x[2], term;
        for (int k = 0; k < 2; ++k) {
          x[k] = Big(v[k].c);
          mpfr_set_d(term.get(), v[k].a[static_cast<std::size_t>(k)], MPFR_RNDN);
          mpfr_mul_d(term.get(), term.get(), eps[static_cast<std::size_t>(k)], MPFR_RNDN);
          mpfr_add(x[k].get(), x[k].get(), term.get(), MPFR_RNDN);
        }
        Big a1[2], s1[2], a2[2], s2[2];
        for (int j = 0; j < 2; ++j) {
          Big z(h1.bias[j]);
          for (int k = 0; k < 2; ++k) {
            mpfr_mul_d(term.get(), x[k].get(), h1.weight(j, k), MPFR_RNDN);
            mpfr_add(z.get(), z.get(), term.get(), MPFR_RNDN);
          }
          a1[j] = act.value(z);
          s1[j] = act.slope(z);
        }
        for (int i = 0; i < 2; ++i) {
          Big z(h2.bias[i]);
          for (int j = 0; j < 2; ++j) {
            mpfr_mul_d(term.get(), a1[j].get(), h2.weight(i, j), MPFR_RNDN);
            mpfr_add(z.get(), z.get(), term.get(), MPFR_RNDN);
          }
          a2[i] = act.value(z);
          s2[i] = act.slope(z);
        }
        Big value(0.0);
        for (int i = 0; i < 2; ++i) {
          mpfr_mul_d(term.get(), a2[i].get(), out.weight(0, i), MPFR_RNDN);
          mpfr_add(value.get(), value.get(), term.get(), MPFR_RNDN);
        }
        auto check = [&](const LongAffine& form, const Big& exact, const char* what) {
          Big allowed, diff;
          const Big at = long_form_at(form, eps, 2, allowed, true);
          mpfr_sub(diff.get(), exact.get(), at.get(), MPFR_RNDN);
          mpfr_abs(diff.get(), diff.get(), MPFR_RNDN);
          ++checked;
          ASSERT_LE(mpfr_cmp(diff.get(), allowed.get()), 0)
              << act.name << " " << what << " on a box of half-width " << half << " at eps (" << eps[0] << ", "
              << eps[1] << "): off by " << diff.approx() << " > " << allowed.approx();
        };
        check(y[0], value, "value");
        for (int k = 0; k < 2; ++k) {
          // dy/dx_k = sum_i wo_i s2_i sum_j W2_ij s1_j W1_jk
          Big dk(0.0), inner, t2;
          for (int i = 0; i < 2; ++i) {
            mpfr_set_d(inner.get(), 0.0, MPFR_RNDN);
            for (int j = 0; j < 2; ++j) {
              mpfr_mul_d(t2.get(), s1[j].get(), h1.weight(j, k), MPFR_RNDN);
              mpfr_mul_d(t2.get(), t2.get(), h2.weight(i, j), MPFR_RNDN);
              mpfr_add(inner.get(), inner.get(), t2.get(), MPFR_RNDN);
            }
            mpfr_mul(inner.get(), inner.get(), s2[i].get(), MPFR_RNDN);
            mpfr_mul_d(inner.get(), inner.get(), out.weight(0, i), MPFR_RNDN);
            mpfr_add(dk.get(), dk.get(), inner.get(), MPFR_RNDN);
          }
          check(dy(0, k), dk, "tangent");
        }
      }
    }
    EXPECT_GT(checked, 50000) << act.name;
    // The third-order forms are in use: most outputs carry cubic symbols.
    EXPECT_GT(with_cubic, 200) << act.name;
  }
}
// One hidden layer whose inputs carry monomial parts, x_k = c_k + a_k eps_k +
// b_k T2(eps_k) + q_k eps_0 eps_1, in a third-order pass: the neurons'
// pre-activations have a non-input part H = Q with no fresh symbol, so the
// value's bound at a point is each neuron's own remainder, and at eps_k = 0,
// where T2 = -1, H is at its largest (H^2 = w^2): the one-sided square's
// centre and the fourth-order rest are checked where they are tight. The
// value and tangents contain MPFR's exact ones at zero tolerance.
TEST(MpfrKernels, ThirdOrderFormsOfInputsWithMonomialsContainTheExactValue) {
  const BounderOptions bo = second_order_options(2);
  const ScopedBounderOptions scope(bo);
  const LongMonomials layout{2, 2, true};
  const std::size_t width = 2 + static_cast<std::size_t>(layout.symbols());
  const std::size_t cross = 2 + static_cast<std::size_t>(affine_detail::monomial_index(0, 1, 2));
  std::mt19937_64 rng(82);
  std::uniform_real_distribution<double> u(-1, 1), w(0, 1);
  const double grid[] = {-1, -0.5, 0, 0.5, 1};
  for (const SmoothAct& act : kSmoothActs) {
    int checked = 0;
    for (int t = 0; t < 600; ++t) {
      Layer h1, out;
      h1.weight = Eigen::MatrixXd(3, 2);
      for (Eigen::Index i = 0; i < 6; ++i) h1.weight(i) = 1.5 * u(rng);
      h1.bias = Eigen::VectorXd(3);
      h1.bias << 2 * u(rng), 2 * u(rng), 2 * u(rng);
      h1.activation = act.a;
      out.weight = Eigen::MatrixXd(1, 3);
      out.weight << u(rng), u(rng), u(rng);
      out.bias = Eigen::VectorXd::Zero(1);
      const Network net = two_input_network({h1, out});
      const double half = 2 * std::pow(10.0, -3 * w(rng));
      Vec<LongAffine> v(2);
      double c[2], a[2], b[2], q[2];
      for (int k = 0; k < 2; ++k) {
        // H small against L in half the draws, where the third-order forms win
        // and the square of H is still above L's cube rest.
        const double hb = t % 2 ? 0.1 * half : half;
        c[k] = u(rng), a[k] = half * u(rng), b[k] = hb * u(rng), q[k] = 0.05 * hb * u(rng);
        v[k] = LongAffine(c[k]);
        v[k].a.assign(width, 0.0);
        v[k].a[static_cast<std::size_t>(k)] = a[k];
        v[k].a[2 + static_cast<std::size_t>(affine_detail::monomial_index(k, k, 2))] = b[k];
        v[k].a[cross] = q[k];
      }
      Mat<LongAffine> dv(2, 2);
      for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 2; ++j) dv(i, j) = LongAffine(i == j ? 1.0 : 0.0);
      set_long_monomials(layout);
      set_next_long_symbol(width);
      Vec<LongAffine> y;
      Mat<LongAffine> dy;
      net.forward<LongAffine>(v, dv, y, dy);
      set_long_monomials(LongMonomials{});
      for (int s = 0; s < 40; ++s) {
        const std::vector<double> eps = s < 25 ? std::vector<double>{grid[s % 5], grid[s / 5]}
                                               : std::vector<double>{u(rng), u(rng)};
        Big x[2], term;
        for (int k = 0; k < 2; ++k) {
          const double e = eps[static_cast<std::size_t>(k)];
          x[k] = Big(c[k]);
          mpfr_set_d(term.get(), e, MPFR_RNDN);
          mpfr_mul_d(term.get(), term.get(), e, MPFR_RNDN);
          mpfr_mul_ui(term.get(), term.get(), 2, MPFR_RNDN);
          mpfr_sub_ui(term.get(), term.get(), 1, MPFR_RNDN);  // T2(e)
          mpfr_mul_d(term.get(), term.get(), b[k], MPFR_RNDN);
          mpfr_add(x[k].get(), x[k].get(), term.get(), MPFR_RNDN);
          mpfr_set_d(term.get(), a[k], MPFR_RNDN);
          mpfr_mul_d(term.get(), term.get(), e, MPFR_RNDN);
          mpfr_add(x[k].get(), x[k].get(), term.get(), MPFR_RNDN);
          mpfr_set_d(term.get(), q[k], MPFR_RNDN);
          mpfr_mul_d(term.get(), term.get(), eps[0], MPFR_RNDN);
          mpfr_mul_d(term.get(), term.get(), eps[1], MPFR_RNDN);
          mpfr_add(x[k].get(), x[k].get(), term.get(), MPFR_RNDN);
        }
        Big value(0.0), d[2] = {Big(0.0), Big(0.0)};
        for (int j = 0; j < 3; ++j) {
          Big z(h1.bias[j]);
          for (int k = 0; k < 2; ++k) {
            mpfr_mul_d(term.get(), x[k].get(), h1.weight(j, k), MPFR_RNDN);
            mpfr_add(z.get(), z.get(), term.get(), MPFR_RNDN);
          }
          mpfr_mul_d(term.get(), act.value(z).get(), out.weight(0, j), MPFR_RNDN);
          mpfr_add(value.get(), value.get(), term.get(), MPFR_RNDN);
          const Big g1 = act.slope(z);
          for (int k = 0; k < 2; ++k) {
            mpfr_mul_d(term.get(), g1.get(), h1.weight(j, k) * 1.0, MPFR_RNDN);
            mpfr_mul_d(term.get(), term.get(), out.weight(0, j), MPFR_RNDN);
            mpfr_add(d[k].get(), d[k].get(), term.get(), MPFR_RNDN);
          }
        }
        auto check = [&](const LongAffine& form, const Big& exact, const char* what) {
          Big allowed, diff;
          const Big at = long_form_at(form, eps, 2, allowed, true);
          mpfr_sub(diff.get(), exact.get(), at.get(), MPFR_RNDN);
          mpfr_abs(diff.get(), diff.get(), MPFR_RNDN);
          ++checked;
          ASSERT_LE(mpfr_cmp(diff.get(), allowed.get()), 0)
              << act.name << " " << what << " at half " << half << ", eps (" << eps[0] << ", " << eps[1]
              << "): off by " << diff.approx() << " > " << allowed.approx();
        };
        check(y[0], value, "value");
        for (int k = 0; k < 2; ++k) check(dy(0, k), d[k], "tangent");
      }
    }
    EXPECT_GT(checked, 60000) << act.name;
  }
}
// Each Taylor form of one neuron (verify/neuron_forms.hpp), called directly on
// a pre-activation with input symbols, monomials, cubic symbols, fresh symbols
// and a remainder: the output form evaluated at a point, with every symbol at
// its value (the fresh ones too, as the pass's later layers use them), plus or
// minus the returned remainder holds MPFR's exact activation (or slope) at
// the pre-activation's value there, at zero tolerance. With nothing left free
// the check is as sharp as each rest term: the points include the symbols'
// extremes (eps_k = 0, where T2 = -1; eta = +-1; the remainder at +-e), and the
// non-input part ranges from none to the input part's size.
TEST(MpfrKernels, NeuronTaylorFormsHoldTheExactValueAtEveryPoint) {
  using namespace neuron_forms;
  struct Fn {
    const char* name;
    BigFn exact;
    double (*second)(const Long&, const Rows&, const Expansion&, double*, double);
    double (*third)(const Long&, const Rows&, const Expansion&, double*, double*, double);
    Expansion (*expand)(const Long&, const Rows&);
  };
  using namespace affine_detail;
  const Fn fns[] = {
      {"tanh", big_tanh, activation_second<TanhFns>, activation_third<TanhFns>, expansion<TanhFns>},
      {"sigmoid", big_sigmoid, activation_second<SigmoidFns>, activation_third<SigmoidFns>, expansion<SigmoidFns>},
      {"softplus", big_softplus, activation_second<SoftplusFns>, activation_third<SoftplusFns>,
       expansion<SoftplusFns>},
      {"tanh'", big_tanh_derivative, activation_second<TanhSlopeFns>, activation_third<TanhSlopeFns>,
       expansion<TanhSlopeFns>},
      {"sigmoid'", big_sigmoid_derivative, activation_second<SigmoidSlopeFns>, activation_third<SigmoidSlopeFns>,
       expansion<SigmoidSlopeFns>},
  };
  std::mt19937_64 rng(83);
  std::uniform_real_distribution<double> u(-1, 1), w(0, 1);
  const double ratios[] = {0.0, 0.03, 0.3, 1.0};
  for (const Fn& fn : fns) {
    int checked = 0, forms[2] = {0, 0};
    for (int t = 0; t < 1500; ++t) {
      const Eigen::Index d = 1 + t % 3;
      const Rows rows{d, monomial_count(d), cubic_count(d)};
      const Eigen::Index F = 2, base = 1 + d + rows.md + rows.mc, D = base + F;
      const double s = std::pow(10.0, 0.5 - 3.5 * w(rng));
      const double rq = ratios[t / 3 % 4], rf = ratios[t / 12 % 4], re = 0.5 * ratios[t / 48 % 4];
      std::vector<double> x(static_cast<std::size_t>(D));
      x[0] = 3 * u(rng);
      for (Eigen::Index j = 1; j < D; ++j)
        x[static_cast<std::size_t>(j)] = s * u(rng) * (j <= d ? 1.0 : j < base ? rq : rf);
      const Long pre{x.data(), D, s * re * w(rng)};
      const Expansion ex = fn.expand(pre, rows);
      std::vector<double> out2(static_cast<std::size_t>(D)), out3(static_cast<std::size_t>(D));
      double kept = 0;
      const double e2 = fn.second(pre, rows, ex, out2.data(), std::numeric_limits<double>::infinity());
      const double e3 = fn.third(pre, rows, ex, out3.data(), &kept, std::numeric_limits<double>::infinity());
      // A column as a LongAffine over the input symbols, monomials and cubic
      // symbols (long_form_at evaluates them), the fresh rows added apart.
      auto value_at = [&](const double* a, double rem, const std::vector<double>& eps, const double* eta,
                          Big& allowed) {
        Big r = column_at(a, base, d, true, rem, eps, allowed);
        add_products(r, a + base, eta, F);
        return r;
      };
      for (int p = 0; p < 24; ++p) {
        std::vector<double> eps(static_cast<std::size_t>(d));
        for (Eigen::Index k = 0; k < d; ++k) {
          const int g = (p >> k) % 3;  // -1, 0, 1 first, then random
          eps[static_cast<std::size_t>(k)] = p < 12 ? g - 1.0 : u(rng);
        }
        const double eta[2] = {p % 2 ? 1.0 : -1.0, p % 3 == 0 ? u(rng) : (p % 4 < 2 ? 1.0 : -1.0)};
        const double E = (p % 3 - 1) * pre.e;
        Big unused, z = value_at(x.data(), 0.0, eps, eta, unused), exact;
        mpfr_add_d(z.get(), z.get(), E, MPFR_RNDN);
        exact = fn.exact(z);
        const std::pair<const std::vector<double>*, double> results[] = {{&out2, e2}, {&out3, e3}};
        for (int o = 0; o < 2; ++o) {
          if (!std::isfinite(results[o].second)) continue;
          ++forms[o];
          Big allowed, diff;
          const Big at = value_at(results[o].first->data(), results[o].second, eps, eta, allowed);
          mpfr_sub(diff.get(), exact.get(), at.get(), MPFR_RNDN);
          mpfr_abs(diff.get(), diff.get(), MPFR_RNDN);
          ++checked;
          ASSERT_LE(mpfr_cmp(diff.get(), allowed.get()), 0)
              << fn.name << (o ? " third" : " second") << " order, d = " << d << ", scale " << s << ", ratios "
              << rq << " " << rf << " " << re << ", point " << p << ": off by " << diff.approx() << " > "
              << allowed.approx();
        }
      }
    }
    EXPECT_GT(checked, 60000) << fn.name;
    EXPECT_GT(forms[1], 30000) << fn.name;  // the third-order forms are made
  }
}

// The first-order form's linearization floor (neuron_forms::linearization_floor)
// is below the remainder activation_long returns over the same range, and
// close to it where the range is narrow and the argument has no remainder
// (there the activation is nearly quadratic, for which the floor is exact); and value_forms_into, which makes
// the first-order form only where the floor does not show it loses, gives the
// form and remainder of making it first and then the second- and third-order
// forms where they beat it, bit for bit, with both branches taken.
TEST(MpfrKernels, LinearizationFloorIsBelowTheRemainderAndSkipsOnlyLosingForms) {
  using namespace neuron_forms;
  using namespace affine_detail;
  struct Fn {
    const char* name;
    double (*first)(const Long&, double*, double);
    double (*floor)(const Interval&);
    Expansion (*expand)(const Long&, const Rows&);
    double (*second)(const Long&, const Rows&, const Expansion&, double*, double);
    void (*third)(const Long&, const Rows&, const Expansion&, double*, double*, double&);
    double (*value)(const Long&, const Rows&, const Expansion&, double*, double*);
  };
  const Fn fns[] = {
      {"tanh", activation_long<TanhFns>, linearization_floor<TanhFns>, expansion<TanhFns>, activation_second<TanhFns>,
       third_order_into<TanhFns>, value_forms_into<TanhFns>},
      {"sigmoid", activation_long<SigmoidFns>, linearization_floor<SigmoidFns>, expansion<SigmoidFns>,
       activation_second<SigmoidFns>, third_order_into<SigmoidFns>, value_forms_into<SigmoidFns>},
      {"softplus", activation_long<SoftplusFns>, linearization_floor<SoftplusFns>, expansion<SoftplusFns>,
       activation_second<SoftplusFns>, third_order_into<SoftplusFns>, value_forms_into<SoftplusFns>},
      {"tanh'", activation_long<TanhSlopeFns>, linearization_floor<TanhSlopeFns>, expansion<TanhSlopeFns>,
       activation_second<TanhSlopeFns>, third_order_into<TanhSlopeFns>, value_forms_into<TanhSlopeFns>},
      {"sigmoid'", activation_long<SigmoidSlopeFns>, linearization_floor<SigmoidSlopeFns>,
       expansion<SigmoidSlopeFns>, activation_second<SigmoidSlopeFns>, third_order_into<SigmoidSlopeFns>,
       value_forms_into<SigmoidSlopeFns>},
  };
  std::mt19937_64 rng(97);
  std::uniform_real_distribution<double> u(-1, 1), w(0, 1);
  const double inf = std::numeric_limits<double>::infinity();
  for (const Fn& fn : fns) {
    int close = 0, narrow = 0, skipped = 0, first_kept = 0;
    for (int t = 0; t < 4000; ++t) {
      const Eigen::Index d = 1 + t % 3;
      const Rows rows{d, monomial_count(d), t % 2 ? cubic_count(d) : 0};
      const Eigen::Index D = 1 + d + rows.md + rows.mc + 3;
      const double s = std::pow(10.0, 0.7 - 4.0 * w(rng));
      std::vector<double> x(static_cast<std::size_t>(D));
      x[0] = 4 * u(rng);
      for (Eigen::Index j = 1; j < D; ++j) x[static_cast<std::size_t>(j)] = s * u(rng) * (j <= d ? 1.0 : 0.3 * w(rng));
      // A remainder on a quarter of them (in a network pass the pre-activations
      // carry their errors as fresh symbols, and a remainder of rounding only).
      const bool with_e = t % 4 == 3;
      const Long pre{x.data(), D, with_e ? s * 0.1 * w(rng) : 0.0};
      std::vector<double> ref(static_cast<std::size_t>(D)), scratch(ref.size()), got(ref.size()), scratch2(ref.size());
      // The range activation_long linearizes over, and its remainder there.
      const double R = up(pre.radius() + pre.e);
      const Interval X = Interval::outward(x[0] - R, x[0] + R);
      const double rem1 = fn.first(pre, ref.data(), inf);
      const double floor = fn.floor(X);
      ASSERT_LE(floor, rem1) << fn.name << " over [" << X.lo() << ", " << X.hi() << "]";
      if (s < 1e-2 && !with_e) {
        ++narrow;
        close += floor >= 0.9 * rem1;
      }
      // Made first, then the Taylor forms where they beat it.
      const Expansion ex = fn.expand(pre, rows);
      double rem = rem1;
      const double e2 = fn.second(pre, rows, ex, scratch.data(), rem);
      if (e2 < rem) {
        ref = scratch;
        rem = e2;
      }
      first_kept += rem == rem1;
      skipped += floor > e2;
      fn.third(pre, rows, ex, ref.data(), scratch.data(), rem);
      const double rem_got = fn.value(pre, rows, ex, got.data(), scratch2.data());
      ASSERT_EQ(rem_got, rem) << fn.name << " t = " << t;
      for (Eigen::Index j = 0; j < D; ++j)
        ASSERT_EQ(got[static_cast<std::size_t>(j)], ref[static_cast<std::size_t>(j)]) << fn.name << " t = " << t;
    }
    // The floor is within 10% of the remainder on most narrow ranges, and both
    // of value_forms_into's branches are taken.
    EXPECT_GT(close, narrow * 3 / 4) << fn.name << ": " << close << " of " << narrow;
    EXPECT_GT(skipped, 400) << fn.name;
    EXPECT_GT(first_kept, 100) << fn.name;
  }
}

// A slope times a tangent entry (neuron_forms::SlopeProduct), the
// slope and the tangent with input symbols, monomials, cubic symbols, shared
// fresh symbols and the tangent's own rows: at points of the symbols' cube
// (their extremes first) the form written, plus or minus the remainder
// returned, holds the exact product of the two forms' values there (MPFR, zero
// tolerance); where the remainder returned is the first-order product's, the
// form is the first-order one bit for bit (the second-order form is made in
// place and undone where its rounding term loses), and otherwise below it.
// The input parts range from several times the rest's size down to 1e-12 of
// it, where the two remainders are close.
TEST(MpfrKernels, SlopeTimesTangentHoldsTheExactProduct) {
  using namespace neuron_forms;
  using namespace affine_detail;
  std::mt19937_64 rng(101);
  std::uniform_real_distribution<double> u(-1, 1), w(0, 1);
  const double input_scale[] = {1.0, 1e-3, 1e-12};
  int first = 0, second = 0, checked = 0;
  for (int t = 0; t < 1200; ++t) {
    const Eigen::Index d = 1 + t % 3;
    const Rows rows{d, monomial_count(d), t % 2 ? cubic_count(d) : 0};
    const Eigen::Index base = 1 + d + rows.md + rows.mc, F = 2, D = base + F, Do = t % 4 == 0 ? 0 : 2;
    const double li = input_scale[t / 2 % 3], sc = std::pow(10.0, -3.0 * w(rng));
    std::vector<double> sa(static_cast<std::size_t>(D)), yS(sa.size()), yO(static_cast<std::size_t>(std::max<Eigen::Index>(Do, 1)));
    sa[0] = u(rng);
    yS[0] = 3 * u(rng);
    for (Eigen::Index j = 1; j < D; ++j) {
      const double k = j <= d ? li : j < base ? 0.3 : 0.1;
      sa[static_cast<std::size_t>(j)] = sc * k * u(rng);
      yS[static_cast<std::size_t>(j)] = sc * k * u(rng);
    }
    for (Eigen::Index j = 0; j < Do; ++j) yO[static_cast<std::size_t>(j)] = sc * u(rng);
    const Long s{sa.data(), D, t % 3 == 0 ? sc * 0.1 * w(rng) : 0.0};
    const double ye = t % 5 == 0 ? sc * 0.1 * w(rng) : 0.0;
    std::vector<double> o1S(sa.size()), o1O(yO.size()), oS(sa.size()), oO(yO.size());
    const double r1 = SlopeProduct(s, nullptr).times(yS.data(), yO.data(), Do, ye, o1S.data(), o1O.data());
    const double r = SlopeProduct(s, &rows).times(yS.data(), yO.data(), Do, ye, oS.data(), oO.data());
    if (r == r1) {
      ++first;
      for (std::size_t j = 0; j < oS.size(); ++j) ASSERT_EQ(oS[j], o1S[j]) << "t = " << t << ", row " << j;
    } else {
      ++second;
      ASSERT_LT(r, r1) << "t = " << t;
    }
    // The forms' values at a point: input symbols, their monomials and cubic
    // symbols (long_form_at), the shared fresh symbols eta and the own rows' nu.
    auto at = [&](const double* a, const double* own, Eigen::Index no, double rem, const std::vector<double>& eps,
                  const double* eta, const double* nu, Big& allowed) {
      Big v = column_at(a, base, d, rows.mc > 0, rem, eps, allowed);
      add_products(v, a + base, eta, F);
      add_products(v, own, nu, no);
      return v;
    };
    for (int p = 0; p < 16; ++p) {
      std::vector<double> eps(static_cast<std::size_t>(d));
      for (Eigen::Index k = 0; k < d; ++k) eps[static_cast<std::size_t>(k)] = p < 8 ? ((p >> k) % 3) - 1.0 : u(rng);
      const double eta[2] = {p % 2 ? 1.0 : -1.0, p < 8 ? (p % 4 < 2 ? 1.0 : -1.0) : u(rng)};
      const double nu[2] = {p % 3 ? 1.0 : -1.0, u(rng)};
      Big unused, sv = at(sa.data(), nullptr, 0, 0.0, eps, eta, nu, unused),
                  yv = at(yS.data(), yO.data(), Do, 0.0, eps, eta, nu, unused), exact, diff, allowed;
      mpfr_add_d(sv.get(), sv.get(), (p % 3 - 1) * s.e, MPFR_RNDN);
      mpfr_add_d(yv.get(), yv.get(), ((p + 1) % 3 - 1) * ye, MPFR_RNDN);
      mpfr_mul(exact.get(), sv.get(), yv.get(), MPFR_RNDN);
      const Big got = at(oS.data(), oO.data(), Do, r, eps, eta, nu, allowed);
      mpfr_sub(diff.get(), exact.get(), got.get(), MPFR_RNDN);
      mpfr_abs(diff.get(), diff.get(), MPFR_RNDN);
      ++checked;
      ASSERT_LE(mpfr_cmp(diff.get(), allowed.get()), 0)
          << "t = " << t << ", point " << p << ": off by " << diff.approx() << " > " << allowed.approx();
    }
  }
  EXPECT_GT(first, 100);
  EXPECT_GT(second, 100);
  EXPECT_EQ(checked, 1200 * 16);
}

// The activations' higher derivatives as polynomials in T = tanh or u =
// sigmoid - 1/2 (affine_detail::kTanh3 .. kSigmoid5) are the chain rule's:
// d/dx p(T) = p'(T) (1 - T^2) and d/dx p(u) = p'(u) (1/4 - u^2), from tanh' =
// 1 - T^2 and sigmoid' = 1/4 - u^2, coefficient for coefficient; and each range
// enclosure over x (g3_over_x, g2_over_x, FourthDerivative::over_x) contains
// that derivative at sampled points, evaluated in MPFR at MPFR's tanh or
// sigmoid, at zero tolerance, and is tight: within 2% of the sampled range's
// width of its ends (the factored forms' interval evaluation, which these
// replace, is several times wider where the factors move apart).
std::vector<double> chain_rule(const std::vector<double>& p, double q0) {
  // p'(y) (q0 - y^2)
  std::vector<double> r(p.size() + 1, 0.0);
  for (std::size_t k = 1; k < p.size(); ++k) {
    r[k - 1] += q0 * static_cast<double>(k) * p[k];
    r[k + 1] -= static_cast<double>(k) * p[k];
  }
  while (r.size() > 1 && r.back() == 0) r.pop_back();
  return r;
}

Big big_poly(const std::vector<double>& c, const Big& y) {
  Big r(0.0);
  for (std::size_t k = c.size(); k-- > 0;) {
    mpfr_mul(r.get(), r.get(), y.get(), MPFR_RNDN);
    mpfr_add_d(r.get(), r.get(), c[k], MPFR_RNDN);
  }
  return r;
}

TEST(MpfrKernels, DerivativeRangesContainTheExactDerivativesTightly) {
  using namespace affine_detail;
  // tanh' = 1 - T^2, sigmoid' = 1/4 - u^2; derivatives 2 to 5 by the chain rule.
  std::vector<std::vector<double>> th{{}, {1, 0, -1}}, sg{{}, {0.25, 0, -1}};
  for (int k = 2; k <= 5; ++k) {
    th.push_back(chain_rule(th.back(), 1.0));
    sg.push_back(chain_rule(sg.back(), 0.25));
  }
  auto same = [](const Poly& p, const std::vector<double>& c) {
    if (static_cast<std::size_t>(p.deg) + 1 != c.size()) return false;
    for (int k = 0; k <= p.deg; ++k)
      if (p.c[k] != c[static_cast<std::size_t>(k)]) return false;
    return true;
  };
  EXPECT_TRUE(same(kTanh3, th[3]));
  EXPECT_TRUE(same(kTanh4, th[4]));
  EXPECT_TRUE(same(kTanh5, th[5]));
  EXPECT_TRUE(same(kSigmoid2, sg[2]));
  EXPECT_TRUE(same(kSigmoid3, sg[3]));
  EXPECT_TRUE(same(kSigmoid4, sg[4]));
  EXPECT_TRUE(same(kSigmoid5, sg[5]));

  struct Range {
    const char* name;
    std::function<Interval(const Interval&)> enclose;
    bool tanh;
    int order;
  };
  const Range ranges[] = {
      {"tanh'''", [](const Interval& x) { return TanhFns::g3_over_x(x); }, true, 3},
      {"tanh''' (slope's g'')", [](const Interval& x) { return TanhSlopeFns::g2_over_x(x); }, true, 3},
      {"tanh''''", [](const Interval& x) { return TanhSlopeFns::g3_over_x(x); }, true, 4},
      {"tanh'''' (fourth)", [](const Interval& x) { return FourthDerivative<TanhFns>::over_x(x); }, true, 4},
      {"tanh^(5)", [](const Interval& x) { return FourthDerivative<TanhSlopeFns>::over_x(x); }, true, 5},
      {"sigmoid'' (softplus''')", [](const Interval& x) { return SoftplusFns::g3_over_x(x); }, false, 2},
      {"sigmoid'''", [](const Interval& x) { return SigmoidFns::g3_over_x(x); }, false, 3},
      {"sigmoid''' (slope's g'')", [](const Interval& x) { return SigmoidSlopeFns::g2_over_x(x); }, false, 3},
      {"sigmoid''''", [](const Interval& x) { return SigmoidSlopeFns::g3_over_x(x); }, false, 4},
      {"sigmoid'''' (fourth)", [](const Interval& x) { return FourthDerivative<SoftplusFns>::over_x(x); }, false, 3},
      {"sigmoid^(5)", [](const Interval& x) { return FourthDerivative<SigmoidSlopeFns>::over_x(x); }, false, 5},
  };
  std::mt19937_64 rng(81);
  std::uniform_real_distribution<double> u(-1, 1), w(0, 1);
  for (const Range& r : ranges) {
    const std::vector<double>& p = (r.tanh ? th : sg)[static_cast<std::size_t>(r.order)];
    const double scale = r.tanh ? 3.0 : 6.0;
    int checked = 0, tight = 0;
    for (int t = 0; t < 300; ++t) {
      const double c = scale * u(rng), h = scale * std::pow(10.0, -4 * w(rng));
      const Interval X(c - h, c + h), Y = r.enclose(X);
      double smin = std::numeric_limits<double>::infinity(), smax = -smin;
      constexpr int kSamples = 400;
      for (int s = 0; s <= kSamples; ++s) {
        const double x = s == kSamples ? X.hi() : X.lo() + (X.hi() - X.lo()) * s / kSamples;
        const Big y = r.tanh ? big_tanh(Big(x)) : [&] {
          Big v = big_sigmoid(Big(x));
          mpfr_sub_d(v.get(), v.get(), 0.5, MPFR_RNDN);
          return v;
        }();
        const Big exact = big_poly(p, y);
        ++checked;
        ASSERT_TRUE(exact.ge(Y.lo()) && exact.le(Y.hi()))
            << r.name << " at " << x << " = " << exact.approx() << " outside [" << Y.lo() << ", " << Y.hi()
            << "] over [" << X.lo() << ", " << X.hi() << "]";
        smin = std::min(smin, exact.approx());
        smax = std::max(smax, exact.approx());
      }
      const double slack = 0.02 * (smax - smin) + 1e-12 * (1 + std::fabs(smax));
      if (smin - Y.lo() <= slack && Y.hi() - smax <= slack) ++tight;
    }
    EXPECT_GT(checked, 100000) << r.name;
    EXPECT_EQ(tight, 300) << r.name;
  }

  // The point evaluations under the ranges: horner_at's rounding bound and
  // near_point's mean-value bound hold p at zero tolerance (MPFR at the point,
  // and at sampled points of near_point's interval).
  const std::pair<const Poly*, const std::vector<double>*> polys[] = {
      {&kTanh3, &th[3]}, {&kTanh4, &th[4]}, {&kTanh5, &th[5]}, {&kSigmoid2, &sg[2]},
      {&kSigmoid3, &sg[3]}, {&kSigmoid4, &sg[4]}, {&kSigmoid5, &sg[5]}};
  for (const auto& [P, c] : polys) {
    const Poly dP = derivative(*P);
    for (int t = 0; t < 20000; ++t) {
      const double y = t % 2 ? u(rng) : u(rng) * std::pow(10.0, -6 * w(rng));
      const Interval v = horner_at(*P, y);
      const Big exact = big_poly(*c, Big(y));
      ASSERT_TRUE(exact.ge(v.lo()) && exact.le(v.hi())) << "horner_at(deg " << P->deg << ", " << y << ")";
      const double h = std::pow(10.0, -3 - 9 * w(rng)), m = y * (1 - h);
      const Interval n = near_point(*P, dP, m, h);
      for (const double z : {m - h, m + h, m + h * u(rng)}) {
        const Big ez = big_poly(*c, Big(z));
        ASSERT_TRUE(ez.ge(n.lo()) && ez.le(n.hi())) << "near_point(deg " << P->deg << ", " << m << ", " << h << ")";
      }
    }
  }
}

}  // namespace
}  // namespace asnde

namespace asnde {
namespace {

// linear_cross_bound against the exact vertex maximum of |Lx| B + A |Ly|
// (MPFR, zero tolerance). At the sign pattern sigma_k = sign(B x_k + s A y_k)
// the maximum equals the larger of the two sums exactly, so a computed sum that
// rounds below it (about half the draws) fails without the rounding widening.
// It is never above the factors-apart bound B |x|_1 + A |y|_1 by more than
// rounding, and half of it for opposite sign patterns.
TEST(MpfrKernels, LinearCrossBoundHoldsTheExactVertexMaximum) {
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> u(-1, 1), w(0, 1);
  int below_apart = 0;
  for (int t = 0; t < 20000; ++t) {
    const int n = 1 + t % 8;
    std::vector<double> x(n), y(n);
    for (int k = 0; k < n; ++k) {
      x[k] = u(rng) * std::pow(10.0, -3 * w(rng));
      y[k] = (t % 5 == 0 ? 0.0 : u(rng)) * std::pow(10.0, -3 * w(rng));
    }
    const double A = std::pow(10.0, 4 * w(rng) - 2), B = std::pow(10.0, 4 * w(rng) - 2);
    const double sx = affine_detail::abs_sum(x.data(), n) * (1 + 4 * n * affine_detail::kU);
    const double sy = affine_detail::abs_sum(y.data(), n) * (1 + 4 * n * affine_detail::kU);
    const double bound = affine_detail::linear_cross_bound(x.data(), y.data(), n, A, B, sx, sy);
    ASSERT_TRUE(std::isfinite(bound));
    // The exact maximum over the vertices: |sigma . x| B + |sigma . y| A.
    Big best(0.0);
    for (int mask = 0; mask < (1 << n); ++mask) {
      Big lx(0.0), ly(0.0), t1, t2;
      for (int k = 0; k < n; ++k) {
        const double s = (mask >> k) & 1 ? 1.0 : -1.0;
        mpfr_set_d(t1.get(), x[k] * s, MPFR_RNDN);  // exact: a sign
        mpfr_add(lx.get(), lx.get(), t1.get(), MPFR_RNDN);
        mpfr_set_d(t1.get(), y[k] * s, MPFR_RNDN);
        mpfr_add(ly.get(), ly.get(), t1.get(), MPFR_RNDN);
      }
      mpfr_abs(lx.get(), lx.get(), MPFR_RNDN);
      mpfr_abs(ly.get(), ly.get(), MPFR_RNDN);
      mpfr_mul_d(t1.get(), lx.get(), B, MPFR_RNDN);
      mpfr_mul_d(t2.get(), ly.get(), A, MPFR_RNDN);
      mpfr_add(t1.get(), t1.get(), t2.get(), MPFR_RNDN);
      if (mpfr_cmp(t1.get(), best.get()) > 0) best = t1;
    }
    ASSERT_TRUE(best.le(bound)) << "n " << n << ": exact " << best.approx() << " above " << bound;
    const double apart = B * sx + A * sy;
    EXPECT_LE(bound, apart * (1 + 1e-12)) << n;
    if (bound < 0.999 * apart) ++below_apart;
  }
  EXPECT_GT(below_apart, 8000);  // n > 1 and y != 0 with random sign patterns: mostly tighter
  // Opposite patterns: x = (1, 1), y = (1, -1), A = B = 1: 2 (apart: 4).
  const double x2[2] = {1, 1}, y2[2] = {1, -1};
  const double b2 = affine_detail::linear_cross_bound(x2, y2, 2, 1.0, 1.0, 2.0, 2.0);
  EXPECT_GE(b2, 2.0);
  EXPECT_LT(b2, 2.0 + 1e-14);
  // Not finite: inf.
  EXPECT_TRUE(std::isinf(affine_detail::linear_cross_bound(x2, y2, 2, std::numeric_limits<double>::infinity(), 1.0,
                                                           2.0, 2.0)));
}

}  // namespace
}  // namespace asnde
