#pragma once
// What Graph::forward (models/graph_impl.hpp) needs of the verifier's scalars:
// the activations over an Interval (their enclosures, verify/activation_bounds.hpp,
// the Clarke hull at a kink), and products of an affine form with a constant as
// the forms' exact scalings (scaled / divided: no bilinear term). Included before
// graph_impl.hpp wherever a graph is evaluated on these types.
#include "verify/activation_bounds.hpp"
#include "verify/affine.hpp"
#include "verify/interval.hpp"

namespace asnde {

inline void activate(Activation a, double p, const Interval& z, Interval& value, Interval& derivative) {
  value = activation_value_over(a, p, z);
  derivative = activation_slope_over(a, p, z);
}

inline Affine graph_mul_const(const Affine& x, double c) { return scaled(x, c); }
inline Affine graph_div_const(const Affine& x, double c) { return divided(x, c); }

}  // namespace asnde

#include "models/graph_impl.hpp"
