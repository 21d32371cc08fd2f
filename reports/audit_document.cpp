#include "reports/audit_document.hpp"

#include "models/json_source.hpp"

#include <fstream>
#include <sstream>

#include "models/error.hpp"

namespace asnde {

namespace {

using nlohmann::json;

const char* type_name(const json& v) { return v.type_name(); }

double number_at(const AuditDocument& d, const std::string& p) {
  const json& v = d.at(p);
  if (!v.is_number())
    throw InputError(d.file, p, std::string("expected a number, found ") + type_name(v),
                     "regenerate the file with asnde-audit audit");
  return v.get<double>();
}

// A number, or null (a bound that is not finite), or absent.
std::optional<double> optional_number(const AuditDocument& d, const std::string& p) {
  const json::json_pointer ptr(p);
  if (!d.doc.contains(ptr)) return std::nullopt;
  const json& v = d.doc.at(ptr);
  if (v.is_null()) return std::nullopt;
  if (!v.is_number())
    throw InputError(d.file, p, std::string("expected a number or null, found ") + type_name(v),
                     "regenerate the file with asnde-audit audit");
  return v.get<double>();
}

bool present(const AuditDocument& d, const std::string& p) {
  const json::json_pointer ptr(p);
  return d.doc.contains(ptr) && !d.doc.at(ptr).is_null();
}

std::string string_at(const AuditDocument& d, const std::string& p) {
  const json& v = d.at(p);
  if (!v.is_string()) throw InputError(d.file, p, std::string("expected a string, found ") + type_name(v));
  return v.get<std::string>();
}

}  // namespace

const json& AuditDocument::at(const std::string& pointer) const {
  const json::json_pointer ptr(pointer);
  if (!doc.contains(ptr))
    throw InputError(file, pointer, "missing", "regenerate the file with asnde-audit audit (format asnde-full-audit/1)");
  return doc.at(ptr);
}

AuditDocument load_audit_document(const std::string& file) {
  AuditDocument d;
  d.file = file;
  // The shared reader: syntax errors, numbers beyond a double (1e999) and
  // trailing bytes are InputErrors naming the place (nlohmann's out_of_range
  // escaped here as an internal error, found by tests/fuzz/fuzz_audit).
  d.doc = parse_json_file(file);
  if (!d.doc.is_object() || !d.doc.contains("format"))
    throw InputError(file, "/format", "missing: not an asnde-audit document",
                     "pass the audit.json that asnde-audit audit wrote");
  const std::string format = string_at(d, "/format");
  if (format != "asnde-full-audit/1")
    throw InputError(file, "/format", "expected \"asnde-full-audit/1\", found \"" + format + "\"",
                     format == "asnde-audit/1" || format == "asnde-cert/1" || format == "asnde-worst/1"
                         ? "this is one part of an audit; pass the audit.json that asnde-audit audit wrote"
                         : "pass the audit.json that asnde-audit audit wrote");
  d.name = string_at(d, "/checkpoint/name");
  d.sha256 = string_at(d, "/checkpoint/sha256");
  d.lambda = number_at(d, "/model/lambda");
  const std::string in_ = "/sample/regions/interior";
  d.interior_count = static_cast<std::size_t>(number_at(d, in_ + "/count"));
  d.r_max = number_at(d, in_ + "/r_max");
  d.r_p95 = number_at(d, in_ + "/r_quantiles/p95");
  d.violation_rate = number_at(d, in_ + "/violation_rate");
  d.violation_ci_lo = number_at(d, in_ + "/violation_rate_ci95/0");
  d.violation_ci_hi = number_at(d, in_ + "/violation_rate_ci95/1");
  d.cond_max = optional_number(d, in_ + "/metric_cond_max").value_or(std::numeric_limits<double>::infinity());
  const json& cdf = d.at(in_ + "/r_cdf/quantiles");
  if (!cdf.is_array() || cdf.size() < 2)
    throw InputError(file, in_ + "/r_cdf/quantiles", "expected an array of at least 2 numbers");
  for (std::size_t k = 0; k < cdf.size(); ++k) {
    if (!cdf[k].is_number())
      throw InputError(file, in_ + "/r_cdf/quantiles/" + std::to_string(k), "expected a number");
    d.r_cdf.push_back(cdf[k].get<double>());
  }
  d.shell_violation_rate = optional_number(d, "/sample/regions/shell/violation_rate");
  d.shell_r_max = optional_number(d, "/sample/regions/shell/r_max");
  d.hull_violation_rate = optional_number(d, "/sample/regions/hull/violation_rate");
  d.hull_r_max = optional_number(d, "/sample/regions/hull/r_max");
  d.search_r_max = optional_number(d, "/search/r_max");
  const std::string card = "/certificate_card";
  d.at(card);
  d.kappa_sampled = optional_number(d, card + "/sampled/constants/kappa");
  d.gamma_u_sampled = optional_number(d, card + "/sampled/constants/gamma_u");
  d.gamma_w_sampled = optional_number(d, card + "/sampled/constants/gamma_w");
  if (present(d, card + "/max_r_proven")) {
    d.max_r_lower = optional_number(d, card + "/max_r_proven/lower");
    d.max_r_upper = optional_number(d, card + "/max_r_proven/upper");
  }
  d.verified = present(d, "/verify");
  if (d.verified) {
    d.region = string_at(d, "/verify/region/kind");
    d.certified_fraction = number_at(d, "/verify/certified_fraction");
    d.violated_fraction = number_at(d, "/verify/violated_fraction");
    d.undecided_fraction = number_at(d, "/verify/undecided_fraction");
    d.r_upper_bound = optional_number(d, "/verify/r_upper_bound");
    d.kappa_proven = optional_number(d, card + "/proven/constants/kappa");
    d.gamma_u_proven = optional_number(d, card + "/proven/constants/gamma_u");
    d.gamma_w_proven = optional_number(d, card + "/proven/constants/gamma_w");
    d.m_lo_proven = optional_number(d, card + "/proven/constants/m_lo");
    d.m_hi_proven = optional_number(d, card + "/proven/constants/m_hi");
  }
  d.invariance = string_at(d, card + "/forward_invariance");
  d.rate_sampled_min = optional_number(d, card + "/contraction_rate/sampled_min");
  d.rate_proven_lower = optional_number(d, card + "/contraction_rate/proven_lower");
  d.rate_proven_upper = optional_number(d, card + "/contraction_rate/proven_upper");
  const json& applies = d.at(card + "/theorem_applies");
  if (!applies.is_boolean()) throw InputError(file, card + "/theorem_applies", "expected true or false");
  d.theorem_applies = applies.get<bool>();
  for (const json& w : d.at(card + "/why_not"))
    if (w.is_string()) d.why_not.push_back(w.get<std::string>());
  return d;
}

}  // namespace asnde
