#pragma once
// Reading asnde-full-audit/1 documents back (for report and gate): the figures
// the tables, figures and gates use, each with where it came from. Missing
// optional parts are empty optionals; a malformed document is an InputError that
// names the file and the JSON path.
#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

namespace asnde {

struct AuditDocument {
  std::string file;
  nlohmann::json doc;
  std::string name, sha256;
  double lambda = 0;
  // Sampled (evidence), interior region.
  std::size_t interior_count = 0;
  double r_max = 0, r_p95 = 0, violation_rate = 0, violation_ci_lo = 0, violation_ci_hi = 0, cond_max = 0;
  std::vector<double> r_cdf;  ///< quantiles at p = k / (size - 1)
  std::optional<double> shell_violation_rate, hull_violation_rate, shell_r_max, hull_r_max;
  std::optional<double> search_r_max;  ///< evidence: a point's r
  std::optional<double> kappa_sampled, gamma_u_sampled, gamma_w_sampled;
  // Proven.
  bool verified = false;
  std::string region;
  double certified_fraction = 0, violated_fraction = 0, undecided_fraction = 0;
  std::optional<double> r_upper_bound;
  /// The proven bracket of max r (certificate_card/max_r_proven), when the audit ran it.
  std::optional<double> max_r_lower, max_r_upper;
  std::optional<double> kappa_proven, gamma_u_proven, gamma_w_proven, m_lo_proven, m_hi_proven;
  std::string invariance = "not checked";
  std::optional<double> rate_sampled_min, rate_proven_lower, rate_proven_upper;
  bool theorem_applies = false;
  std::vector<std::string> why_not;

  /// The JSON value at `pointer`, or throws InputError naming this file.
  const nlohmann::json& at(const std::string& pointer) const;
};

AuditDocument load_audit_document(const std::string& file);

}  // namespace asnde
