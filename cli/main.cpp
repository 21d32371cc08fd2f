// asnde-audit: certify and audit learned continuous-time models.
// Exit statuses: 0 done, 1 a check failed, 2 bad input (file, flag or value), 3 internal error.
#include <unistd.h>
#include "asnde/version.hpp"

#include <cstdio>
#include <iostream>

#include "cli/commands.hpp"
#include "models/allocator.hpp"
#include "models/error.hpp"
#include "verify/rounding.hpp"
#ifdef ASNDE_WITH_MPI
#include "verify/mpi_rounds.hpp"
#endif

namespace asnde::cli {

Progress::Progress() : tty_(::isatty(STDERR_FILENO) == 1) {}
Progress::~Progress() { finish(); }

void Progress::update(const std::string& label, std::size_t done, std::size_t total) {
  if (!tty_) return;
  std::fprintf(stderr, "\r%s: %zu / %zu points (%.0f%%)   ", label.c_str(), done, total,
               total ? 100.0 * static_cast<double>(done) / static_cast<double>(total) : 100.0);
  std::fflush(stderr);
  dirty_ = true;
}

MpiPlace& mpi_place() {
  static MpiPlace place;
  return place;
}

void Progress::finish() {
  if (tty_ && dirty_) std::fprintf(stderr, "\r\033[K");
  dirty_ = false;
}

}  // namespace asnde::cli

namespace {

int run_cli(int argc, char** argv) {
  // Errors from a worker rank say which rank they come from.
  const asnde::cli::MpiPlace& place = asnde::cli::mpi_place();
  const std::string who = place.rank > 0 ? "MPI rank " + std::to_string(place.rank) + ": " : "";
  // The rounding argument's premises (verify/rounding.hpp): every proof rests on them.
  if (const std::string broken = asnde::rounding::check_premises(); !broken.empty()) {
    std::cerr << who << "internal error: this process's floating point breaks the bounds' rounding argument: " << broken
              << "\n  fix: run without flush-to-zero / denormals-are-zero or a changed rounding mode (e.g. a library "
                 "loaded with -ffast-math), on a system whose libm is accurate\n";
    return asnde::kExitInternal;
  }
  CLI::App app{"asnde-audit " ASNDE_VERSION
               ": audit and certify the contraction of learned models x' = f(x, u) with a metric M(x, u).\n"
               "Exit status: 0 done, 1 a check failed, 2 bad input, 3 internal error."};
  app.require_subcommand(1);
  app.set_version_flag("--version", "asnde-audit " ASNDE_VERSION);
  asnde::cli::add_eval_command(app);
  asnde::cli::add_sample_command(app);
  asnde::cli::add_search_command(app);
  asnde::cli::add_verify_command(app);
  asnde::cli::add_recheck_command(app);
  asnde::cli::add_merge_command(app);
  asnde::cli::add_audit_command(app);
  asnde::cli::add_report_command(app);
  asnde::cli::add_gate_command(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return asnde::kExitBadInput;
  } catch (const asnde::CheckFailed& e) {
    std::cerr << who << "check failed: " << e.what() << "\n";
    return asnde::kExitCheckFailed;
  } catch (const asnde::InputError& e) {
    // Each part escaped: file names and values from the input may hold control
    // bytes or invalid UTF-8; the layout's own newline stays.
    std::cerr << who << "error: " << asnde::printable(e.file());
    if (!e.where().empty()) std::cerr << ": " << asnde::printable(e.where());
    std::cerr << ": " << asnde::printable(e.problem()) << "\n";
    if (!e.fix().empty()) std::cerr << "  fix: " << asnde::printable(e.fix()) << "\n";
    return asnde::kExitBadInput;
  } catch (const asnde::InternalError& e) {
    std::cerr << who << "internal error (please report): " << e.what() << "\n";
    return asnde::kExitInternal;
  } catch (const std::bad_alloc&) {
    std::cerr << who << "error: out of memory; ask for fewer points or a smaller grid\n";
    return asnde::kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << who << "internal error (please report): " << e.what() << "\n";
    return asnde::kExitInternal;
  }
  return asnde::kExitOk;
}

// The first argument that is not an option: the command.
std::string command_of(int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    if (argv[i][0] != '-') return argv[i];
  return {};
}

}  // namespace

int main(int argc, char** argv) {
  asnde::tune_allocator();
#ifdef ASNDE_WITH_MPI
  asnde::mpi::Session session(&argc, &argv);
  asnde::cli::mpi_place() = {session.rank(), session.size()};
  if (session.size() > 1 && command_of(argc, argv) != "verify") {
    // Every rank sees the same command line and stops the same way.
    if (session.rank() == 0)
      std::cerr << "error: mpirun: only `asnde-audit verify` spreads over MPI ranks (" << session.size()
                << " ranks here)\n  fix: run `asnde-audit " << command_of(argc, argv)
                << "` without mpirun, or with -n 1\n";
    return asnde::kExitBadInput;
  }
  const int status = run_cli(argc, argv);
  // An error on one rank leaves the others waiting for it: end them all.
  if (session.size() > 1 && status >= asnde::kExitBadInput) session.abort(status);
  return status;
#else
  return run_cli(argc, argv);
#endif
}
