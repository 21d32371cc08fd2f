// Benchmark of the worst-case search (not a test: it prints figures).
//
// For each checkpoint: the r_max found against wall time and evaluations, for
// the default portfolio (and what each of its methods found inside it), each
// method alone (Ipopt multi-start, NLopt DIRECT-L and MLSL, polished by Ipopt),
// and plain dense sampling (scrambled Sobol) given the portfolio's wall time.
// With --prove S: the proven bracket of max r (max_bound.hpp) to 1e-2 and 1e-3
// relative, S seconds at most each. With --prove-boxes N: the bracket after N
// boxes (no time limit, so the same on any machine) with look-ahead and with
// halving, and the wall time of each.
//
// usage: bench_search [--prove SECONDS] [--prove-boxes N] CKPT...
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "models/checkpoint.hpp"
#include "sampling/point_set.hpp"
#include "sampling/sampler.hpp"
#include "verify/max_bound.hpp"
#include "verify/worst_case.hpp"
#include "bench/bench_main.hpp"

using namespace asnde;

namespace {

void row(const char* what, double r, double wall, double evals) {
  std::printf("  %-34s %22.15g %10.3f %14.0f\n", what, r, wall, evals);
}

double evals_of(const SearchResult& res) {
  double e = static_cast<double>(res.config.seed_points);
  for (const StartResult& s : res.starts) e += static_cast<double>(s.f_evals + s.g_evals);
  return e;
}

}  // namespace

int run_bench(int argc, char** argv) {
  double prove_s = 0;
  std::size_t prove_boxes = 0;
  std::vector<std::string> files;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--prove" && a + 1 < argc) prove_s = std::stod(argv[++a]);
    else if (arg == "--prove-boxes" && a + 1 < argc) prove_boxes = std::stoul(argv[++a]);
    else files.push_back(arg);
  }
  if (files.empty()) {
    std::fprintf(stderr, "usage: bench_search [--prove SECONDS] [--prove-boxes N] CKPT...\n");
    return 2;
  }
  std::printf("asnde-audit %s worst-case search benchmark (2 workers / threads)\n", ASNDE_VERSION);
  for (const std::string& file : files) {
    const Model model = load_checkpoint(file);
    std::printf("\n%s: n = %d, m = %d\n", model.name.c_str(), model.n, model.m);
    std::printf("  %-34s %22s %10s %14s\n", "method", "r_max", "wall s", "evaluations");
    SearchConfig c;
    c.threads = 2;
    const SearchResult pf = worst_case_search(model, c);
    row("portfolio (default)", pf.r_max, pf.wall_s, evals_of(pf));
    for (const MethodResult& mr : pf.methods) {
      const std::string label = "  of which " + mr.method;
      row(label.c_str(), mr.r_max, mr.wall_s, static_cast<double>(mr.evals));
    }
    for (auto m : {SearchConfig::Method::kIpopt, SearchConfig::Method::kDirect, SearchConfig::Method::kMlsl}) {
      SearchConfig g = c;
      g.method = m;
      const SearchResult r = worst_case_search(model, g);
      const std::string label = std::string(SearchConfig::method_name(m)) + " alone";
      row(label.c_str(), r.r_max, r.wall_s, evals_of(r));
    }
    // Dense sampling with the portfolio's wall time.
    const ResidualEvaluator eval(model);
    std::size_t count = 1u << 14;
    double wall = 0, rmax = 0;
    for (;;) {
      const SobolPoints pts(model.domain.joint(), count, true, 1);
      SampleOptions opt;
      opt.threads = 2;
      const auto t0 = std::chrono::steady_clock::now();
      const RegionStats st = sample_region(eval, pts, "interior", 1, opt);
      wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      rmax = st.r_max;
      if (wall >= pf.wall_s || count >= (std::size_t(1) << 31)) break;
      count = static_cast<std::size_t>(static_cast<double>(count) * std::max(1.5, 1.05 * pf.wall_s / wall));
    }
    row("dense sobol at equal time", rmax, wall, static_cast<double>(count));
    if (prove_s > 0) {
      // The proven bracket from the portfolio's point, to 1e-3 and 1e-2 relative.
      for (double tol : {1e-2, 1e-3}) {
        MaxBoundConfig pc;
        pc.threads = 2;
        pc.rel_tol = tol;
        pc.time_limit = prove_s;
        const MaxBoundResult p = prove_max_r(model, pf.box, pf.argmax, pc);
        std::printf("  prove to %-6g  [%.12g, %.12g]  gap %.3g  %zu boxes  %.2f s  (%s)\n", tol,
                    p.r_max_lower_bound, p.r_max_upper_bound, p.relative_gap(), p.boxes, p.wall_s,
                    p.stop_reason.c_str());
      }
    }
    if (prove_boxes > 0) {
      // The bracket at a box budget, with and without look-ahead.
      for (bool look_ahead : {true, false}) {
        MaxBoundConfig pc;
        pc.threads = 2;
        pc.rel_tol = 0;
        pc.time_limit = 0;
        pc.max_boxes = prove_boxes;
        pc.look_ahead = look_ahead;
        const MaxBoundResult p = prove_max_r(model, pf.box, pf.argmax, pc);
        std::printf("  prove, %-10s [%.12g, %.12g]  %zu boxes  %.2f s\n", look_ahead ? "look-ahead" : "halving",
                    p.r_max_lower_bound, p.r_max_upper_bound, p.boxes, p.wall_s);
      }
    }
  }
  return 0;
}
