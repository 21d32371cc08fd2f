#pragma once
// The sampled certificate audit: the interior of the domain box, optionally its
// exterior shell and the convex hull of observed data, each reported as its own
// region. Settings live in one struct whose defaults are documented here and
// echoed in the audit JSON.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "models/checkpoint.hpp"
#include "sampling/sampler.hpp"

namespace asnde {

struct SampleAuditConfig {
  enum class Method { kSobol, kGrid, kUniform };
  /// How the interior is sampled. Default: scrambled Sobol.
  Method method = Method::kSobol;
  /// Interior points for sobol / uniform. Default: 65536 (2^16).
  std::size_t count = 65536;
  /// Points per axis for grid (the grid has k^(n+2m) points). Default: 0 (unset).
  long grid_per_axis = 0;
  /// Exterior shell thickness as a fraction of each side; 0 = no shell. Default: 0.
  double shell_delta = 0;
  /// Shell points; 0 = as many as the interior. Default: 0.
  std::size_t shell_count = 0;
  /// CSV of observed points for the hull region; empty = no hull. Default: empty.
  std::string hull_csv;
  /// Hull points; 0 = as many as the interior. Default: 0.
  std::size_t hull_count = 0;
  /// Seed of every random choice (scramble, uniform, shell, hull). Default: 0.
  std::uint64_t seed = 0;
  /// OpenMP threads; 0 = the OpenMP default. Results do not depend on it.
  int threads = 0;
  /// Drop the dM/du udot term from Mdot (the paper's ablation iv). Default: false.
  bool drop_dMdu_udot = false;
  /// The blocks spread over MPI ranks (sampler.hpp); null: this process alone.
  /// Not a setting: the figures are the same.
  BlockSpread* spread = nullptr;

  static const char* method_name(Method m);
};

struct SampleAudit {
  SampleAuditConfig config;
  std::string hull_sha256;             ///< of the hull CSV, when one was given
  std::vector<RegionStats> regions;    ///< interior, then shell, then hull
  double wall_time_s = 0;
};

/// Runs every region the config asks for. `progress(region, done, total)` may be empty.
SampleAudit run_sample_audit(const Model& model, const SampleAuditConfig& config,
                             const std::function<void(const std::string&, std::size_t, std::size_t)>& progress = {});

}  // namespace asnde
