#pragma once
// Subcommands of the asnde-audit program. cli/ only parses arguments and calls
// the library; each add_* registers its flags and its action on `app`.
#include <CLI/CLI.hpp>

#include <functional>
#include <string>

namespace asnde::cli {

/// Validator of a count or a duration: a number >= 0, with an error that says so
/// (CLI::NonNegativeNumber's names the range up to DBL_MAX in 300 digits).
inline const CLI::Validator kNonNegative(
    [](std::string& s) -> std::string {
      double v = 0;
      if (CLI::detail::lexical_cast(s, v) && v >= 0) return {};
      return "expected a number >= 0, found \"" + s + "\"";
    },
    ">= 0");

void add_eval_command(CLI::App& app);
void add_sample_command(CLI::App& app);
void add_search_command(CLI::App& app);
void add_verify_command(CLI::App& app);
void add_recheck_command(CLI::App& app);
void add_audit_command(CLI::App& app);
void add_report_command(CLI::App& app);
void add_gate_command(CLI::App& app);

/// A progress line on stderr, only when stderr is a terminal.
class Progress {
 public:
  Progress();
  ~Progress();
  void update(const std::string& label, std::size_t done, std::size_t total);
  void finish();

 private:
  bool tty_;
  bool dirty_ = false;
};

}  // namespace asnde::cli
