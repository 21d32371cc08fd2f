#pragma once
// Shards: a region split into N deterministic parts, so that a scheduler without
// MPI (Slurm job arrays, Kubernetes indexed Jobs, GNU parallel) can verify it as
// N independent jobs, and `asnde-audit merge` can join their certificates.
//
// The region is first cut into units: its own cells when it has at least 16 N of
// them, otherwise every cell halved level by level (each unit along its widest
// (x, u) axis relative to the domain, ties by the lowest index) until there are
// at least 16 N. The units depend on the region and N alone, so recheck and merge
// rebuild them from the checkpoint.
//
// The units are then dealt to the shards by an estimate of their work: a first
// bounding pass (one bound per unit, with the run's bounder and settings), in
// which a decided unit costs 1 and an undecided one more the further its bounds
// are from a verdict, relative to the value at its centre; the largest estimates
// are placed first, each on the shard with the least work so far (LPT). Beyond
// 4096 units every unit counts 1 and the units are dealt round robin.
//
// A shard's certificate states its units (region.shard); recheck checks that each
// is a unit of the rebuilt region; merge checks that the shards' units are every
// unit exactly once, and re-proves every leaf.
#include <cstddef>
#include <string>
#include <vector>

#include "models/checkpoint.hpp"
#include "verify/branch_and_bound.hpp"

namespace asnde {

/// `I/N`, parsed (0 <= I < N <= 4096); an InputError naming `option` otherwise.
std::pair<int, int> parse_shard(const std::string& text, const std::string& option);

/// The units of `region` for `count` shards (see above); `xu` = n + m, the axes
/// that may be halved (udot is taken at its vertices by the bounders).
std::vector<Box> shard_units(const Region& region, int count, int xu);

/// The work estimate of each unit (the first bounding pass), and the shard each
/// unit goes to.
struct ShardPlan {
  std::vector<Box> units;
  std::vector<double> estimate;
  std::vector<int> shard_of;
  std::vector<double> load;  ///< summed estimate per shard
};
ShardPlan plan_shards(const Model& model, const Region& region, int count, const VerifyConfig& config);

/// The region of shard `index` of `count`: `full` restricted to its units.
Region shard_region(const Region& full, const ShardPlan& plan, int index);

/// `full` restricted to `cells` (shard `index` of `count`), which must be distinct units of `full` for
/// `count` shards; an InputError naming `file` and `json_path` otherwise. The
/// units' indices go to `unit_index` (if given).
Region restrict_to_units(const Region& full, int xu, int index, int count, const std::vector<Box>& cells,
                         const std::string& file, const std::string& json_path,
                         std::vector<std::size_t>* unit_index = nullptr);

}  // namespace asnde
