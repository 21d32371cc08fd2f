#pragma once
// The smooth objective of the worst-case search:
//
//   phi(z, v) = v^T S(z) v,   z = (x, u, udot),   ||v|| = 1,
//
// whose maximum over the box and the unit sphere is max_z lambda_max(S(z)):
// lambda_max is not smooth where eigenvalues cross, phi is. Exact gradients:
//   d phi / d v      = 2 S v
//   d phi / d udot_j = v^T dM/du_j v                 (S is affine in udot)
//   d phi / d x_k, d phi / d u_k: one Dual pass each through the residual's own
//   body (assemble_residual<Dual>), i.e. exact second derivatives of both networks
//   in forward mode; never finite differences.
#include <Eigen/Dense>

#include "models/residual.hpp"

namespace asnde {

class ContractionObjective {
 public:
  ContractionObjective(const Model& model, EvalOptions options = {});

  int point_dim() const { return model_.point_dim(); }
  int n() const { return model_.n; }

  /// phi(z, v).
  double value(const double* z, const double* v) const;
  /// phi(z, v) and its gradient: grad_z (n + 2m values), grad_v (n values).
  double value_and_gradient(const double* z, const double* v, double* grad_z, double* grad_v) const;

  const Model& model() const { return model_; }
  const EvalOptions& options() const { return options_; }

 private:
  const Model& model_;
  EvalOptions options_;
};

}  // namespace asnde
