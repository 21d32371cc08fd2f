#pragma once
// Extreme eigenvalues of small symmetric matrices, the last step of every point
// evaluation. 1 x 1 and 2 x 2 in closed form; larger sizes with Eigen's
// symmetric QR solver.
//
// 2 x 2: with m = (a + c) / 2, h = sqrt(((a - c) / 2)^2 + b^2), the eigenvalues are
// m +- h; the one of smaller magnitude is taken as det / (the larger) to avoid
// cancellation.
#include <Eigen/Dense>

#include <cmath>

namespace asnde {

template <class Derived>
void sym_eig_minmax(const Eigen::MatrixBase<Derived>& S, double& lo, double& hi) {
  const Eigen::Index n = S.rows();
  if (n == 0) {
    lo = hi = 0;
  } else if (n == 1) {
    lo = hi = S(0, 0);
  } else if (n == 2) {
    const double a = S(0, 0), b = S(1, 0), c = S(1, 1);
    const double m = 0.5 * (a + c), e = 0.5 * (a - c);
    // sqrt(e^2 + b^2) without hypot's cost; hypot only where the squares could overflow.
    const double h = std::max(std::fabs(e), std::fabs(b)) < 1e150 ? std::sqrt(e * e + b * b) : std::hypot(e, b);
    if (m >= 0) {
      hi = m + h;
      lo = hi != 0 ? (a * c - b * b) / hi : 0.0;
      lo = std::min(lo, hi);  // rounding must not reorder them
    } else {
      lo = m - h;
      hi = (a * c - b * b) / lo;
      hi = std::max(lo, hi);
    }
  } else {
    // Dynamic size on purpose: the fixed-size 4 x 4 solver trips GCC 12 bug 105593
    // (a false -Wuninitialized in its AVX-512 max reduction).
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Eigen::MatrixXd(S), Eigen::EigenvaluesOnly);
    lo = es.eigenvalues()[0];
    hi = es.eigenvalues()[n - 1];
  }
}

template <class Derived>
double sym_eig_max(const Eigen::MatrixBase<Derived>& S) {
  double lo, hi;
  sym_eig_minmax(S, lo, hi);
  return hi;
}

}  // namespace asnde
