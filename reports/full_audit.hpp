#pragma once
// The full certificate audit of one checkpoint: the sampled audit, the worst-case
// search seeded from it, the verifier, the forward-invariance check of the box,
// the contraction-rate bracket and a 2-D slice for the figures, joined into one
// document `asnde-full-audit/1` (docs/output-formats.md) with the ISS certificate
// card. Each part is optional. Sampled and proven figures stay apart everywhere:
// the card lists both, labelled.
#include <nlohmann/json.hpp>

#include <functional>
#include <optional>
#include <string>

#include "reports/slice.hpp"
#include "sampling/sample_audit.hpp"
#include "verify/branch_and_bound.hpp"
#include "verify/contraction_rate.hpp"
#include "verify/invariance.hpp"
#include "verify/max_bound.hpp"
#include "verify/iss_constants.hpp"
#include "verify/worst_case.hpp"

namespace asnde {

struct FullAuditConfig {
  /// "quick", "default" or "thorough": the preset the settings came from (recorded).
  std::string preset = "default";
  SampleAuditConfig sample;
  bool run_search = true;
  SearchConfig search;
  /// After the search, bracket max r with proof (verify/max_bound.hpp), from the
  /// search's best point. On in the thorough preset.
  bool prove_max = false;
  MaxBoundConfig max_bound;
  bool run_verify = true;
  VerifyConfig verify;
  /// Verify the data's tube instead of the box (needs `tube_csv`).
  bool tube = false;
  std::string tube_csv;
  int tube_cells = 16, tube_dilate = 1;
  bool run_invariance = true;
  InvarianceConfig invariance;
  bool run_rate = true;
  RateConfig rate;
  bool run_slice = true;
  SliceConfig slice;

  /// The settings of a preset (the model fixes the slice axes).
  static FullAuditConfig preset_config(const std::string& name, const Model& model);
};

struct FullAudit {
  FullAuditConfig config;
  SampleAudit sample;
  std::optional<SearchResult> search;
  std::optional<MaxBoundResult> max_bound;
  std::optional<VerifyResult> verify;
  std::optional<InvarianceResult> invariance;
  std::optional<RateResult> rate;
  std::optional<Slice> slice;
  IssConstants iss_sampled, iss_proven;
  double wall_s = 0;
};

/// `stage(name)` is called as each part starts (progress display), and
/// `part_done(name, audit)` as each ends (sample, search, verify, invariance,
/// rate) with the audit so far; either may be empty.
FullAudit run_full_audit(const Model& model, const FullAuditConfig& config,
                         const std::function<void(const std::string&)>& stage = {},
                         const std::function<void(const std::string&, const FullAudit&)>& part_done = {});

/// The asnde-full-audit/1 document; `files` maps part names to the files written beside it.
nlohmann::json full_audit_json(const Model& model, const FullAudit& audit, const nlohmann::json& files);

/// A few lines for a terminal.
std::string full_audit_summary(const Model& model, const FullAudit& audit);
/// The lines of one part (sample, search, verify, invariance, rate, iss: the ISS
/// constants); full_audit_summary is them all in that order.
std::string full_audit_part_summary(const Model& model, const FullAudit& audit, const std::string& part);

}  // namespace asnde
