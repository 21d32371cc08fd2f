#include "reports/report_table.hpp"
#include "asnde/version.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "models/error.hpp"

namespace asnde {

std::string format_sig(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

namespace {

using Opt = std::optional<std::string>;

Opt opt(const std::optional<double>& v) { return v ? Opt(format_sig(*v)) : std::nullopt; }
Opt percent(double v) { return format_sig(100 * v); }

std::string label_of(const std::vector<AuditDocument>& docs, const TableOptions& o, std::size_t i) {
  return i < o.labels.size() ? o.labels[i] : docs[i].name;
}

// "-1.5e-05" -> "$-1.5\times10^{-5}$"; "25.9 [25.6, 26.2]" -> "$25.9$ {\scriptsize$[25.6, 26.2]$}".
std::string latex_number(const std::string& s) {
  if (s == "inf") return "$\\infty$";
  if (s == "-inf") return "$-\\infty$";
  const auto e = s.find('e');
  if (e == std::string::npos) return "$" + s + "$";
  const std::string mant = s.substr(0, e);
  const int ex = std::stoi(s.substr(e + 1));
  return "$" + (mant == "1" ? std::string() : mant + "\\times") + "10^{" + std::to_string(ex) + "}$";
}

std::string latex_cell(const Opt& v) {
  if (!v) return "--";
  const auto br = v->find(" [");
  if (br == std::string::npos) return latex_number(*v);
  const std::string inner = v->substr(br + 2, v->size() - br - 3);
  const auto comma = inner.find(", ");
  return latex_number(v->substr(0, br)) + " {\\scriptsize[" + latex_number(inner.substr(0, comma)) + ", " +
         latex_number(inner.substr(comma + 2)) + "]}";
}

}  // namespace

const std::vector<TableColumn>& table_columns() {
  static const std::vector<TableColumn> cols = {
      {"max_r", "max $r$", "(sampled)", "max r (sampled)", "the largest sampled r = lambda_max(S), interior",
       [](const AuditDocument& d) -> Opt { return format_sig(d.r_max); }},
      {"p95_r", "$p_{95}$ $r$", "(sampled)", "p95 r (sampled)", "the 95% quantile of sampled r, interior",
       [](const AuditDocument& d) -> Opt { return format_sig(d.r_p95); }},
      {"violation", "Violation (\\%)", "$\\lambda_{\\max}(S)>0$", "violation % (sampled, 95% CI)",
       "the sampled fraction with r > 0 and its Wilson 95% interval, interior",
       [](const AuditDocument& d) -> Opt {
         return format_sig(100 * d.violation_rate) + " [" + format_sig(100 * d.violation_ci_lo) + ", " +
                format_sig(100 * d.violation_ci_hi) + "]";
       }},
      {"shell_violation", "Shell viol.\\ (\\%)", "(sampled)", "shell violation % (sampled)",
       "the sampled violation rate on the exterior shell",
       [](const AuditDocument& d) -> Opt {
         return d.shell_violation_rate ? percent(*d.shell_violation_rate) : std::nullopt;
       }},
      {"hull_violation", "Hull viol.\\ (\\%)", "(sampled)", "hull violation % (sampled)",
       "the sampled violation rate on the data's convex hull",
       [](const AuditDocument& d) -> Opt {
         return d.hull_violation_rate ? percent(*d.hull_violation_rate) : std::nullopt;
       }},
      {"search_r", "worst $r$", "(search)", "worst r (search)", "the largest r the worst-case search found",
       [](const AuditDocument& d) -> Opt { return opt(d.search_r_max); }},
      {"certified", "Certified (\\%)", "(proven)", "certified % (proven)",
       "the fraction of the verified region proven to satisfy S <= 0",
       [](const AuditDocument& d) -> Opt { return d.verified ? percent(d.certified_fraction) : std::nullopt; }},
      {"undecided", "Undecided (\\%)", "(verifier)", "undecided %", "the fraction the verifier left undecided",
       [](const AuditDocument& d) -> Opt { return d.verified ? percent(d.undecided_fraction) : std::nullopt; }},
      {"r_upper", "$r$ bound", "(proven)", "r upper bound (proven)", "the proven upper bound of r over the region",
       [](const AuditDocument& d) -> Opt { return d.verified ? opt(d.r_upper_bound) : std::nullopt; }},
      {"cond", "max cond$(M)$", "(sampled)", "max cond(M) (sampled)",
       "the largest sampled condition number of M, interior",
       [](const AuditDocument& d) -> Opt { return format_sig(d.cond_max); }},
      {"kappa", "$\\kappa$", "(sampled)", "kappa (sampled)", "sqrt(m_hi / m_lo) from the sampled metric eigenvalues",
       [](const AuditDocument& d) -> Opt { return opt(d.kappa_sampled); }},
      {"gamma_u", "$\\gamma_u$", "(sampled)", "gamma_u (sampled)", "b_u / (lambda sqrt(m_lo)) from sampled extremes",
       [](const AuditDocument& d) -> Opt { return opt(d.gamma_u_sampled); }},
      {"gamma_w", "$\\gamma_w$", "(sampled)", "gamma_w (sampled)", "b_w / (lambda sqrt(m_lo)) from sampled extremes",
       [](const AuditDocument& d) -> Opt { return opt(d.gamma_w_sampled); }},
      {"kappa_proven", "$\\kappa$", "(proven)", "kappa (proven)",
       "a proven upper bound of kappa over the certified set",
       [](const AuditDocument& d) -> Opt { return opt(d.kappa_proven); }},
      {"gamma_u_proven", "$\\gamma_u$", "(proven)", "gamma_u (proven)",
       "a proven upper bound of gamma_u over the certified set",
       [](const AuditDocument& d) -> Opt { return opt(d.gamma_u_proven); }},
      {"gamma_w_proven", "$\\gamma_w$", "(proven)", "gamma_w (proven)",
       "a proven upper bound of gamma_w over the certified set",
       [](const AuditDocument& d) -> Opt { return opt(d.gamma_w_proven); }},
      {"rate", "rate", "(sampled min)", "rate (sampled min)",
       "the smallest contraction rate at a sampled point (the model's rate is at most this)",
       [](const AuditDocument& d) -> Opt { return opt(d.rate_sampled_min); }},
      {"rate_proven", "rate", "(proven $\\geq$)", "rate (proven >=)",
       "a contraction rate proven on the whole verified region",
       [](const AuditDocument& d) -> Opt { return opt(d.rate_proven_lower); }},
  };
  return cols;
}

std::string default_table_columns() { return "max_r,p95_r,violation,certified,cond,kappa,gamma_u"; }

std::vector<TableColumn> parse_table_columns(const std::string& list, const std::string& flag) {
  std::vector<TableColumn> out;
  std::stringstream ss(list);
  std::string key;
  while (std::getline(ss, key, ',')) {
    bool found = false;
    for (const TableColumn& c : table_columns())
      if (c.key == key) out.push_back(c), found = true;
    if (!found) {
      std::string keys;
      for (const TableColumn& c : table_columns()) keys += (keys.empty() ? "" : ", ") + c.key;
      throw InputError(flag, "", "unknown column \"" + key + "\"", "choose among " + keys);
    }
  }
  if (out.empty()) throw InputError(flag, "", "expected at least one column");
  return out;
}

std::string latex_escape(const std::string& s) {
  std::string o;
  for (char ch : s) {
    switch (ch) {
      case '\\': o += "\\textbackslash{}"; break;
      case '&': case '%': case '$': case '#': case '_': case '{': case '}': o += '\\'; o += ch; break;
      case '~': o += "\\textasciitilde{}"; break;
      case '^': o += "\\textasciicircum{}"; break;
      default: o += ch;
    }
  }
  return o;
}

std::string latex_table(const std::vector<AuditDocument>& docs, const TableOptions& o) {
  std::ostringstream t;
  t << "% Generated by asnde-audit " ASNDE_VERSION " report from:";
  for (const AuditDocument& d : docs) t << " " << d.file;
  t << "\n% Needs \\usepackage{booktabs}. Sampled figures are evidence; (proven) columns are proofs.\n";
  t << "\\begin{table}[t]\n\\caption{" << latex_escape(o.caption) << "}\n\\label{" << o.label
    << "}\n\\centering\n\\footnotesize\n\\begin{tabular}{l" << std::string(o.columns.size(), 'c') << "}\n\\toprule\n";
  t << "Method";
  for (const TableColumn& c : o.columns) t << " & " << c.latex_head;
  t << "\\\\\n";
  for (const TableColumn& c : o.columns) t << " & " << c.latex_sub;
  t << "\\\\\n\\midrule\n";
  for (std::size_t i = 0; i < docs.size(); ++i) {
    t << latex_escape(label_of(docs, o, i));
    for (const TableColumn& c : o.columns) t << " & " << latex_cell(c.value(docs[i]));
    t << "\\\\\n";
  }
  t << "\\bottomrule\n\\end{tabular}\n\\end{table}\n";
  return t.str();
}

std::string markdown_table(const std::vector<AuditDocument>& docs, const TableOptions& o) {
  std::ostringstream t;
  t << "| model |";
  for (const TableColumn& c : o.columns) t << " " << c.markdown_head << " |";
  t << "\n|---|";
  for (std::size_t k = 0; k < o.columns.size(); ++k) t << "---:|";
  t << "\n";
  for (std::size_t i = 0; i < docs.size(); ++i) {
    std::string label = printable(label_of(docs, o, i));  // one line, no control bytes
    for (char& ch : label)
      if (ch == '|') ch = '/';
    t << "| " << label << " |";
    for (const TableColumn& c : o.columns) {
      const Opt v = c.value(docs[i]);
      t << " " << (v ? *v : "–") << " |";
    }
    t << "\n";
  }
  return t.str();
}

}  // namespace asnde
