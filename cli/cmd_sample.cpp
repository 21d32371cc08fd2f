// asnde-audit sample CKPT [--grid K | --sobol N | --uniform N] [--shell DELTA] [--hull DATA.csv] --out audit.json
#include <iostream>

#include "cli/commands.hpp"
#ifdef ASNDE_WITH_MPI
#include "verify/mpi_rounds.hpp"
#endif
#include "models/checkpoint.hpp"
#include "models/error.hpp"
#include "reports/atomic_file.hpp"
#include "reports/audit_json.hpp"
#include "sampling/sample_audit.hpp"

namespace asnde::cli {

namespace {
struct SampleArgs {
  std::string checkpoint, out, progress = "auto", domain;
  SampleAuditConfig config;
  long grid = 0;
  std::size_t sobol = 0, uniform = 0;
  bool print_json = false;
};
}  // namespace

void add_sample_command(CLI::App& app) {
  auto a = std::make_shared<SampleArgs>();
  SampleAuditConfig& c = a->config;
  CLI::App* sub = app.add_subcommand(
      "sample",
      "The sampled certificate audit: statistics of r = lambda_max(S) over the domain box (interior),\n"
      "its exterior shell and the hull of observed data. Sampled evidence, not a proof.");
  sub->add_option("checkpoint", a->checkpoint, "asnde-checkpoint/1 JSON file")->required();
  add_progress_option(sub, a->progress);
  add_domain_option(sub, a->domain);
  sub->add_option("--out", a->out, "the audit JSON (asnde-audit/1) to write")->required();
  auto* grid = sub->add_option("--grid", a->grid, "interior: full tensor grid with K points per axis of (x, u, udot)")
      ->check(kNonNegative);
  auto* sobol = sub->add_option("--sobol", a->sobol, "interior: N scrambled Sobol points (the default, N = 65536)")
      ->check(kNonNegative);
  auto* uniform = sub->add_option("--uniform", a->uniform, "interior: N independent uniform points")
      ->check(kNonNegative);
  grid->excludes(sobol)->excludes(uniform);
  sobol->excludes(uniform);
  sub->add_option("--shell", c.shell_delta,
                  "also sample the exterior shell: points outside the box at normalized distance in (0, DELTA], "
                  "DELTA a fraction of each side (e.g. 0.05)")
      ->check(kNonNegative);
  sub->add_option("--shell-points", c.shell_count, "shell points (default: as many as the interior)")
      ->check(kNonNegative);
  sub->add_option("--hull", c.hull_csv,
                  "also sample the convex hull of observed points: CSV with x1..xn, u1..um[, udot1..udotm]");
  sub->add_option("--hull-points", c.hull_count, "hull points (default: as many as the interior)")
      ->check(kNonNegative);
  sub->add_option("--seed", c.seed, "seed of every random choice (default: 0)");
  sub->add_option("--threads", c.threads, "OpenMP threads (default: all); results do not depend on it")
      ->check(kThreads);
  sub->add_flag("--drop-dmdu-udot", c.drop_dMdu_udot, "ablation (iv): leave sum_j dM/du_j udot_j out of Mdot");
  sub->add_flag("--print-json", a->print_json, "also print the audit JSON on stdout");
  sub->callback([a, grid, uniform, sobol] {
    SampleAuditConfig& cfg = a->config;
    if (grid->count()) {
      cfg.method = SampleAuditConfig::Method::kGrid;
      cfg.grid_per_axis = a->grid;
    } else if (uniform->count()) {
      cfg.method = SampleAuditConfig::Method::kUniform;
      cfg.count = a->uniform;
    } else if (sobol->count()) {
      cfg.count = a->sobol;
    }
    if ((cfg.method != SampleAuditConfig::Method::kGrid) && cfg.count == 0)
      throw InputError("--sobol/--uniform", "", "expected at least one point, found 0");
    refuse_output_over_inputs(a->out, {a->checkpoint, a->domain, cfg.hull_csv});
    const Model model = load_model(a->checkpoint, a->domain);
#ifdef ASNDE_WITH_MPI
    // Under mpirun each rank evaluates its blocks of every chunk; rank 0 combines
    // them and writes the result.
    std::unique_ptr<mpi::Spread> spread;
    if (mpi_place().size > 1) spread = std::make_unique<mpi::Spread>(), cfg.spread = spread.get();
#endif
    if (mpi_place().rank > 0) {
      run_sample_audit(model, cfg);
      return;
    }
    Progress progress(progress_mode(a->progress));
    const SampleAudit audit =
        run_sample_audit(model, cfg, [&](const std::string& region, std::size_t done, std::size_t total) {
          progress.update(region, done, total);
        });
    progress.finish();
    const nlohmann::json doc = sample_audit_json(model, audit);
    write_file_atomic(a->out, doc.dump(2) + "\n");
    std::cerr << sample_audit_summary(model, audit) << "  wrote " << a->out << "\n";
    if (a->print_json) std::cout << doc.dump(2) << "\n";
  });
}

}  // namespace asnde::cli
