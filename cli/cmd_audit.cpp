// asnde-audit audit CKPT --out DIR [--quick | --thorough] [--data CSV [--region tube]] ...
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "cli/commands.hpp"
#ifdef ASNDE_WITH_MPI
#include "verify/mpi_rounds.hpp"
#endif
#include "models/checkpoint.hpp"
#include "models/error.hpp"
#include "reports/atomic_file.hpp"
#include "reports/audit_json.hpp"
#include "reports/cert_json.hpp"
#include "reports/full_audit.hpp"
#include "reports/worst_json.hpp"

namespace asnde::cli {

namespace {
struct AuditArgs {
  std::string checkpoint, out, data, region = "box", slice, slice_at, progress = "auto", domain;
  bool quick = false, thorough = false, no_search = false, no_verify = false, no_invariance = false,
       no_rate = false, no_slice = false, drop = false, print_json = false, boxes = false,
       no_time_limits = false, prove_max = false, no_prove_max = false;
  int cells = 16, dilate = 1, threads = 0;
  std::uint64_t seed = 0;
  double verify_time = -1, search_time = -1, prove_time = -1;
  std::size_t prove_boxes = 0;
  std::size_t samples = 0, verify_boxes = 0, rate_boxes = 0, refine_constants = 0;
};

void parse_slice(const Model& model, const AuditArgs& a, SliceConfig& c) {
  if (!a.slice.empty()) {
    const auto comma = a.slice.find(',');
    const int ia = comma == std::string::npos ? -1 : coordinate_index(model, a.slice.substr(0, comma));
    const int ib = comma == std::string::npos ? -1 : coordinate_index(model, a.slice.substr(comma + 1));
    if (ia < 0 || ib < 0 || ia == ib)
      throw InputError("--slice", "", "expected two different coordinate names such as x1,x2, found \"" + a.slice + "\"",
                       "use x1..x" + std::to_string(model.n) + (model.m ? ", u1.., udot1.." : ""));
    c.axis_a = ia, c.axis_b = ib;
  }
  if (!a.slice_at.empty()) {
    c.fixed = model.domain.joint().center();
    std::stringstream ss(a.slice_at);
    std::string item;
    while (std::getline(ss, item, ',')) {
      const auto eq = item.find('=');
      const int k = eq == std::string::npos ? -1 : coordinate_index(model, item.substr(0, eq));
      double v = 0;
      bool ok = k >= 0;
      if (ok) {
        try {
          std::size_t used = 0;
          v = std::stod(item.substr(eq + 1), &used);
          ok = used == item.size() - eq - 1 && std::isfinite(v);
        } catch (const std::exception&) {
          ok = false;
        }
      }
      if (!ok)
        throw InputError("--slice-at", "", "expected name=value pairs such as x3=0.1,udot1=0, found \"" + item + "\"");
      c.fixed[k] = v;
    }
  }
}
}  // namespace

void add_audit_command(CLI::App& app) {
  auto a = std::make_shared<AuditArgs>();
  CLI::App* sub = app.add_subcommand(
      "audit",
      "The full certificate audit in one run: the sampled audit (interior, exterior shell, data hull), the\n"
      "worst-case search seeded from it, the verifier, the forward-invariance check of the box, the\n"
      "contraction-rate bracket and a 2-D slice, with the ISS certificate card. Writes DIR/audit.json\n"
      "(asnde-full-audit/1) and the parts' own files. About a minute by default; --quick, --thorough.");
  sub->add_option("checkpoint", a->checkpoint, "asnde-checkpoint/1 JSON file")->required();
  add_progress_option(sub, a->progress);
  add_domain_option(sub, a->domain);
  sub->add_option("--out", a->out, "the directory to write audit.json, sample.json, worst.json, cert.json to")
      ->required();
  auto* quick = sub->add_flag("--quick", a->quick, "a few seconds: 8192 samples, 5-s verifier, short search");
  auto* thorough = sub->add_flag("--thorough", a->thorough,
                                 "tens of minutes: 2^20 samples, 300-s verifier, 24+8 search starts");
  quick->excludes(thorough);
  sub->add_option("--data,--hull", a->data,
                  "CSV of observed points (x1..xn, u1..um[, udot..]): adds the data-hull sample region, and the "
                  "tube with --region tube");
  sub->add_option("--region", a->region, "what the verifier proves over: box (default) or tube (needs --data)")
      ->check(CLI::IsMember({"box", "tube"}));
  sub->add_option("--cells", a->cells, "--region tube: grid cells per (x, u) axis (default 16)");
  sub->add_option("--dilate", a->dilate, "--region tube: dilation in cells (default 1)");
  sub->add_option("--samples", a->samples, "interior Sobol points (default: the preset's, 65536)")
      ->check(kNonNegative);
  sub->add_option("--verify-time", a->verify_time, "the verifier's time limit in seconds (default: the preset's, 30)")
      ->check(kNonNegative);
  sub->add_option("--verify-boxes", a->verify_boxes,
                  "the verifier's box budget (default: the preset's, 2000000); with --verify-time 0 the result does "
                  "not depend on the machine's speed")
      ->check(kNonNegative);
  sub->add_option("--rate-boxes", a->rate_boxes,
                  "the box budget of each verifier run of the contraction-rate bracket (default: the preset's,\n"
                  "20000 / 100000 / 2000000 for quick / default / thorough)")
      ->check(kNonNegative);
  sub->add_option("--refine-constants", a->refine_constants,
                  "after the verifier's search, bound up to N more boxes halving the certified boxes that set the\n"
                  "worst proven m_lo, m_hi, b_u, b_w (tighter proven ISS constants; default 0)")
      ->check(kNonNegative);
  sub->add_option("--search-time", a->search_time, "the search's time limit in seconds (default: the preset's, 30)")
      ->check(kNonNegative);
  sub->add_flag("--prove-max", a->prove_max,
                "after the search, bracket max r with proof (as search --prove): the card shows max r as\n"
                "[proven lower, proven upper]; on in --thorough");
  sub->add_flag("--no-prove-max", a->no_prove_max, "skip that bracket (in --thorough too)");
  sub->add_option("--prove-time", a->prove_time, "the bracket's time limit in seconds (default 60; thorough 120)")
      ->check(kNonNegative);
  sub->add_option("--prove-boxes", a->prove_boxes,
                  "the bracket's box budget (default 500000; thorough 2000000)")
      ->check(kNonNegative);
  sub->add_flag("--no-time-limits", a->no_time_limits,
                "every part stops on its box / iteration budget only, so the results depend on the seed alone,\n"
                "not on the machine's speed or load (the run may then take longer than the preset's times)");
  sub->add_flag("--boxes", a->boxes,
                "list every leaf box in cert.json, for asnde-audit recheck (large: about 150 bytes a box)");
  sub->add_flag("--no-search", a->no_search, "skip the worst-case search");
  sub->add_flag("--no-verify", a->no_verify, "skip the verifier (the card then has no proven part)");
  sub->add_flag("--no-invariance", a->no_invariance, "skip the forward-invariance check");
  sub->add_flag("--no-rate", a->no_rate, "skip the contraction-rate bracket");
  sub->add_flag("--no-slice", a->no_slice, "skip the 2-D slice for the heatmap");
  sub->add_option("--slice", a->slice, "the heatmap's axes, two coordinate names (default x1,x2)");
  sub->add_option("--slice-at", a->slice_at,
                  "values of the other coordinates on the slice, e.g. x3=0.1,udot1=0 (default: the box centre)");
  sub->add_option("--seed", a->seed, "seed of every random choice (default 0)");
  sub->add_option("--threads", a->threads, "threads / worker processes (default: all); results do not depend on it")
      ->check(kThreads);
  sub->add_flag("--drop-dmdu-udot", a->drop, "ablation (iv): leave sum_j dM/du_j udot_j out of Mdot everywhere");
  sub->add_flag("--print-json", a->print_json, "also print audit.json on stdout");
  sub->callback([a] {
    const Model model = load_model(a->checkpoint, a->domain);
    FullAuditConfig c =
        FullAuditConfig::preset_config(a->quick ? "quick" : a->thorough ? "thorough" : "default", model);
    if (a->region == "tube" && a->data.empty())
      throw InputError("--region", "", "--region tube needs the observed points", "add --data DATA.csv");
    c.sample.hull_csv = a->data;
    c.tube = a->region == "tube";
    c.tube_csv = a->data;
    c.tube_cells = a->cells;
    c.tube_dilate = a->dilate;
    if (a->samples) c.sample.count = a->samples;
    if (a->verify_time >= 0) c.verify.time_limit = a->verify_time;
    if (a->prove_max) c.prove_max = true;
    if (a->no_prove_max) c.prove_max = false;
    if (a->prove_time >= 0) c.max_bound.time_limit = a->prove_time;
    if (a->prove_boxes) c.max_bound.max_boxes = a->prove_boxes;
    if (a->no_time_limits)
      c.search.time_limit = c.verify.time_limit = c.rate.verify.time_limit = c.invariance.time_limit =
          c.max_bound.time_limit = 0;
    if (a->verify_boxes) c.verify.max_boxes = a->verify_boxes;
    if (a->rate_boxes) c.rate.verify.max_boxes = a->rate_boxes;
    c.verify.refine_boxes = a->refine_constants;
    if (a->search_time >= 0) c.search.time_limit = a->search_time;
    c.run_search = !a->no_search;
    c.run_verify = !a->no_verify;
    c.run_invariance = !a->no_invariance;
    c.run_rate = !a->no_rate && !a->no_verify;
    c.run_slice = c.run_slice && !a->no_slice;
    c.sample.seed = c.search.seed = c.invariance.seed = a->seed;
    c.sample.threads = c.search.threads = c.verify.threads = c.rate.verify.threads = c.max_bound.threads = a->threads;
    c.sample.drop_dMdu_udot = c.search.drop_dMdu_udot = c.verify.drop_dMdu_udot = a->drop;
    if (c.run_slice) {
      parse_slice(model, *a, c.slice);
      check_slice_config(model, c.slice, "--slice");
    }
#ifdef ASNDE_WITH_MPI
    // Under mpirun the sample's blocks and the verifier's boxes (the verify part
    // and the rate bracket's runs) spread over the ranks; the search and the
    // other parts run on rank 0, which writes every file.
    std::unique_ptr<mpi::Spread> spread;
    std::unique_ptr<mpi::Runner> runner;
    if (mpi_place().size > 1) {
      spread = std::make_unique<mpi::Spread>();
      c.sample.spread = spread.get();
      if (mpi_place().rank > 0) {
        run_sample_audit(model, c.sample);
        return mpi::serve(model, a->threads);
      }
      runner = std::make_unique<mpi::Runner>();
      c.verify.runner = c.rate.verify.runner = runner.get();
    }
#endif
    namespace fs = std::filesystem;
    std::error_code ec;
    fs::create_directories(a->out, ec);
    if (ec || !fs::is_directory(a->out))
      throw InputError(a->out, "", "cannot create the output directory: " + ec.message(),
                       "choose a writable --out directory");

    // Each part's summary as it ends; progress in between (--progress).
    Progress progress(progress_mode(a->progress));
    c.verify.progress = verify_progress(progress, "verify");
    c.rate.verify.progress = verify_progress(progress, "rate bracket");
    const FullAudit audit = run_full_audit(
        model, c, [&](const std::string& stage) { progress.phase(stage); },
        [&](const std::string& part, const FullAudit& so_far) {
          progress.finish();
          std::cerr << full_audit_part_summary(model, so_far, part);
        });
    progress.finish();

    // The parts first, audit.json last: a directory without audit.json is not a finished audit.
    const fs::path dir(a->out);
    nlohmann::json files = {{"sample", "sample.json"}};
    write_file_atomic((dir / "sample.json").string(), sample_audit_json(model, audit.sample).dump(2) + "\n");
    if (audit.search) {
      write_file_atomic((dir / "worst.json").string(), worst_case_json(model, *audit.search).dump(2) + "\n");
      files["search"] = "worst.json";
    }
    if (audit.verify) {
      write_file_atomic((dir / "cert.json").string(),
                        [&](std::ostream& out) { write_cert(out, model, *audit.verify, a->boxes); });
      files["verify"] = "cert.json";
    }
    const nlohmann::json doc = full_audit_json(model, audit, files);
    write_file_atomic((dir / "audit.json").string(), doc.dump(1) + "\n");
    std::cerr << full_audit_part_summary(model, audit, "iss") << "  wrote " << (dir / "audit.json").string() << " ("
              << audit.wall_s << " s)\n";
    if (a->print_json) std::cout << doc.dump(2) << "\n";
  });
}

}  // namespace asnde::cli
