#pragma once
// Shared pieces of the bounders' tests: the linear case with a closed-form r,
// and the check that a box's proven bounds hold at a sampled point of it.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <string>

#include <vector>

#include "models/residual.hpp"
#include "tests/random_model.hpp"
#include "verify/box_bounds.hpp"
#include "verify/long_affine.hpp"

namespace asnde::testing {

/// A linear system with a constant metric and r in closed form:
/// f = A0 x, A0 = [[-1, 2], [0, -3]], M = [[1/2, 1/4], [1/4, 1/3]], lambda = 0.4.
/// A0^T M + M A0 = -I, so S = -I + 2 lambda M everywhere.
struct LinearCase {
  Model model;
  double r = 0;                  ///< lambda_max(S)
  Eigen::Vector2d metric_eigs;   ///< eigenvalues of M, ascending
};

inline LinearCase linear_case() {
  RandomModelSpec spec;
  spec.metric = MetricKind::kConstant;
  LinearCase c;
  c.model = random_model(spec, 3);
  c.model.f.net.layers.clear();
  c.model.f.A0 << -1, 2, 0, -3;
  c.model.metric.constant << 0.5, 0.25, 0.25, 1.0 / 3.0;
  c.model.lambda = 0.4;
  const Eigen::Matrix2d S = -Eigen::Matrix2d::Identity() + 0.8 * c.model.metric.constant;
  c.r = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(S).eigenvalues()[1];
  c.metric_eigs = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(c.model.metric.constant).eigenvalues();
  return c;
}

/// Every proven bound of the box holds at the point (d, ps) sampled in it.
inline void expect_bounds_hold_at(const PointDetail& d, const PointSummary& ps, const BoxBounds& b,
                                  const std::string& where) {
  const double tol = 1e-12 * (1 + d.S.cwiseAbs().maxCoeff() + d.M.cwiseAbs().maxCoeff());
  EXPECT_LE(ps.r, b.r_upper + tol) << where;
  EXPECT_GE(ps.r, b.r_lower - tol) << where;
  EXPECT_GE(ps.metric_eig_min, b.metric_eig_min_lower - tol) << where;
  EXPECT_LE(ps.metric_eig_max, b.metric_eig_max_upper + tol) << where;
  EXPECT_LE(ps.b_u, b.b_u_upper + 1e-9 * (1 + ps.b_u)) << where;
  EXPECT_LE(ps.b_w, b.b_w_upper + 1e-9 * (1 + ps.b_w)) << where;
}

/// The box's input symbols at the point z (eps_k = (z_k - c_k) / r_k; 0 on a
/// degenerate coordinate).
inline std::vector<double> symbols_at(const Eigen::VectorXd& z, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) {
  std::vector<double> eps(static_cast<std::size_t>(z.size()), 0.0);
  for (Eigen::Index k = 0; k < z.size(); ++k) {
    if (lo[k] == hi[k]) continue;
    const Affine s = Affine::symbol(lo[k], hi[k], static_cast<int>(k));
    eps[static_cast<std::size_t>(k)] = (z[k] - s.c) / s.a[k];
  }
  return eps;
}

/// The value lies in the form for the given input symbols (eps_0..eps_{d-1}) and
/// some value of the others: |value - c - sum_{k<d} a_k eps_k| <= e + sum_{k>=d} |a_k|.
inline void expect_contains(const LongAffine& form, const std::vector<double>& eps, double value,
                            const std::string& what) {
  const std::size_t d = eps.size();
  double lin = form.c, mag = std::fabs(form.c);
  for (std::size_t k = 0; k < d; ++k) lin += form.coef(k) * eps[k], mag += std::fabs(form.coef(k));
  const double free = form.linear_radius_from(d);
  const double tol = 1e-12 * (1 + mag + free + std::fabs(value));
  EXPECT_LE(std::fabs(value - lin), form.e + free + tol)
      << what << ": value " << value << " form " << lin << " +- " << form.e << " + " << free;
}

}  // namespace asnde::testing
