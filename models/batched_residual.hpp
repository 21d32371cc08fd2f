#pragma once
// The fast path of the point evaluation: a block of points at once, with the
// forward-mode tangents carried as matrix columns so that every layer is one
// matrix-matrix product.
//
// For a block of B points the vector-field network carries [values | n tangents
// along x_1..x_n | m tangents along u_1..u_m (only for b_u)], so its layers are
// W (out x in) times an in x (1 + n + m) B matrix. The metric network carries
// [values | one tangent]: Mdot is the directional derivative of M along
// (x', u') = (f, udot), a single tangent, never the n + m partial derivatives.
// Activations are vectorized (vector_math.hpp); the small symmetric eigenproblems
// are closed-form for n <= 2 (small_eigen.hpp).
//
// It returns what ResidualEvaluator::detail + summarize return, to rounding
// (tested to 1e-12 relative on random networks of every kind). The result for a
// point does not depend on which block, or where in a block, it is evaluated:
// blocks are always padded to B points, so every matrix product has one shape.
#include <cstddef>

#include "models/residual.hpp"

namespace asnde {

class BatchedResidual {
 public:
  /// Points per block. Default: 128.
  static constexpr std::size_t kBlock = 128;

  /// `with_b_u`: carry the m tangents along u that B (and so b_u) needs. Without
  /// them b_u is reported as 0 and the vector field costs m tangents less.
  BatchedResidual(const Model& model, EvalOptions options = {}, bool with_b_u = true);

  /// Summaries of `count` packed points, row-major (count x (n + 2m)).
  void evaluate(const double* z, std::size_t count, PointSummary* out) const;

  /// Multiply-adds x 2 per point in the two networks' matrix products: the
  /// work the benchmark compares with a plain matrix product.
  double matmul_flops_per_point() const;

  const Model& model() const { return model_; }

 private:
  void evaluate_block(const double* z, std::size_t count, PointSummary* out) const;

  const Model& model_;
  EvalOptions options_;
  bool with_b_u_;
  int field_dirs_;  // tangent directions through the vector-field network
};

}  // namespace asnde
