#pragma once
// Branch and bound over a box of z = (x, u, udot): proves, box by box, S <= 0
// everywhere in the box (certified), lambda_max(S) > 0 everywhere in the box
// (violated), or neither within the budget (undecided).
//
// Small strategy pieces (after IBEX's bisector / cell buffer): the bounder
// (residual_bounds.hpp, plain interval propagation for now), the splitter
// (the coordinate of largest width relative to the region's), and the queue
// order (largest proven upper bound first, ties by creation order). Work proceeds
// in rounds: the next batch of boxes is taken from the queue, bounded in parallel,
// and the outcomes are applied serially in batch order, so the result is
// identical for any thread count. A box whose centre is a proven violation
// (an interval evaluation at that single point with a positive lower bound) is
// never certified; the best such point is the reported counterexample.
//
// Soundness: a verdict rests only on the outward-rounded enclosures; floating-
// point sampling never certifies anything.
#include <Eigen/Dense>

#include <cstdint>
#include <string>
#include <vector>

#include "models/checkpoint.hpp"
#include "models/residual.hpp"

namespace asnde {

struct VerifyConfig {
  /// Boxes bounded before stopping. Default: 200000.
  std::size_t max_boxes = 200000;
  /// Wall-clock limit in seconds; 0 = none. Default: 60.
  double time_limit = 60;
  /// Smallest box width relative to the region's, per axis, below which a box is
  /// not split further. Default: 1e-6.
  double min_width = 1e-6;
  /// OpenMP threads; 0 = the OpenMP default. Results do not depend on it (unless
  /// the time limit stops the run).
  int threads = 0;
  /// Boxes bounded per round. Default: 256.
  std::size_t batch = 256;
  /// Drop the dM/du udot term from Mdot (the paper's ablation iv). Default: false.
  bool drop_dMdu_udot = false;
};

enum class Verdict { kCertified, kViolated, kUndecided };
const char* verdict_name(Verdict v);

struct LeafBox {
  Eigen::VectorXd lo, hi;
  Verdict verdict = Verdict::kUndecided;
  double r_lower = 0, r_upper = 0;
  double volume = 0;  ///< fraction of the region's volume
};

struct VerifyResult {
  VerifyConfig config;
  Box region;
  double certified_fraction = 0, violated_fraction = 0, undecided_fraction = 0;
  double r_upper_bound = 0;          ///< proven: lambda_max(S) <= this on the whole region
  bool have_counterexample = false;  ///< a point proven to violate
  Eigen::VectorXd counterexample;
  double counterexample_r_lower = 0;  ///< proven lower bound of r at the counterexample
  std::size_t boxes = 0;              ///< boxes bounded
  std::string stop_reason;            ///< "complete", "max_boxes", "time_limit"
  std::vector<LeafBox> leaves;
  double wall_s = 0;
  int threads = 1;
};

/// Verifies the region (a box over z = (x, u, udot)).
VerifyResult verify_region(const Model& model, const Box& region, const VerifyConfig& config);

}  // namespace asnde
