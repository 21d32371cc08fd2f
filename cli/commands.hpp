#pragma once
#include <chrono>
// Subcommands of the asnde-audit program. cli/ only parses arguments and calls
// the library; each add_* registers its flags and its action on `app`.
#include <CLI/CLI.hpp>

#include <cmath>
#include <functional>
#include <string>

#include "verify/branch_and_bound.hpp"

#include "models/checkpoint.hpp"

namespace asnde::cli {

/// Validator of a count or a duration: a number >= 0, with an error that says so
/// (CLI::NonNegativeNumber's names the range up to DBL_MAX in 300 digits).
inline const CLI::Validator kNonNegative(
    [](std::string& s) -> std::string {
      double v = 0;
      if (CLI::detail::lexical_cast(s, v) && std::isfinite(v) && v >= 0) return {};
      return "expected a finite number >= 0, found \"" + s + "\"";
    },
    ">= 0");

/// A finite number (no nan, no inf: a threshold that compares false with everything).
inline const CLI::Validator kFinite(
    [](std::string& s) -> std::string {
      double v = 0;
      if (CLI::detail::lexical_cast(s, v) && std::isfinite(v)) return {};
      return "expected a finite number, found \"" + s + "\"";
    },
    "finite");

/// A finite number > 0.
inline const CLI::Validator kPositive(
    [](std::string& s) -> std::string {
      double v = 0;
      if (CLI::detail::lexical_cast(s, v) && std::isfinite(v) && v > 0) return {};
      return "expected a finite number > 0, found \"" + s + "\"";
    },
    "> 0");

/// A thread count: 0 (all cores) up to 1024 (more than any machine has cores
/// starts more threads than the OpenMP runtime can make).
inline const CLI::Validator kThreads(
    [](std::string& s) -> std::string {
      long v = 0;
      if (CLI::detail::lexical_cast(s, v) && v >= 0 && v <= 1024) return {};
      return "expected a thread count from 0 (all cores) to 1024, found \"" + s + "\"";
    },
    "0..1024");

/// Where this process runs in an MPI job (rank 0 of 1 without mpirun; set by
/// main before the commands run). Only verify spreads over ranks.
struct MpiPlace {
  int rank = 0, size = 1;
};
MpiPlace& mpi_place();

void add_eval_command(CLI::App& app);
void add_sample_command(CLI::App& app);
void add_search_command(CLI::App& app);
void add_verify_command(CLI::App& app);
void add_recheck_command(CLI::App& app);
void add_merge_command(CLI::App& app);
void add_audit_command(CLI::App& app);
void add_report_command(CLI::App& app);
void add_gate_command(CLI::App& app);

/// Adds --domain to a command: audit the checkpoint on another box.
void add_domain_option(CLI::App* sub, std::string& spec);
/// Loads the checkpoint, on the --domain box when one is given.
Model load_model(const std::string& checkpoint, const std::string& domain_spec);

/// How long work shows itself on stderr (`--progress`): bar, a live line
/// rewritten in place (a terminal); log, a line about every 10 s and one as each
/// phase starts (CI logs, files); none. `auto`: bar on a terminal, log elsewhere.
enum class ProgressMode { kBar, kLog, kNone };
/// Parses --progress (auto, bar, log, none).
ProgressMode progress_mode(const std::string& flag);
/// Adds --progress to a command.
void add_progress_option(CLI::App* sub, std::string& flag);

/// Progress lines on stderr in one of the modes.
class Progress {
 public:
  explicit Progress(ProgressMode mode = progress_mode("auto"));
  ~Progress();
  ProgressMode mode() const { return mode_; }
  /// A phase starts (log: one line; bar: shown until the next update).
  void phase(const std::string& name);
  /// `text` as the current state: on the bar at once, in the log at most every 10 s.
  void update(const std::string& text, double elapsed_s);
  /// Points done of a region (sample).
  void update(const std::string& label, std::size_t done, std::size_t total);
  /// Clears the bar (before results are printed).
  void finish();

 private:
  ProgressMode mode_;
  bool dirty_ = false;
  double next_log_ = 10;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

/// The verifier's progress, as `label: N boxes, ...` lines.
std::function<void(const VerifyProgress&)> verify_progress(Progress& progress, const std::string& label);

}  // namespace asnde::cli
