// asnde-audit verify CKPT --out cert.json [--region box|tube --data CSV --cells K --dilate D]
//                       [--bounder affine|best|interval] [--order volume|decide|worst] [--boxes] [--max-boxes N] [--time-limit S]
//                       [--state-file F --checkpoint-every S] [--resume F]
// asnde-audit recheck CKPT cert.json
#include <unistd.h>

#include <cstdio>
#include <iostream>

#include "cli/commands.hpp"
#include "models/checkpoint.hpp"
#include "models/error.hpp"
#include "reports/atomic_file.hpp"
#include "reports/cert_json.hpp"
#include "verify/affine_bounds.hpp"
#include "verify/recheck.hpp"
#include "verify/region.hpp"
#include "verify/shards.hpp"
#ifdef ASNDE_WITH_MPI
#include "verify/mpi_rounds.hpp"
#endif

namespace asnde::cli {

namespace {
struct VerifyArgs {
  std::string checkpoint, out, region = "box", data, bounder = "affine", order = "volume", resume, shard;
  int cells = 16, dilate = 1, fresh_budget = 2048, third_order_inputs = BounderOptions{}.third_order_inputs;
  std::string fresh = "all", progress = "auto", domain;
  bool boxes = false, fold = false, first_order = false, coordinate_frame = false;
  VerifyConfig config;
};

struct RecheckArgs {
  std::string checkpoint, cert, out;
  RecheckOptions options;
};
}  // namespace

void add_verify_command(CLI::App& app) {
  auto a = std::make_shared<VerifyArgs>();
  VerifyConfig& c = a->config;
  CLI::App* sub = app.add_subcommand(
      "verify",
      "Sound branch and bound: proves S <= 0 (certified) or lambda_max(S) > 0 (violated) box by box over the\n"
      "domain box or the data's tube, with outward-rounded affine and interval bounds; the rest is undecided.");
  sub->add_option("checkpoint", a->checkpoint, "asnde-checkpoint/1 JSON file")->required();
  sub->add_option("--out", a->out, "the certificate JSON (asnde-cert/1) to write")->required();
  add_progress_option(sub, a->progress);
  add_domain_option(sub, a->domain);
  sub->add_option("--region", a->region, "box (the domain box, default) or tube (cells the data visits)")
      ->check(CLI::IsMember({"box", "tube"}));
  sub->add_option("--data", a->data, "--region tube: CSV of observed points (columns x1..xn, u1..um)");
  sub->add_option("--cells", a->cells, "--region tube: grid cells per (x, u) axis (default 16)");
  sub->add_option("--dilate", a->dilate, "--region tube: dilation in cells (default 1)");
  sub->add_option("--bounder", a->bounder,
                  "affine (default), best (affine, then interval where undecided), or interval")
      ->check(CLI::IsMember({"best", "affine", "interval"}));
  sub->add_option("--order", a->order,
                  "queue order: volume (default: largest undecided volume), decide (that per closeness of the\n"
                  "parent's bounds to a verdict), worst")
      ->check(CLI::IsMember({"decide", "volume", "worst"}));
  sub->add_option("--fresh-symbols", a->fresh,
                  "affine bounder: which nonlinear errors inside a network get their own symbol: all (default),\n"
                  "values (activations only: faster, looser) or none")
      ->check(CLI::IsMember({"all", "values", "none"}));
  sub->add_option("--fresh-budget", a->fresh_budget,
                  "affine bounder: fresh symbols kept per layer (order reduction; default 2048; lower it for wide networks)")
      ->check(CLI::PositiveNumber);
  sub->add_flag("--fold-fresh-symbols", a->fold,
                "affine bounder: fold each network's fresh symbols into remainders at its outputs (ablation;\n"
                "by default they are carried through the rest of the residual: tighter, more volume decided per second)");
  sub->add_flag("--first-order", a->first_order,
                "affine bounder: give every nonlinear error of a network its own symbol (ablation; by default\n"
                "the second-order terms of the box's (x, u) symbols are kept as monomial symbols: tighter)");
  sub->add_option("--third-order-inputs", a->third_order_inputs,
                  "affine bounder: keep the third-order terms of the box's (x, u) symbols as cubic symbols where\n"
                  "n + m is at most this (0 to 8; default 6; 0: never)")
      ->check(CLI::Range(0, 8));
  sub->add_flag("--coordinate-frame", a->coordinate_frame,
                "affine bounder, n > 2: carry the state's derivatives along the coordinate axes (ablation; by\n"
                "default along the eigenvectors of S at each box's centre, whose forms are tighter)");
  sub->add_flag("--boxes", a->boxes, "write every leaf box with its verdict and bounds (for recheck)");
  sub->add_option("--max-boxes", c.max_boxes, "boxes bounded before stopping (default 200000)")
      ->check(kNonNegative);
  sub->add_option("--time-limit", c.time_limit, "wall-clock limit in seconds, 0 = none (default 60)")
      ->check(kNonNegative);
  sub->add_option("--min-width", c.min_width, "smallest relative box width that is still split (default 1e-6)")
      ->check(kNonNegative);
  sub->add_option("--threads", c.threads,
                  "OpenMP threads (per MPI rank under mpirun; default: all); results do not depend on it")
      ->check(kThreads);
  sub->add_option("--batch", c.batch,
                  "boxes bounded per round (default 256); the result depends on it, not on the thread or\n"
                  "rank count: give at least 16 x ranks x threads under mpirun so that no rank waits")
      ->check(CLI::Range(std::size_t{1}, std::size_t{1} << 24));
  sub->add_option("--state-file", c.state_file, "write the frontier here (every --checkpoint-every s and at the end)");
  sub->add_option("--checkpoint-every", c.checkpoint_every, "seconds between state writes (default 0: only at the end)")
      ->check(kNonNegative);
  sub->add_option("--shard", a->shard,
                  "I/N: verify shard I (0-based) of N, a deterministic part of the region balanced by a first\n"
                  "bounding pass; join the N certificates (each written with --boxes) with asnde-audit merge");
  sub->add_option("--resume", a->resume, "continue the run whose --state-file this is (same checkpoint)");
  sub->add_flag("--no-look-ahead", [a](std::int64_t) { a->config.look_ahead = false; },
                "bound every box the splitter makes (by default a box whose centre value shows its bounds\n"
                "cannot exclude 0 is split again first)");
  sub->add_option("--refine-constants", c.refine_boxes,
                  "after the search, bound up to N more boxes halving the certified boxes that set the worst\n"
                  "proven m_lo, m_hi, b_u, b_w (tighter proven ISS constants; verdicts unchanged; default 0)")
      ->check(kNonNegative);
  sub->add_flag("--no-udot-pieces", [a](std::int64_t) { a->config.udot_pieces = false; },
                "bound an undecided box only as a whole (by default it is also bounded on pieces of its udot\n"
                "range from the same network evaluation, and its decided pieces become leaves)");
  sub->add_flag("--no-parent-forms", [a](std::int64_t) { a->config.parent_forms = false; },
                "bound the boxes an undecided box is split into only by their own network evaluation (by\n"
                "default they are first bounded from its forms restricted to them, and those decided so\n"
                "become leaves)");
  sub->add_flag("--no-cuts", [a](std::int64_t) { a->config.cuts = false; },
                "give undecided boxes no cuts (by default each is also bounded on the two sides of a plane\n"
                "across the surface r = 0, and the parts proven there count as certified and violated)");
  sub->add_option("--cut-slices", c.cut_slices,
                  "0 (default): cut each undecided box by a plane in (x, u, udot); N >= 1: by a plane in\n"
                  "(x, u) per slice of its udot range, N equal slices (1: one cut over the whole range)")
      ->check(CLI::Range(0, 64));
  sub->add_flag("--drop-dmdu-udot", c.drop_dMdu_udot, "ablation (iv): leave sum_j dM/du_j udot_j out of Mdot");
  sub->callback([a, sub] {
    if (!a->resume.empty()) {
      // The region and the settings that shape the result come from the state;
      // those given here must agree with it (resume_verify checks).
      for (const char* opt : {"--region", "--data", "--cells", "--dilate", "--shard"})
        if (sub->count(opt) > 0)
          throw InputError(opt, "", "a resumed run verifies the region its state file records",
                           std::string("drop ") + opt + " when resuming, or start a new run without --resume");
      const std::pair<const char*, const char*> settings[] = {
          {"--min-width", "min_width"},           {"--bounder", "bounder"},
          {"--order", "order"},                   {"--no-look-ahead", "look_ahead"},
          {"--no-udot-pieces", "udot_pieces"},    {"--no-parent-forms", "parent_forms"},
          {"--no-cuts", "cuts"},                  {"--cut-slices", "cut_slices"},
          {"--refine-constants", "refine_constants"}, {"--drop-dmdu-udot", "drop_dMdu_udot"},
          {"--batch", "batch"},
          {"--fresh-symbols", "fresh_symbols"},   {"--fresh-budget", "fresh_symbol_budget"},
          {"--fold-fresh-symbols", "carry_fresh_symbols"}, {"--first-order", "second_order"},
          {"--third-order-inputs", "third_order_inputs"},
          {"--coordinate-frame", "eigen_frame"}};
      for (const auto& [opt, name] : settings)
        if (sub->count(opt) > 0) a->config.explicit_settings.push_back(name);
    }
    refuse_output_over_inputs(a->out, {a->checkpoint, a->domain, a->data, a->resume, a->config.state_file});
    refuse_output_over_inputs(a->config.state_file, {a->checkpoint, a->domain, a->data});
    const Model model = load_model(a->checkpoint, a->domain);
    a->config.bounder = *parse_bounder(a->bounder);
    a->config.order = *parse_queue_order(a->order);
    BounderOptions& b = a->config.affine;
    b.fresh_symbols = a->fresh == "all" ? FreshSymbols::kAll : a->fresh == "values" ? FreshSymbols::kValues
                                                                                     : FreshSymbols::kNone;
    b.fresh_symbol_budget = a->fresh_budget;
    b.carry_fresh_symbols = !a->fold;
    b.second_order = !a->first_order;
    b.third_order_inputs = a->third_order_inputs;
    b.eigen_frame = !a->coordinate_frame;
    if (const std::string bad = b.invalid(); !bad.empty()) throw InputError("--fresh-budget", "", bad);
    if (!a->config.state_file.empty() && a->config.checkpoint_every <= 0) a->config.checkpoint_every = 0;
    const MpiPlace place = mpi_place();
#ifdef ASNDE_WITH_MPI
    // Under mpirun: ranks > 0 bound what rank 0 sends them; rank 0 runs the
    // branch and bound and writes every file.
    if (place.size > 1 && place.rank > 0) return mpi::serve(model, a->config.threads);
    std::unique_ptr<mpi::Runner> runner;
    if (place.size > 1) runner = std::make_unique<mpi::Runner>();
    a->config.runner = runner.get();
#endif
    // Progress on stderr (--progress): a live line on a terminal, a log line every 10 s elsewhere.
    Progress progress(progress_mode(a->progress));
    a->config.progress = verify_progress(progress, "verify");
    VerifyResult res;
    if (!a->resume.empty()) {
      res = resume_verify(model, a->resume, a->config);
    } else {
      Region region = box_region(model);
      if (a->region == "tube") {
        if (a->data.empty())
          throw InputError("--data", "", "--region tube needs the observed points", "add --data DATA.csv");
        TubeStats st;
        region = tube_region_from_csv(model, a->data, a->cells, a->dilate, &st);
        std::cerr << "tube: " << st.points << " points (" << st.outside << " outside the domain), " << st.marked_cells
                  << " cells visited, " << st.cells << " after dilation by " << a->dilate << " = "
                  << 100 * region.volume_fraction_of_domain << "% of the domain\n";
      } else if (!a->data.empty()) {
        throw InputError("--data", "", "--data is only read with --region tube", "add --region tube or drop --data");
      }
      if (!a->shard.empty()) {
        const auto [index, count] = parse_shard(a->shard, "--shard");
        const ShardPlan plan = plan_shards(model, region, count, a->config);
        region = shard_region(region, plan, index);
        double total = 0;
        for (double l : plan.load) total += l;
        std::cerr << "shard " << index << "/" << count << ": " << region.cells.size() << " of " << plan.units.size()
                  << " units, " << 100 * region.volume_fraction_of_domain << "% of the domain, estimated work "
                  << 100 * plan.load[static_cast<std::size_t>(index)] / total << "% of the region's\n";
      }
      res = verify(model, region, a->config);
    }
    progress.finish();
    write_file_atomic(a->out, [&](std::ostream& out) { write_cert(out, model, res, a->boxes); });
    std::cerr << cert_summary(model, res);
    if (place.size > 1) std::cerr << "  on " << place.size << " MPI ranks\n";
    std::cerr << "  wrote " << a->out << "\n";
  });
}

void add_recheck_command(CLI::App& app) {
  auto a = std::make_shared<RecheckArgs>();
  CLI::App* sub = app.add_subcommand(
      "recheck",
      "Re-verifies a certificate written with --boxes, independently of the run that made it: every box is\n"
      "bounded again, the boxes must cover the region exactly, and every claimed number (fractions, bounds,\n"
      "constants, counterexample, lambda, domain, region) is recomputed; each claim that fails is named.\n"
      "Exit status 0 when every verdict is confirmed, 1 when any is not.");
  sub->add_option("checkpoint", a->checkpoint, "asnde-checkpoint/1 JSON file")->required();
  sub->add_option("certificate", a->cert, "asnde-cert/1 JSON written by verify --boxes")->required();
  sub->add_option("--out", a->out, "write the recheck's findings as JSON");
  sub->add_option("--data", a->options.data_file,
                  "a tube certificate: the data file its tube was built from (default: the path it names)");
  sub->callback([a] {
    refuse_output_over_inputs(a->out, {a->checkpoint, a->cert, a->options.data_file});
    const Model model = load_checkpoint(a->checkpoint);
    const RecheckResult r = recheck_certificate(model, a->cert, a->options);
    if (!a->out.empty()) write_file_atomic(a->out, recheck_json(r).dump(1) + "\n");
    std::cout << recheck_summary(r);
    if (!r.confirmed) throw CheckFailed("the certificate was not confirmed");
  });
}

}  // namespace asnde::cli
