#pragma once
// Subcommands of the asnde-audit program. cli/ only parses arguments and calls
// the library; each add_* registers its flags and its action on `app`.
#include <CLI/CLI.hpp>

#include <cmath>
#include <functional>
#include <string>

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
