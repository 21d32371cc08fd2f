#pragma once
// The columns of the comparison table across audits, defined once for the
// LaTeX (booktabs) and Markdown renderings. Every column says whether its value
// is sampled (evidence) or proven.
#include <optional>
#include <string>
#include <vector>

#include "reports/audit_document.hpp"

namespace asnde {

struct TableColumn {
  std::string key;
  std::string latex_head, latex_sub;  ///< two header rows, LaTeX
  std::string markdown_head;
  std::string meaning;                ///< for --help and the docs
  /// The cell as plain text ("-0.0123", "25.9 [25.6, 26.2]"), nullopt when the audit lacks it.
  std::optional<std::string> (*value)(const AuditDocument&);
};

/// Every column, in the order of the help text.
const std::vector<TableColumn>& table_columns();
/// The default choice: max_r,p95_r,violation,certified,cond,kappa,gamma_u.
std::string default_table_columns();
/// Parses "max_r,violation,..." (InputError naming `flag` for an unknown key).
std::vector<TableColumn> parse_table_columns(const std::string& list, const std::string& flag);

/// A number with 3 significant digits, as %.3g ("inf" / "-inf" / "nan" spelled out).
std::string format_sig(double v);

struct TableOptions {
  std::vector<TableColumn> columns;
  std::vector<std::string> labels;  ///< row labels; empty = the checkpoints' names
  std::string caption = "Certificate audit of the learned models.";
  std::string label = "tab:audit";
};

/// A booktabs table (a `table` float holding a `tabular`), in the style of the paper's Table I.
std::string latex_table(const std::vector<AuditDocument>& docs, const TableOptions& options);
/// The same table as GitHub-flavoured Markdown.
std::string markdown_table(const std::vector<AuditDocument>& docs, const TableOptions& options);

/// Escapes LaTeX's special characters in text.
std::string latex_escape(const std::string& s);

}  // namespace asnde
