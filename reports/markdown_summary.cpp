#include "reports/markdown_summary.hpp"

#include <sstream>

#include "models/error.hpp"

namespace asnde {

namespace {
std::string opt(const std::optional<double>& v) { return v ? format_sig(*v) : "–"; }
}  // namespace

std::string markdown_summary(const std::vector<AuditDocument>& docs, const TableOptions& options) {
  std::ostringstream o;
  o << "## asnde-audit: certificate audit\n\n";
  o << "Sampled figures are evidence (a sample without violations proves nothing between its points); "
       "proven figures come from the outward-rounded verifier.\n\n";
  o << markdown_table(docs, options) << "\n";
  for (std::size_t i = 0; i < docs.size(); ++i) {
    const AuditDocument& d = docs[i];
    o << "### " << printable(i < options.labels.size() ? options.labels[i] : d.name) << "\n\n";
    o << "`" << printable(d.file) << "`, checkpoint sha256 `" << d.sha256.substr(0, 16) << "…`, lambda = " << format_sig(d.lambda)
      << "\n\n";
    if (d.theorem_applies) {
      o << "**The ISS theorem's hypotheses are proven** for the learned model on the domain box.\n\n";
    } else {
      o << "**The ISS theorem's hypotheses are not all proven:**\n\n";
      for (const std::string& w : d.why_not) o << "- " << w << "\n";
      o << "\n";
    }
    o << "| | sampled (evidence) | proven |\n|---|---:|---:|\n";
    o << "| max r | " << format_sig(std::max(d.r_max, d.search_r_max.value_or(d.r_max))) << " | "
      << (d.max_r_lower ? "in [" + opt(d.max_r_lower) + ", " + opt(d.max_r_upper) + "]"
          : d.verified  ? "<= " + opt(d.r_upper_bound)
                        : std::string("–"))
      << " |\n";
    o << "| violation / certified | " << format_sig(100 * d.violation_rate) << "% [" << format_sig(100 * d.violation_ci_lo)
      << ", " << format_sig(100 * d.violation_ci_hi) << "] violate | "
      << (d.verified ? format_sig(100 * d.certified_fraction) + "% certified, " +
                           format_sig(100 * d.violated_fraction) + "% violated, " +
                           format_sig(100 * d.undecided_fraction) + "% undecided (" + d.region + ")"
                     : std::string("–"))
      << " |\n";
    o << "| kappa | " << opt(d.kappa_sampled) << " | " << (d.kappa_proven ? "<= " + opt(d.kappa_proven) : "–")
      << " |\n";
    o << "| gamma_u | " << opt(d.gamma_u_sampled) << " | "
      << (d.gamma_u_proven ? "<= " + opt(d.gamma_u_proven) : "–") << " |\n";
    o << "| gamma_w | " << opt(d.gamma_w_sampled) << " | "
      << (d.gamma_w_proven ? "<= " + opt(d.gamma_w_proven) : "–") << " |\n";
    std::string rate;
    if (d.rate_proven_lower) rate = ">= " + opt(d.rate_proven_lower);
    if (d.rate_proven_upper) rate += (rate.empty() ? "< " : ", < ") + opt(d.rate_proven_upper);
    o << "| contraction rate | <= " << opt(d.rate_sampled_min) << " | " << (rate.empty() ? "–" : rate) << " |\n";
    o << "| forward invariance of the box | | " << d.invariance << " |\n\n";
    if (d.kappa_proven && d.certified_fraction < 1)
      o << "The proven constants hold over the certified set only.\n\n";
  }
  return o.str();
}

}  // namespace asnde
