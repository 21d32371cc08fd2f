// Benchmark of the verifier's bounders (not a test: it prints figures).
//
// For a checkpoint: per bounder, the median overestimate of lambda_max(S) over a
// box (proven upper bound minus the largest of 64 sampled values in the box) by
// the box's relative half-width, over 200 random boxes each, and the bounder's
// boxes per second on one thread; then the decided fraction of the region
// against wall time for the branch and bound (best bounder, all threads), on the
// domain box and, with --data, on the data's tube, and how much of the volume
// left undecided lies in boxes that hold sampled points of both signs of r. "affine/fresh-all" folds the
// networks' fresh symbols into remainders at their outputs; "affine/carried" (the
// verifier's default) carries them through the residual as long forms.
//
// usage: bench_verify CKPT [--data CSV] [--cells K] [--dilate D] [--seconds S]
//                     [--overestimate-boxes N] [--orders decide,volume,worst]
//                     [--domain-box no]
// (--overestimate-boxes 0 skips the overestimate table, --domain-box no the
// domain box's run: the data's tube only)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <omp.h>

#include "models/checkpoint.hpp"
#include "sampling/csv.hpp"
#include "verify/affine_bounds.hpp"
#include "verify/region.hpp"
#include "bench/bench_main.hpp"

using namespace asnde;

namespace {

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

// How much of the undecided volume no bound could decide: the leaves that hold
// sampled points with r > 0 and with r <= 0 (64 random points, the centre and
// the udot vertices at the centre's (x, u)). Those can only be decided by
// smaller boxes, so the rest is what tighter bounds could still win; that rest
// is shown by its leaves' largest sampled r (how much margin a bound has there).
void undecided_that_straddles(const Model& model, const VerifyResult& res) {
  const ResidualEvaluator eval(model);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> w(0, 1);
  double undecided = 0, straddles = 0;
  std::vector<double> widths;
  // The rest by sampled max r: (-0.005, 0], (-0.02, -0.005], (-0.05, -0.02], (-0.1, -0.05], below;
  // and all positive (a violation a bound could prove).
  const double edges[] = {-0.005, -0.02, -0.05, -0.1};
  double by_margin[6] = {};
  const Box& dom = res.region.domain;
  const Eigen::Index nu = model.n + model.m;
  for (const LeafBox& l : res.leaves) {
    if (l.verdict != Verdict::kUndecided) continue;
    const double rest = l.volume * (1 - l.cut_certified - l.cut_violated);  // less its cut's parts
    undecided += rest;
    bool pos = false, neg = false;
    double rmax = -std::numeric_limits<double>::infinity();
    Eigen::VectorXd z = 0.5 * (l.lo + l.hi);
    auto look = [&] {
      const double r = eval.summarize(eval.detail(z.data())).r;
      (r > 0 ? pos : neg) = true;
      rmax = std::max(rmax, r);
    };
    look();
    for (int v = 0; v < (1 << model.m) && !(pos && neg); ++v) {
      for (int j = 0; j < model.m; ++j) z[nu + j] = (v >> j) & 1 ? l.hi[nu + j] : l.lo[nu + j];
      look();
    }
    for (int s = 0; s < 64 && !(pos && neg); ++s) {
      for (Eigen::Index k = 0; k < z.size(); ++k) z[k] = l.lo[k] + w(rng) * (l.hi[k] - l.lo[k]);
      look();
    }
    if (pos && neg) straddles += rest;
    else if (pos) by_margin[5] += rest;
    else {
      int b = 0;
      while (b < 4 && rmax <= edges[b]) ++b;
      by_margin[b] += rest;
    }
    double wmax = 0;
    for (Eigen::Index k = 0; k < nu; ++k) wmax = std::max(wmax, (l.hi[k] - l.lo[k]) / (dom.hi[k] - dom.lo[k]));
    widths.push_back(wmax);
  }
  std::sort(widths.begin(), widths.end());
  std::printf("  undecided %.4f%% of the region in %zu boxes (median widest relative (x, u) side %.4g); "
              "%.4f%% in boxes with sampled r of both signs (no bound decides those)\n",
              100 * undecided, widths.size(), widths.empty() ? 0.0 : widths[widths.size() / 2], 100 * straddles);
  std::printf("  the rest by the leaf's sampled max r: (-0.005, 0] %.4f%%, (-0.02, -0.005] %.4f%%, "
              "(-0.05, -0.02] %.4f%%, (-0.1, -0.05] %.4f%%, <= -0.1 %.4f%%; all r > 0 %.4f%%\n",
              100 * by_margin[0], 100 * by_margin[1], 100 * by_margin[2], 100 * by_margin[3], 100 * by_margin[4],
              100 * by_margin[5]);
}

void decided_against_time(const Model& model, const Region& region, double seconds, const char* label,
                          QueueOrder order) {
  std::printf("\n%s (%.4g%% of the domain, %zu cells), queue order %s: decided fraction against time\n", label,
              100 * region.volume_fraction_of_domain, region.cells.size(), queue_order_name(order));
  std::printf("  %8s %10s %12s %12s %12s %12s\n", "time_s", "boxes", "certified", "violated", "undecided", "decided");
  VerifyConfig cfg;
  cfg.max_boxes = static_cast<std::size_t>(1e12);
  cfg.time_limit = seconds;
  cfg.order = order;
  std::vector<double> marks;
  for (double t = 1; t <= seconds + 1e-9; t *= 2) marks.push_back(t);
  if (marks.back() < seconds) marks.push_back(seconds);
  std::size_t next = 0;
  VerifyProgress last;
  cfg.progress = [&](const VerifyProgress& p) {
    last = p;
    while (next < marks.size() && p.elapsed_s >= marks[next]) {
      std::printf("  %8.1f %10zu %11.4f%% %11.4f%% %11.4f%% %11.4f%%\n", p.elapsed_s, p.boxes, 100 * p.certified,
                  100 * p.violated, 100 * p.undecided, 100 * (p.certified + p.violated));
      std::fflush(stdout);
      ++next;
    }
  };
  const VerifyResult res = verify(model, region, cfg);
  std::printf("  %8.1f %10zu %11.4f%% %11.4f%% %11.4f%% %11.4f%%  (%s)\n", res.wall_s, res.boxes,
              100 * res.certified_fraction, 100 * res.violated_fraction, 100 * res.undecided_fraction,
              100 * (res.certified_fraction + res.violated_fraction), res.stop_reason.c_str());
  std::printf("  boxes decided by affine %zu, by interval %zu; proven r <= %.6g on the region\n", res.decided_by_affine,
              res.decided_by_interval, res.r_upper_bound);
  const int threads = std::max(1, omp_get_max_threads());
  std::printf("  %.1f boxes/s per thread (%d threads)\n", static_cast<double>(res.boxes) / res.wall_s / threads,
              threads);
  undecided_that_straddles(model, res);
}

// The median overestimate of lambda_max(S) per bounder on random boxes of three
// relative half-widths, and the bounder's boxes per second on one thread.
void overestimates(const Model& model, const Box& dom, int over_boxes) {
  const ResidualEvaluator eval(model);
  std::printf("\nmedian overestimate of lambda_max(S) (upper bound - sampled max) by relative box half-width,\n"
              "%d random boxes each; boxes/s on one thread\n", over_boxes);
  std::printf("  %-20s %12s %12s %12s %12s\n", "bounder", "3e-2", "3e-3", "3e-4", "boxes/s");
  struct Row { const char* name; Bounder b; FreshSymbols f; bool carry; };
  const Row rows[] = {{"interval", Bounder::kInterval, FreshSymbols::kAll, false},
                      {"affine/no-fresh", Bounder::kAffine, FreshSymbols::kNone, false},
                      {"affine/fresh-values", Bounder::kAffine, FreshSymbols::kValues, false},
                      {"affine/fresh-all", Bounder::kAffine, FreshSymbols::kAll, false},
                      {"affine/carried", Bounder::kAffine, FreshSymbols::kAll, true}};
  for (const Row& row : rows) {
    const Bounder bd = row.b;
    EvalOptions opts;
    opts.bounder.fresh_symbols = row.f;
    opts.bounder.carry_fresh_symbols = row.carry;
    std::printf("  %-20s", row.name);
    double total_boxes = 0, total_time = 0;
    for (double h : {3e-2, 3e-3, 3e-4}) {
      std::mt19937_64 rng(42);
      std::uniform_real_distribution<double> w(0, 1);
      std::vector<double> over;
      for (int b = 0; b < over_boxes; ++b) {
        Eigen::VectorXd lo(dom.size()), hi(dom.size());
        for (Eigen::Index k = 0; k < dom.size(); ++k) {
          const double W = dom.hi[k] - dom.lo[k];
          const double c = dom.lo[k] + h * W + w(rng) * (1 - 2 * h) * W;
          lo[k] = c - h * W;
          hi[k] = c + h * W;
        }
        double smax = -1e300;
        for (int s = 0; s < 64; ++s) {
          Eigen::VectorXd z(dom.size());
          for (Eigen::Index k = 0; k < z.size(); ++k) z[k] = lo[k] + w(rng) * (hi[k] - lo[k]);
          smax = std::max(smax, eval.summarize(eval.detail(z.data())).r);
        }
        const double t0 = now();
        const BoxBounds bb = bound_box(model, lo, hi, bd, opts);
        total_time += now() - t0;
        total_boxes += 1;
        over.push_back(bb.r_upper - smax);
      }
      std::printf(" %12.4g", median(over));
    }
    std::printf(" %12.0f\n", total_time > 0 ? total_boxes / total_time : 0.0);
  }
}

}  // namespace

int run_bench(int argc, char** argv) {
  if (argc < 2 || argv[1][0] == '-') {
    std::fprintf(stderr,
                 "usage: bench_verify CKPT [--data CSV] [--cells K] [--dilate D] [--seconds S] "
                 "[--overestimate-boxes N] [--orders decide,volume,worst] [--domain-box no]\n");
    return 2;
  }
  std::string data;
  double seconds = 120;
  int cells = 16, dilate = 1, over_boxes = 200;
  bool box = true;
  std::vector<QueueOrder> orders = {QueueOrder::kVolume};
  for (int a = 2; a + 1 < argc; a += 2) {
    if (!std::strcmp(argv[a], "--data")) data = argv[a + 1];
    if (!std::strcmp(argv[a], "--seconds")) seconds = std::atof(argv[a + 1]);
    if (!std::strcmp(argv[a], "--cells")) cells = std::atoi(argv[a + 1]);
    if (!std::strcmp(argv[a], "--dilate")) dilate = std::atoi(argv[a + 1]);
    if (!std::strcmp(argv[a], "--overestimate-boxes")) over_boxes = std::atoi(argv[a + 1]);
    if (!std::strcmp(argv[a], "--domain-box")) box = std::strcmp(argv[a + 1], "no") != 0;
    if (!std::strcmp(argv[a], "--orders")) {
      orders.clear();
      for (const char* o : {"decide", "volume", "worst"})
        if (std::strstr(argv[a + 1], o)) orders.push_back(*parse_queue_order(o));
    }
  }
  const Model model = load_checkpoint(argv[1]);
  const Box dom = model.domain.joint();
  std::printf("asnde-audit %s verifier benchmark: %s\n", ASNDE_VERSION, model.name.c_str());
  if (over_boxes > 0) overestimates(model, dom, over_boxes);
  if (box)
    for (QueueOrder o : orders) decided_against_time(model, box_region(model), seconds, "domain box", o);
  if (!data.empty()) {
    TubeStats st;
    Region tube = tube_region(model, read_points_csv(data, model.n, model.m), cells, dilate, &st);
    tube.data_file = data;
    const std::string label =
        "data tube (" + std::to_string(cells) + " cells per axis, dilated by " + std::to_string(dilate) + ")";
    for (QueueOrder o : orders) decided_against_time(model, tube, seconds, label.c_str(), o);
  }
  return 0;
}
