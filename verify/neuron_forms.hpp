#pragma once
// One neuron's forms in the network pass on long affine forms
// (verify/affine_network.cpp): an activation's value and slope from its
// pre-activation, and a slope times a tangent entry, each as a long form (a
// column: centre, coefficients) and a remainder. First order: the chord's or
// the tangent's linearization over the argument's range. Second and third
// order: Taylor forms that keep the products of the box's input symbols as
// monomials and cubic symbols (docs/verifier.md, "Second order", "Third
// order"). Each function returns a remainder that bounds, rounding included,
// how far the form's value at a point of the symbols' cube may be from the
// exact one; the tests call them directly (tests/test_neuron_forms.cpp).
#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Core>

#include "models/activation.hpp"
#include "verify/affine.hpp"

namespace asnde::neuron_forms {

using affine_detail::abs_sum;

// A long form held in a column, with its remainder.
struct Long {
  const double* a;  // centre a[0], coefficients a[1..D-1]
  Eigen::Index D;
  double e;
  // sum_j |a_j| (any summation order: the callers' bounds go through up()).
  double radius() const { return D > 1 ? abs_sum(a + 1, D - 1) : 0.0; }
};

using CMap = Eigen::Map<const Eigen::VectorXd>;
using VMap = Eigen::Map<Eigen::VectorXd>;
// A bound of sum_j |fl(c y_j)| from c and sum_j |y_j|: each |fl(c y_j)| <= (1 + u) |c| |y_j|.
inline double product_magnitude(double c, double sum_abs) { return std::fabs(c) * sum_abs * (1.0 + 0x1p-50); }


// ---------------------------------------------------------------------------
// Second- and third-order forms. Rows 1..d are the input symbols (L), rows
// d+1..d+md their monomials (Q, affine_detail::monomial_index), in a third-order
// pass rows d+md+1..d+md+mc their cubic symbols (affine_detail::cubic_index),
// the rest fresh symbols; H is every row after L, and H' every row after Q. The
// products of the input parts are kept as monomials (L L) and, in a third-order
// pass, as cubic symbols (L Q, L L L) instead of going to a fresh symbol, so
// that the curvature of all neurons is carried with its sign and what remains
// for fresh symbols is of third order (fourth in a third-order pass, but for
// the products with fresh symbols).
struct Rows {
  Eigen::Index d = 0, md = 0, mc = 0;  // input symbols, monomials, cubic symbols (0: not kept)
  // |H'|: the rows after the monomials of a column of D rows.
  double after_monomials(const double* a, Eigen::Index D) const {
    const Eigen::Index from = 1 + d + md;
    return D > from ? abs_sum(a + from, D - from) : 0.0;
  }
  double monomials(const double* a, Eigen::Index D) const {
    return md > 0 ? abs_sum(a + 1 + d, std::min(md, D - 1 - d)) : 0.0;
  }
};


// What a neuron's Taylor forms share, from its pre-activation x: the input
// part's and the rest's magnitudes l = |L| and h = |H|, the bound R of
// |delta| = |x - c|, x's range X = c +- R, and the library function (tanh or
// sigmoid: Fns::base) at the centre and over X. The value's and the slope's
// second- and third-order forms take it from one evaluation.
struct Expansion {
  double l = 0, h = 0, R = 0;
  Interval X, base_c, base_X;
  bool finite = false;  // X finite; the forms are not made otherwise
};
template <class Fns>
Expansion expansion(const Long& x, const Rows& rows) {
  Expansion ex;
  ex.l = abs_sum(x.a + 1, rows.d);
  ex.h = abs_sum(x.a + 1 + rows.d, x.D - 1 - rows.d);
  ex.R = affine_detail::up(ex.l + ex.h + x.e);
  ex.X = Interval::outward(x.a[0] - ex.R, x.a[0] + ex.R);
  ex.finite = std::isfinite(ex.X.lo()) && std::isfinite(ex.X.hi());
  if (ex.finite) {
    ex.base_c = Fns::base(Interval(x.a[0]));
    ex.base_X = Fns::base(ex.X);
  }
  return ex;
}

// out = alpha x + zeta, returning the rounding bound of the operation.
double affine_map(const Long& x, double alpha, double zeta, double* out);
// out = alpha x + zeta for the linearization L of g over the range of x; returns
// the remainder alpha e_x + delta (+ rounding).
double linearized_long(const Long& x, const affine_detail::Linearization& L, double* out);
// The activation Fns over the range of x, linearized (affine_detail::linearize);
// inf where no linearization over that range could beat `beat` (then nothing
// is written; linearization_floor).
template <class Fns>
double activation_long(const Long& x, double* out, double beat = std::numeric_limits<double>::infinity());
// A lower bound of the remainder of every linearization alpha t + beta of the
// function Fns::from_base(.).g over X (of delta, the half-width of the range of
// g - alpha t, whatever alpha): from the second divided difference at X's ends
// and a point q inside (0 where X is not finite).
template <class Fns>
double linearization_floor(const Interval& X);
// A 1.1 activation's value (slope = false) or slope, linearized over x's range.
double generic_activation_long(const Long& x, Activation a, double p, bool slope, double* out);
// out = 1 - x^2 (tanh') or x - x^2 (sigmoid') from the value x.
double slope_from_value(const Long& t, bool sigmoid_form, double* out);
// The slope s times a tangent entry y (split in shared rows yS and own rows yO),
// SlopeProduct(s, rows).times(y):
// the first-order product and, in a second-order pass (rows given), the one
// with the input parts' products kept where its remainder is smaller; the
// remainder of the form written returned.
struct SlopeProduct {
  Long s;
  const Rows* rows;  // null: first order only
  // sum |s_j| over all rows, over the input symbols, the rest, and the rows after the monomials
  double all = 0, inputs = 0, rest = 0, after_monomials = 0;
  SlopeProduct(const Long& slope, const Rows* rows);
  double times(const double* yS, const double* yO, Eigen::Index Do, double ye, double* outS, double* outO) const;
};
// out += a L_x Q_y as linear and cubic terms where the pass keeps cubic symbols.
double add_linear_times_monomials(const Rows& r, const double* x, const double* y, double a, double* out);
// The second-order Taylor form of the activation Fns; inf where it would not
// beat `beat` (then nothing is written).
template <class Fns>
double activation_second(const Long& x, const Rows& rows, const Expansion& ex, double* out,
                         double beat = std::numeric_limits<double>::infinity());
// The third-order Taylor form (a third-order pass only); the magnitude of the
// kept cube in kept; inf where its remainder plus half of kept would not beat
// `beat`.
template <class Fns>
double activation_third(const Long& x, const Rows& rows, const Expansion& ex, double* out, double* kept,
                        double beat = std::numeric_limits<double>::infinity());
// 1 - t^2 or t - t^2 from the value t with its input parts' products kept.
double slope_from_value_second(const Long& t, const Rows& rows, bool sigmoid_form, double* out);
// The third-order form into out where it beats the form there (remainder rem).
template <class Fns>
void third_order_into(const Long& pre, const Rows& rows, const Expansion& ex, double* out, double* scratch,
                      double& rem);
// The value's form of a second-order pass: the best of the first-order form
// (activation_long) and the second- and third-order Taylor forms, the
// first-order one not made where it cannot win (linearization_floor); its
// remainder returned.
template <class Fns>
double value_forms_into(const Long& pre, const Rows& rows, const Expansion& ex, double* out, double* scratch);

}  // namespace asnde::neuron_forms
