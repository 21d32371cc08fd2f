// asnde-audit: certify and audit learned continuous-time models.
// Exit statuses: 0 done, 1 a check failed, 2 bad input (file, flag or value), 3 internal error.
#include <unistd.h>
#include "asnde/version.hpp"

#include <cstdio>
#include <iostream>

#include "cli/commands.hpp"
#include "models/allocator.hpp"
#include "models/error.hpp"
#include "reports/point_output.hpp"
#include "verify/rounding.hpp"
#ifdef ASNDE_WITH_MPI
#include "verify/mpi_rounds.hpp"
#endif

namespace asnde::cli {

MpiPlace& mpi_place() {
  static MpiPlace place;
  return place;
}

void add_domain_option(CLI::App* sub, std::string& spec) {
  sub->add_option("--domain", spec,
                  "audit on this box instead of the checkpoint's domain: a domain object as in a checkpoint,\n"
                  "inline ('{\"x\": [[-1, 1], [-2, 2]]}'; parts left out stay the checkpoint's) or a JSON file");
}

Model load_model(const std::string& checkpoint, const std::string& domain_spec) {
  Model model = load_checkpoint(checkpoint);
  if (domain_spec.empty()) return model;
  override_domain(model, domain_spec);
  auto box = [](const Box& b) {
    std::string s;
    for (Eigen::Index k = 0; k < b.size(); ++k) s += (k ? ", [" : "[") + format_double(b.lo[k]) + ", " + format_double(b.hi[k]) + "]";
    return s;
  };
  std::cerr << "domain: the box given with --domain, not the checkpoint's: x " << box(model.domain.x);
  if (model.m > 0) std::cerr << ", u " << box(model.domain.u) << ", udot " << box(model.domain.udot);
  std::cerr << "\n";
  return model;
}

ProgressMode progress_mode(const std::string& flag) {
  if (flag == "bar") return ProgressMode::kBar;
  if (flag == "log") return ProgressMode::kLog;
  if (flag == "none") return ProgressMode::kNone;
  return ::isatty(STDERR_FILENO) == 1 ? ProgressMode::kBar : ProgressMode::kLog;
}

void add_progress_option(CLI::App* sub, std::string& flag) {
  sub->add_option("--progress", flag,
                  "progress on stderr: auto (default: bar on a terminal, log elsewhere), bar (a live line),\n"
                  "log (a line every 10 s and one per phase), none")
      ->check(CLI::IsMember({"auto", "bar", "log", "none"}));
}

Progress::Progress(ProgressMode mode) : mode_(mode) {}
Progress::~Progress() { finish(); }

void Progress::phase(const std::string& name) {
  const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  if (mode_ == ProgressMode::kLog) {
    std::fprintf(stderr, "%s ... (%.0f s)\n", name.c_str(), t);
    next_log_ = t + 10;
  } else if (mode_ == ProgressMode::kBar) {
    std::fprintf(stderr, "\r\033[K%s ...", name.c_str());
    dirty_ = true;
  }
  std::fflush(stderr);
}

void Progress::update(const std::string& text, double elapsed_s) {
  if (mode_ == ProgressMode::kNone) return;
  if (mode_ == ProgressMode::kLog) {
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    if (t < next_log_) return;
    next_log_ = t + 10;
    std::fprintf(stderr, "%s (%.0f s)\n", text.c_str(), elapsed_s);
  } else {
    std::fprintf(stderr, "\r\033[K%s (%.0f s)", text.c_str(), elapsed_s);
    dirty_ = true;
  }
  std::fflush(stderr);
}

void Progress::update(const std::string& label, std::size_t done, std::size_t total) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s: %zu / %zu points (%.0f%%)", label.c_str(), done, total,
                total ? 100.0 * static_cast<double>(done) / static_cast<double>(total) : 100.0);
  update(buf, std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count());
}

void Progress::finish() {
  if (mode_ == ProgressMode::kBar && dirty_) std::fprintf(stderr, "\r\033[K");
  dirty_ = false;
}

std::function<void(const VerifyProgress&)> verify_progress(Progress& progress, const std::string& label) {
  return [&progress, label](const VerifyProgress& p) {
    char buf[256];
    std::snprintf(buf, sizeof buf, "%s: %zu boxes, %zu queued: certified %.3f%%, violated %.3f%%, undecided %.3f%%",
                  label.c_str(), p.boxes, p.queued, 100 * p.certified, 100 * p.violated, 100 * p.undecided);
    progress.update(buf, p.elapsed_s);
  };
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
  const std::string command = command_of(argc, argv);
  if (session.size() > 1 && command != "verify" && command != "sample" && command != "audit") {
    // Every rank sees the same command line and stops the same way.
    if (session.rank() == 0)
      std::cerr << "error: mpirun: only `asnde-audit verify`, `sample` and `audit` spread over MPI ranks (" << session.size()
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
