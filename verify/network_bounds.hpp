#pragma once
// Rigorous enclosures of a network's value and of its Jacobian over a box of its
// inputs, by midpoint-radius interval propagation (plain IBP; the baseline and
// the fallback bounder of the verifier).
//
// Intervals are held as [mid - rad, mid + rad] with vectors / matrices of
// midpoints and radii, so each layer is one floating-point matrix product for the
// midpoints and one for the radii (Rump, "Fast and parallel interval arithmetic",
// BIT 39 (1999) 534-554):
//   W [c +- r] + b  is inside  [fl(W c + b) +- rad],
//   rad >= |W| r + gamma_{k+1} (|W| |c| + |b|) + (k + 1) eta,
// with gamma_k = k u / (1 - k u), u = 2^-53, eta = 2^-1074 (underflow), k the inner
// dimension: the error bound of a dot product in any summation order, fused
// multiply-adds included (Higham, Accuracy and Stability, 2nd ed., Sec. 3.1). The
// radius itself is computed in round-to-nearest from nonnegative terms and then
// inflated by (1 + gamma_{k+3}) and one ulp, which covers its own rounding. The
// activations and their derivatives go through the outward-rounded Interval
// scalar (interval.hpp). The Jacobian propagates the same way:
//   J_l = diag(act'(pre_l)) W_l J_{l-1},  J_0 = diag(1 / std).
#include <Eigen/Dense>

#include "models/checkpoint.hpp"
#include "verify/interval.hpp"

namespace asnde {

struct IntervalVector {
  Eigen::VectorXd mid, rad;
  Interval operator[](Eigen::Index i) const;
  Eigen::Index size() const { return mid.size(); }
};

struct IntervalMatrix {
  Eigen::MatrixXd mid, rad;
  Interval operator()(Eigen::Index i, Eigen::Index j) const;
  Eigen::Index rows() const { return mid.rows(); }
  Eigen::Index cols() const { return mid.cols(); }
};

/// An interval vector from ends (outward: the result contains [lo, hi]).
IntervalVector from_ends(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi);

struct NetworkEnclosure {
  IntervalVector value;     ///< the network's output (after output scale / offset)
  IntervalMatrix jacobian;  ///< d output / d input (out x in), physical units
};

/// Encloses the network's value and Jacobian for every input v in [lo, hi]
/// (the network's own inputs: x, or [x; u]).
NetworkEnclosure enclose_network(const Network& net, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi);

}  // namespace asnde
