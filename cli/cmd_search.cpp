// asnde-audit search CKPT --out worst.json [--method ipopt|direct|mlsl] ...
#include <iostream>
#include <sstream>

#include "cli/commands.hpp"
#include "models/checkpoint.hpp"
#include "models/error.hpp"
#include "reports/atomic_file.hpp"
#include "reports/worst_json.hpp"
#include "verify/worst_case.hpp"

namespace asnde::cli {

namespace {
struct SearchArgs {
  std::string checkpoint, out, method = "ipopt";
  std::vector<std::string> starts;
  SearchConfig config;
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
  sub->add_option("--out", a->out, "the result JSON (asnde-worst/1) to write")->required();
  sub->add_option("--method", a->method,
                  "ipopt: multi-start Ipopt (default); direct: NLopt DIRECT-L (global, derivative-free); "
                  "mlsl: NLopt MLSL with BOBYQA; NLopt results are polished by Ipopt")
      ->check(CLI::IsMember({"ipopt", "direct", "mlsl"}));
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
  sub->add_option("--time-limit", c.time_limit, "wall-clock limit of the search in seconds (default: none)")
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
  sub->callback([a] {
    refuse_output_over_inputs(a->out, {a->checkpoint});
    SearchConfig cfg = a->config;
    cfg.method = a->method == "direct" ? SearchConfig::Method::kDirect
                 : a->method == "mlsl" ? SearchConfig::Method::kMlsl
                                       : SearchConfig::Method::kIpopt;
    for (const std::string& s : a->starts) cfg.given_starts.push_back(parse_point(s));
    const Model model = load_checkpoint(a->checkpoint);
    const SearchResult res = worst_case_search(model, cfg);
    write_file_atomic(a->out, worst_case_json(model, res).dump(2) + "\n");
    std::cerr << worst_case_summary(model, res) << "  wrote " << a->out << "\n";
  });
}

}  // namespace asnde::cli
