#pragma once
// A Markdown summary of audits, fit for a CI job summary: the comparison table,
// then per audit the certificate card with sampled and proven figures labelled.
#include <string>
#include <vector>

#include "reports/report_table.hpp"

namespace asnde {

std::string markdown_summary(const std::vector<AuditDocument>& docs, const TableOptions& options);

}  // namespace asnde
