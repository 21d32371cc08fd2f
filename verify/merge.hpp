#pragma once
// Joining the certificates of a region's shards (verify --shard I/N --boxes,
// verify/shards.hpp) into the certificate of the whole region.
//
// Nothing in a shard's certificate is trusted. Before anything is joined:
//  * every file is an asnde-cert/1 document with its boxes, made for this
//    checkpoint (SHA-256), of the same region (kind, domain, a tube's data
//    SHA-256, cells per axis and dilation) and the same shard count;
//  * the settings that shape a result are the same in all (the budgets, threads
//    and resumption may differ);
//  * the shard indices are 0..N-1, each once, and the shards' cells are the
//    region's units for N shards, each in exactly one shard (so the shards are
//    disjoint and cover the region);
// then the joined document (boxes concatenated; fractions weighted by the shards'
// volumes; bounds the extremes of the shards'; the counterexample the best) is
// rechecked as a whole (verify/recheck.hpp: every leaf proven again, coverage
// exact, every headline figure recomputed). Only a confirmed result is returned.
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "models/checkpoint.hpp"
#include "verify/recheck.hpp"

namespace asnde {

struct MergeOptions {
  /// A tube's data file; empty: the path the certificates name.
  std::string data_file;
  /// Where the joined document is written before it is rechecked (it is removed
  /// again when not confirmed).
  std::string scratch_file;
};

struct MergeResult {
  nlohmann::json certificate;  ///< the joined asnde-cert/1 document
  RecheckResult recheck;       ///< its recheck (confirmed)
  int shards = 0;
  double join_s = 0, recheck_s = 0;
};

/// Joins the shard certificates `files`; InputError (naming the file and JSON
/// path) when they do not fit together, CheckFailed when the joined certificate
/// is not confirmed.
MergeResult merge_shards(const Model& model, const std::vector<std::string>& files, const MergeOptions& options);

}  // namespace asnde
