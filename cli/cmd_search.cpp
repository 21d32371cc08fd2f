// asnde-audit search CKPT --out worst.json [--method ipopt|direct|mlsl] ...
#include <iostream>
#include <optional>
#include <sstream>

#include "cli/commands.hpp"
#include "models/checkpoint.hpp"
#include "models/error.hpp"
#include "reports/atomic_file.hpp"
#include "reports/worst_json.hpp"
#include "verify/max_bound.hpp"
#include "verify/worst_case.hpp"

#include <unistd.h>

#include <cstdio>

namespace asnde::cli {

namespace {
struct SearchArgs {
  std::string checkpoint, out, method = "portfolio", bounder = "affine", progress = "auto", domain;
  std::vector<std::string> starts;
  SearchConfig config;
  bool prove = false, no_look_ahead = false;
  MaxBoundConfig proof;
};

Eigen::VectorXd parse_point(const std::string& s) {
  std::vector<double> v;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      std::size_t used = 0;
      v.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw InputError("--start", "", "expected comma-separated numbers x1,..,xn,u1,..,um,udot1,..,udotm, found \"" +
                                          s + "\"");
    }
  }
  return Eigen::Map<Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}
}  // namespace

void add_search_command(CLI::App& app) {
  auto a = std::make_shared<SearchArgs>();
  SearchConfig& c = a->config;
  CLI::App* sub = app.add_subcommand(
      "search",
      "Worst-case search: the largest r = lambda_max(S) over the domain box, by Ipopt multi-start on\n"
      "max v^T S(z) v, ||v|| = 1 (or NLopt's global methods). A lower bound on max r, not a proof.");
  sub->add_option("checkpoint", a->checkpoint, "asnde-checkpoint/1 JSON file")->required();
  add_progress_option(sub, a->progress);
  add_domain_option(sub, a->domain);
  sub->add_option("--out", a->out, "the result JSON (asnde-worst/1) to write")->required();
  sub->add_option("--method", a->method,
                  "portfolio (default): all of the following in one budget, the best kept and each listed;\n"
                  "ipopt: multi-start Ipopt; direct: NLopt DIRECT-L (global, derivative-free); mlsl: NLopt MLSL\n"
                  "with BOBYQA; NLopt results are polished by Ipopt")
      ->check(CLI::IsMember({"portfolio", "ipopt", "direct", "mlsl"}));
  sub->add_option("--seed-points", c.seed_points, "scrambled Sobol points evaluated to choose starts (default 16384)")
      ->check(kNonNegative);
  sub->add_option("--starts", c.top_starts, "starts from the best Sobol points (default 12)")
      ->check(kNonNegative);
  sub->add_option("--random-starts", c.random_starts, "uniform random starts (default 4)")
      ->check(kNonNegative);
  sub->add_option("--start", a->starts, "a further start x1,..,xn,u1,..,um,udot1,..,udotm (repeatable)");
  sub->add_option("--tol", c.tolerance, "Ipopt tolerance (default 1e-10)")->check(kPositive);
  sub->add_option("--max-iter", c.max_iterations, "Ipopt iterations per start (default 500)")
      ->check(kNonNegative);
  auto* time_opt =
      sub->add_option("--time-limit", c.time_limit,
                      "wall-clock limit in seconds (default: none; with --prove, of the whole run, default 60,\n"
                      "a quarter of it for the search)")
          ->check(kNonNegative);
  sub->add_option("--nlopt-evals", c.nlopt_max_evals, "NLopt evaluation budget (default 20000)")
      ->check(kNonNegative);
  sub->add_option("--seed", c.seed, "seed of the Sobol scramble and the random starts (default 0)");
  sub->add_option("--threads", c.threads, "worker processes (default: all cores); results do not depend on it")
      ->check(kThreads);
  sub->add_option("--shell", c.shell_delta,
                  "search the box grown by DELTA of each side (the exterior shell's outer box); default 0")
      ->check(kNonNegative);
  sub->add_flag("--drop-dmdu-udot", c.drop_dMdu_udot, "ablation (iv): leave sum_j dM/du_j udot_j out of Mdot");
  sub->add_flag("--prove", a->prove,
                "after the search, a branch and bound on the verifier's proven upper bound: max r as a proven\n"
                "bracket [r_max_lower_bound, r_max_upper_bound], written to worst.json");
  sub->add_option("--rel-tol", a->proof.rel_tol, "with --prove: stop when the bracket is within T of r_max, relative "
                                                 "(default 1e-3)")
      ->check(kNonNegative);
  sub->add_option("--abs-tol", a->proof.abs_tol, "with --prove: or within this absolute width (default 0)")
      ->check(kNonNegative);
  sub->add_option("--prove-boxes", a->proof.max_boxes,
                  "with --prove: boxes bounded at most (default 10^7); with --time-limit 0 the result does not\n"
                  "depend on the machine or the thread count")
      ->check(kNonNegative);
  sub->add_flag("--no-look-ahead", a->no_look_ahead,
                "with --prove: always halve a box (ablation; by default a box whose bound did not improve on\n"
                "its parent's is cut into 4 or 8 pieces at once)");
  sub->add_option("--bounder", a->bounder, "with --prove: affine (default), interval, or best")
      ->check(CLI::IsMember({"affine", "interval", "best"}));
  sub->callback([a, time_opt] {
    refuse_output_over_inputs(a->out, {a->checkpoint, a->domain});
    SearchConfig cfg = a->config;
    cfg.method = a->method == "direct"  ? SearchConfig::Method::kDirect
                 : a->method == "mlsl"  ? SearchConfig::Method::kMlsl
                 : a->method == "ipopt" ? SearchConfig::Method::kIpopt
                                        : SearchConfig::Method::kPortfolio;
    for (const std::string& s : a->starts) cfg.given_starts.push_back(parse_point(s));
    const Model model = load_model(a->checkpoint, a->domain);
    // With --prove the time limit is the whole run's: a quarter for the search.
    const double total = a->prove ? (time_opt->count() ? cfg.time_limit : 60.0) : cfg.time_limit;
    if (a->prove && total > 0) cfg.time_limit = total / 4;
    SearchResult res = worst_case_search(model, cfg);
    std::optional<MaxBoundResult> proof;
    if (a->prove) {
      MaxBoundConfig pc = a->proof;
      pc.threads = cfg.threads;
      pc.bounder = *parse_bounder(a->bounder);
      pc.look_ahead = !a->no_look_ahead;
      pc.options = EvalOptions{cfg.drop_dMdu_udot, {}};
      pc.time_limit = total > 0 ? std::max(1e-3, total - res.wall_s) : 0;
      Progress progress(progress_mode(a->progress));
      progress.phase("prove max r");
      pc.progress = [&progress](const MaxBoundProgress& p) {
        char buf[256];
        std::snprintf(buf, sizeof buf, "prove: %zu boxes, %zu open: max r in [%.10g, %.10g]", p.boxes, p.open,
                      p.lower, p.upper);
        progress.update(buf, p.elapsed_s);
      };
      proof = prove_max_r(model, res.box, res.argmax, pc);
      progress.finish();
      adopt_best_point(model, res, proof->argmax, "proof");
    }
    write_file_atomic(a->out, worst_case_json(model, res, proof ? &*proof : nullptr).dump(2) + "\n");
    std::cerr << worst_case_summary(model, res, proof ? &*proof : nullptr) << "  wrote " << a->out << "\n";
  });
}

}  // namespace asnde::cli
