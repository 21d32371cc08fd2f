#pragma once
// A proven maximum of r = lambda_max(S) over a box: a bracket
//
//     r_max_lower_bound <= max_{z in box} r(z) <= r_max_upper_bound,
//
// both ends proven, rounding included. The upper end comes from a best-first
// branch and bound on the verifier's box bounder (box_bounds.hpp): the box with
// the largest proven upper bound is split next, and a box whose proven upper
// bound lies at or below the best value found at a point cannot hold a larger
// value, so it is dropped. The lower end is an interval evaluation at the best
// point (a degenerate box), so it holds whatever the float evaluation's error.
//
// Work proceeds in rounds as in the verifier (branch_and_bound.hpp): the round's
// boxes are taken from the queue, their halves bounded in parallel, the outcomes
// applied in order; the result under a box budget does not depend on the thread
// count. The search (worst_case.hpp) gives the starting point; every bounded
// half's centre, with udot at the vertices of the half's udot range (S is affine
// in udot, so its top eigenvalue is convex there), is a candidate for a better one.
//
// It is the interval-optimization scheme of IBEX's ibexopt, specialized to the
// top eigenvalue of S with the verifier's bounds.
#include <Eigen/Dense>

#include <cstddef>
#include <functional>
#include <string>

#include "models/checkpoint.hpp"
#include "models/residual.hpp"
#include "verify/box_bounds.hpp"

namespace asnde {

struct MaxBoundProgress {
  std::size_t boxes = 0, open = 0;
  double lower = 0, upper = 0, elapsed_s = 0;
};

struct MaxBoundConfig {
  /// Stop when r_upper - r_best <= rel_tol * |r_best| (or <= abs_tol). Default 1e-3.
  double rel_tol = 1e-3;
  /// An absolute tolerance as well (for a max near 0). Default 0.
  double abs_tol = 0;
  /// Wall-clock limit in seconds, checked between rounds; 0 = none. Default 60.
  double time_limit = 60;
  /// Boxes bounded before stopping, rounded up to whole rounds. Default 10^7.
  std::size_t max_boxes = 10000000;
  /// Boxes kept open at most (memory); the run stops there. Default 2 * 10^6.
  std::size_t max_open = 2000000;
  /// Boxes split per round (each gives two bounded halves). Default 64.
  std::size_t batch = 64;
  /// OpenMP threads; 0 = the OpenMP default. Results do not depend on it.
  int threads = 0;
  /// Smallest box width relative to the box searched, per axis, below which a
  /// coordinate is not split. Default 1e-9.
  double min_width = 1e-9;
  /// Split a box into 4 or 8 pieces at once where its bound did not improve on
  /// its parent's (max_bound.cpp, look_ahead_levels); false: always halve.
  /// Default true.
  bool look_ahead = true;
  /// The box bounder. Default affine.
  Bounder bounder = Bounder::kAffine;
  /// Evaluation options (the ablation, the affine bounder's settings).
  EvalOptions options;
  /// Called after every round, and once at the end.
  std::function<void(const MaxBoundProgress&)> progress;
};

struct MaxBoundResult {
  MaxBoundConfig config;
  Box box;
  double r_max = 0;               ///< the best value found at a point (plain evaluation)
  Eigen::VectorXd argmax;         ///< that point
  double r_max_lower_bound = 0;   ///< proven: r(argmax) >= this
  double r_max_upper_bound = 0;   ///< proven: r <= this on the whole box
  double initial_upper_bound = 0; ///< the bound of the whole box, before splitting
  std::size_t boxes = 0;          ///< boxes bounded
  std::size_t open = 0;           ///< boxes still open at the end
  std::size_t pruned = 0;         ///< boxes dropped (upper bound at or below the best point)
  std::string stop_reason;        ///< "tolerance", "max_boxes", "time_limit", "max_open", "min_width"
  double wall_s = 0;
  int threads = 1;
  /// (r_max_upper_bound - r_max) / |r_max| (inf when r_max is 0).
  double relative_gap() const;
};

/// Brackets max r over `box`, starting from the point `start` (in the box).
MaxBoundResult prove_max_r(const Model& model, const Box& box, const Eigen::VectorXd& start,
                           const MaxBoundConfig& config);

}  // namespace asnde
