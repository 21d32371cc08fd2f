#pragma once
// The largest contraction rate the model supports on a region,
//   rate* = min over z of rate(z),  rate(z) = -lambda_max(M^{-1/2} T M^{-1/2}) / 2,
// T = Mdot + A^T M + M A, bracketed by proofs. S_l = T + 2 l M <= 0 at z exactly
// when rate(z) >= l, and lambda_max(S_l) grows with l (M > 0), so:
//  * the verifier certifying the whole region at rate l proves rate* >= l;
//  * a box proven violated at l proves rate* < l.
// A sampled point gives rate* <= rate(z) as evidence only. The bisection works
// between the largest certified l and the smallest l that is not certified,
// starting at the sampled minimum and stepping down by doubling steps until a
// certified l is found.
#include <string>
#include <vector>

#include "models/checkpoint.hpp"
#include "verify/branch_and_bound.hpp"

namespace asnde {

struct RateConfig {
  /// Verifier runs in all. Default: 6.
  int steps = 6;
  /// The verifier's settings for each run; its time_limit is the per-run budget.
  /// Default: the VerifyConfig defaults with a 5-s time limit.
  VerifyConfig verify = [] {
    VerifyConfig c;
    c.time_limit = 5;
    return c;
  }();
  /// The first step below the sampled minimum is max(rel_step |rate|, abs_step).
  double rel_step = 0.05, abs_step = 1e-3;
};

struct RateStep {
  double lambda = 0;
  double certified_fraction = 0, violated_fraction = 0, undecided_fraction = 0;
  std::string stop_reason;
  double wall_s = 0;
};

struct RateResult {
  double sampled_rate_min = 0;   ///< evidence: rate* <= this
  bool have_proven_lower = false;
  double proven_lower = 0;       ///< proven: rate* >= this (the whole region certified at this rate)
  bool have_proven_upper = false;
  double proven_upper = 0;       ///< proven: rate* < this (a box proven violated at this rate)
  std::vector<RateStep> steps;
  double wall_s = 0;
};

/// `known_certified` (optional): a rate at which the whole region is already
/// proven (the run at the model's own lambda, say); the bisection then starts there.
RateResult bracket_contraction_rate(const Model& model, const Region& region, double sampled_rate_min,
                                    const RateConfig& config, const double* known_certified = nullptr);

}  // namespace asnde
