#pragma once
// The sampled audit of one region: evaluates the residual at every point of a
// PointSet and reduces the results to the region's statistics.
//
// Points are generated, evaluated and reduced in blocks (OpenMP over the blocks
// of a chunk); the blocks' partial results are combined in point order, so every
// figure is identical for any thread count. Memory is bounded whatever the
// number of points: one chunk of points and summaries (about 100 bytes a point,
// 6.5 MB at the default chunk) plus two quantile sketches (quantile_sketch.hpp):
// exact quantiles while they hold at most 2^23 values each (64 MB each), and a
// deterministic compactor sketch of about 6 MB each beyond, with its worst-case
// rank error reported.
//
// This is evidence, never a proof: a region with no sampled violation may still
// violate between the samples.
#include <Eigen/Dense>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "models/residual.hpp"
#include "sampling/point_set.hpp"

namespace asnde {

/// Spreads each chunk's blocks over processes (sample under MPI,
/// verify/mpi_rounds.hpp): a process evaluates the blocks it owns, gather()
/// brings every process's packed results to the root, which combines them in
/// point order as one process would (the same figures for any process count);
/// the other processes' statistics are not meaningful.
class BlockSpread {
 public:
  virtual ~BlockSpread() = default;
  virtual bool owns(std::size_t block) const = 0;
  virtual bool is_root() const = 0;
  /// This process's bytes in; on the root every process's, in rank order (its own included).
  virtual std::vector<std::string> gather(const std::string& bytes) = 0;
};

struct SampleOptions {
  /// OpenMP threads; 0 = the OpenMP default (OMP_NUM_THREADS or the core count).
  int threads = 0;
  /// Points per parallel work item. Default: 256.
  std::size_t block = 256;
  /// Points generated and reduced at a time. Default: 65536.
  std::size_t chunk = 65536;
  /// Called after each chunk with (points done, total); may be empty.
  std::function<void(std::size_t, std::size_t)> progress;
  /// The blocks spread over processes; null: all of them here.
  BlockSpread* spread = nullptr;
};

struct RegionStats {
  std::string region;        ///< "interior", "shell", "hull"
  std::string points;        ///< the point set's description
  std::size_t count = 0;
  double r_max = 0;
  Eigen::VectorXd r_argmax;  ///< z = (x, u, udot) of the largest r (first one on ties)
  double r_mean = 0;
  double r_p50 = 0, r_p90 = 0, r_p95 = 0, r_p99 = 0;
  /// The empirical CDF of r as quantiles at p = k / kCdfSteps, k = 0..kCdfSteps
  /// (r_cdf[0] is the smallest r, r_cdf[kCdfSteps] the largest).
  static constexpr int kCdfSteps = 200;
  std::vector<double> r_cdf;
  bool quantiles_exact = true;     ///< false past the sketch's exact capacity
  double quantile_rank_error = 0;  ///< worst-case rank error of the quantiles (0 when exact)
  std::size_t violations = 0;  ///< points with r > 0 (or a non-finite r)
  std::size_t nonfinite = 0;   ///< points whose r is NaN or infinite (counted as violations)
  double violation_rate = 0;
  double violation_ci95_lo = 0, violation_ci95_hi = 0;
  double metric_eig_min = 0, metric_eig_max = 0;
  double metric_cond_max = 0, metric_cond_p95 = 0;
  double b_u_max = 0, b_w_max = 0;
  double rate_min = 0;        ///< the smallest rate a sampled point supports
  Eigen::VectorXd rate_argmin;
  double wall_time_s = 0;
  int threads = 1;
  std::uint64_t seed = 0;
};

/// Evaluates every point of `points` and reduces. `seed` is only recorded.
RegionStats sample_region(const ResidualEvaluator& eval, const PointSet& points, const std::string& region,
                          std::uint64_t seed, const SampleOptions& options = {});

/// The thread count an OpenMP region will use for `requested` (0 = default).
int resolve_threads(int requested);

}  // namespace asnde
