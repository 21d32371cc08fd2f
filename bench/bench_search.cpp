// Benchmark of the worst-case search (not a test: it prints figures).
//
// For each checkpoint: the r_max found against wall time and evaluations, for
// Ipopt multi-start, NLopt DIRECT-L and MLSL (each polished by Ipopt), and plain
// dense sampling (scrambled Sobol) given the same wall time as Ipopt.
//
// usage: bench_search CKPT...
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "models/checkpoint.hpp"
#include "sampling/point_set.hpp"
#include "sampling/sampler.hpp"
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
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_search CKPT...\n");
    return 2;
  }
  std::printf("asnde-audit %s worst-case search benchmark (2 workers / threads)\n", ASNDE_VERSION);
  for (int a = 1; a < argc; ++a) {
    const Model model = load_checkpoint(argv[a]);
    std::printf("\n%s: n = %d, m = %d\n", model.name.c_str(), model.n, model.m);
    std::printf("  %-34s %22s %10s %14s\n", "method", "r_max", "wall s", "evaluations");
    SearchConfig c;
    c.threads = 2;
    const SearchResult ip = worst_case_search(model, c);
    row("ipopt multi-start (12 + 4 starts)", ip.r_max, ip.wall_s, evals_of(ip));
    for (long budget : {2000L, 20000L}) {
      for (auto m : {SearchConfig::Method::kDirect, SearchConfig::Method::kMlsl}) {
        SearchConfig g = c;
        g.method = m;
        g.nlopt_max_evals = budget;
        const SearchResult r = worst_case_search(model, g);
        const std::string label = std::string("nlopt ") + SearchConfig::method_name(m) + " " +
                                  std::to_string(budget) + " + polish";
        row(label.c_str(), r.r_max, r.wall_s, evals_of(r));
      }
    }
    // Dense sampling with Ipopt's wall time.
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
      if (wall >= ip.wall_s || count >= (std::size_t(1) << 31)) break;
      count = static_cast<std::size_t>(static_cast<double>(count) * std::max(1.5, 1.05 * ip.wall_s / wall));
    }
    row("dense sobol at equal time", rmax, wall, static_cast<double>(count));
  }
  return 0;
}
