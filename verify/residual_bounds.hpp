#pragma once
// Rigorous enclosure of the contraction residual over a box of (x, u, udot), by
// plain interval bound propagation (bounder 1 of the verifier): the networks'
// values and Jacobians from network_bounds.hpp, then f, A, B, the factor L and
// its derivatives, M = L L^T + eps I, dM, Mdot and S = Mdot + A^T M + M A + 2 lambda M
// in outward-rounded interval arithmetic (interval.hpp). Every matrix in the
// result contains the exact real value at every point of the box.
//
// From the enclosure of S to lambda_max(S) over the box:
//   upper: n = 1 exactly; n = 2 exactly, since lambda_max of [[a, b], [b, c]] =
//          (a + c)/2 + sqrt(((a - c)/2)^2 + b^2) increases in a, in c and in |b|;
//          n > 2 by Gershgorin's theorem, max_i (S_ii + sum_{j != i} |S_ij|), valid
//          for every symmetric matrix of the interval set;
//   lower: a value below lambda_max(S) for every S of the set (n <= 2 exactly at the
//          other ends; n > 2 the largest lower end of a diagonal entry, a Rayleigh
//          quotient at a unit vector).
#include <Eigen/Dense>

#include "models/checkpoint.hpp"
#include "models/residual.hpp"
#include "verify/interval.hpp"

namespace Eigen {
template <>
struct NumTraits<asnde::Interval> : NumTraits<double> {
  using Real = asnde::Interval;
  using NonInteger = asnde::Interval;
  using Nested = asnde::Interval;
  using Literal = asnde::Interval;
  enum { IsComplex = 0, IsInteger = 0, IsSigned = 1, RequireInitialization = 1, ReadCost = 2, AddCost = 4, MulCost = 8 };
};
}  // namespace Eigen

namespace asnde {

using IMat = Eigen::Matrix<Interval, Eigen::Dynamic, Eigen::Dynamic>;
using IVec = Eigen::Matrix<Interval, Eigen::Dynamic, 1>;

struct ResidualEnclosure {
  IVec f;
  IMat A, B, M, Mdot, S;
  double r_upper = 0;  ///< lambda_max(S) <= r_upper on the whole box
  double r_lower = 0;  ///< lambda_max(S) >= r_lower on the whole box
};

/// The box is z = (x, u, udot) in [lo, hi] (n + 2m values each).
ResidualEnclosure enclose_residual(const Model& model, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                                   EvalOptions options = {});

/// a b and a^T for interval matrices, outward-rounded.
IMat interval_product(const IMat& a, const IMat& b);
IMat interval_transpose(const IMat& a);

/// Upper and lower bounds of lambda_max over a symmetric interval matrix: exact
/// for n <= 2; for n > 2 the better of Gershgorin's rows and the bounds in the
/// centre's eigenbasis (verify/eigen_bounds.hpp), or Gershgorin's alone without
/// `rotated` (cheap, for callers that bound many matrices and rotate the set).
void lambda_max_bounds(const IMat& S, double& lower, double& upper, bool rotated = true);

}  // namespace asnde
