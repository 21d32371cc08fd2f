#pragma once
// The sampled-audit document `asnde-audit/1` (schema: docs/output-formats.md)
// and its short human summary. Every sampled figure is labelled as evidence:
// the document says `"evidence": "sampled"` and never claims a certificate.
#include <nlohmann/json.hpp>

#include <string>

#include "sampling/sample_audit.hpp"

namespace asnde {

/// format, tool, evidence (if given), note (if given), checkpoint and model: the
/// head every asnde-audit document shares.
nlohmann::json document_header(const Model& model, const char* format, const char* evidence, const char* note);

/// z = (x, u, udot) split into its parts.
nlohmann::json point_json(const Model& model, const Eigen::VectorXd& z);

nlohmann::json region_json(const Model& model, const RegionStats& st);

nlohmann::json sample_audit_json(const Model& model, const SampleAudit& audit);

/// A few lines for a terminal: per region, count, max r, p95, violation rate.
std::string sample_audit_summary(const Model& model, const SampleAudit& audit);

}  // namespace asnde
