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
//                     [--domain-box no] [--exact-levels K] [--exact-samples N]
// (--overestimate-boxes 0 skips the overestimate table, --domain-box no the
// domain box's run: the data's tube only; --seconds 0 the timed runs;
// --exact-levels K also shows what an exact bound would need, up to K levels)
#include <algorithm>
#include <chrono>
#include <cstdint>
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

// The signs of r sampled in the box [lo, hi]: at its centre, the udot vertices
// at the centre's (x, u), then 64 random points, stopping once both signs are
// seen (rmax: the largest sampled r, of all 66 + 2^m points where one sign is).
struct SampledSigns {
  bool pos = false, neg = false;
  double rmax = -std::numeric_limits<double>::infinity();
  bool both() const { return pos && neg; }
};
SampledSigns sample_signs(const Model& model, const ResidualEvaluator& eval, const Eigen::VectorXd& lo,
                          const Eigen::VectorXd& hi, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> w(0, 1);
  const Eigen::Index nu = model.n + model.m;
  SampledSigns s;
  Eigen::VectorXd z = 0.5 * (lo + hi);
  auto look = [&] {
    const double r = eval.summarize(eval.detail(z.data())).r;
    (r > 0 ? s.pos : s.neg) = true;
    s.rmax = std::max(s.rmax, r);
  };
  look();
  for (int v = 0; v < (1 << model.m) && !s.both(); ++v) {
    for (int j = 0; j < model.m; ++j) z[nu + j] = (v >> j) & 1 ? hi[nu + j] : lo[nu + j];
    look();
  }
  for (int q = 0; q < 64 && !s.both(); ++q) {
    for (Eigen::Index k = 0; k < z.size(); ++k) z[k] = lo[k] + w(rng) * (hi[k] - lo[k]);
    look();
  }
  return s;
}

// How much of the undecided volume no bound could decide: the leaves that hold
// sampled points with r > 0 and with r <= 0 (64 random points, the centre and
// the udot vertices at the centre's (x, u)). Those can only be decided by
// smaller boxes, so the rest is what tighter bounds could still win; that rest
// is shown by its leaves' largest sampled r (how much margin a bound has there).
void undecided_that_straddles(const Model& model, const VerifyResult& res) {
  const ResidualEvaluator eval(model);
  std::mt19937_64 rng(3);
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
    const SampledSigns sg = sample_signs(model, eval, l.lo, l.hi, rng);
    if (sg.both()) straddles += rest;
    else if (sg.pos) by_margin[5] += rest;
    else {
      int b = 0;
      while (b < 4 && sg.rmax <= edges[b]) ++b;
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

// What an exact bound would need: the region's cells halved along every axis k
// times (boxes 2^-k of a cell per side), and the share of those boxes that hold
// sampled points with r > 0 and with r <= 0 (`samples` random boxes, each at its
// centre, the udot vertices at its centre's (x, u) and 64 random points). No
// bound decides such a box; an exact one decides every other. Refining the
// straddling boxes only, level by level, reaches level k after bounding
// sum_{j <= k} s_{j-1} C 2^(d j) boxes (C cells, d split axes, s_{-1} = 1): the
// least an exact bound needs with this splitting and no cuts (one that halves
// only some axes, or decides part of a box by a cut, may need far fewer; see
// exact_bound_greedy). Sampled: a box whose sign change no sample finds counts
// as decidable, so the shares are low estimates.
void exact_bound_needs(const Model& model, const Region& region, int levels, int samples) {
  const ResidualEvaluator eval(model);
  const Eigen::Index dim = region.domain.size();
  int d = 0;
  for (Eigen::Index k = 0; k < dim; ++k) d += region.cells.front().hi[k] > region.cells.front().lo[k];
  std::vector<double> cum;  // cells by volume
  double total = 0;
  for (const Box& c : region.cells) {
    double v = 1;
    for (Eigen::Index k = 0; k < dim; ++k)
      if (c.hi[k] > c.lo[k]) v *= c.hi[k] - c.lo[k];
    cum.push_back(total += v);
  }
  const double C = static_cast<double>(region.cells.size());
  std::printf("  what an exact bound needs (%d random boxes per level, %d split axes, %zu cells):\n", samples, d,
              region.cells.size());
  std::printf("  %6s %14s %12s %16s\n", "level", "side (cells)", "straddling", "boxes to here");
  double prev = 1, boxes = 0;
  for (int lev = 0; lev <= levels; ++lev) {
    const double parts = std::ldexp(1.0, lev);
    std::vector<char> both(static_cast<std::size_t>(samples), 0);
#pragma omp parallel for schedule(dynamic, 16)
    for (int t = 0; t < samples; ++t) {
      std::mt19937_64 rng(1000003ull * static_cast<unsigned long long>(lev) + static_cast<unsigned long long>(t));
      std::uniform_real_distribution<double> w(0, 1);
      const double pick = w(rng) * total;
      const std::size_t ci = std::min<std::size_t>(
          static_cast<std::size_t>(std::lower_bound(cum.begin(), cum.end(), pick) - cum.begin()), cum.size() - 1);
      const Box& cell = region.cells[ci];
      Eigen::VectorXd lo = cell.lo, hi = cell.hi;
      for (Eigen::Index k = 0; k < dim; ++k) {
        if (!(hi[k] > lo[k])) continue;
        const double j = std::floor(w(rng) * parts), h = (cell.hi[k] - cell.lo[k]) / parts;
        lo[k] = cell.lo[k] + j * h;
        hi[k] = lo[k] + h;
      }
      both[static_cast<std::size_t>(t)] = sample_signs(model, eval, lo, hi, rng).both();
    }
    double s = 0;
    for (char b : both) s += b;
    s /= samples;
    boxes += prev * C * std::ldexp(1.0, d * lev);
    std::printf("  %6d %14.4g %11.4f%% %16.4g\n", lev, 1 / parts, 100 * s, boxes);
    std::fflush(stdout);
    prev = s;
    if (s == 0) break;
  }
}

// The same question with the splitter an exact bound would want: a box of
// `cell` whose sampled r has both signs is halved along the axis that leaves
// the least undecided volume in its halves (judged by the box's own 32
// samples, split between the halves; ties: the widest relative side), each
// half topped up to 32 samples; the box with the most undecided volume first,
// until the undecided volume is at most `target` of the cell or `budget` boxes
// were bounded. A box without a sign change is decided whole. With `cuts`, a
// straddling box is decided in part, as by an ideal affine bound's cut: r's
// least-squares plane over the samples, widened by the samples' largest
// distance from it, decides where it stays on one side of 0 (the share from
// 256 points of the plane, drawn by a generator seeded from the fit; no model
// evaluations). Returns the boxes bounded (1
// for the cell itself, 2 per split) and the undecided share left.
struct GreedyResult {
  double boxes = 0, undecided = 0;
  bool reached = false;
};
GreedyResult greedy_exact_splits(const Model& model, const ResidualEvaluator& eval, const Box& cell,
                                 const Box& domain, double target, double budget, bool cuts, std::uint64_t seed) {
  const Eigen::Index dim = cell.size(), nu = model.n + model.m;
  constexpr std::size_t kPoints = 32;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> w(0, 1);
  struct Sample {
    Eigen::VectorXd z;
    double r;
  };
  struct Node {
    Eigen::VectorXd lo, hi;
    double share, undecided;  // of the cell's volume; the undecided part of this box's own
    std::vector<Sample> pts;
  };
  auto r_at = [&](const Eigen::VectorXd& z) { return eval.summarize(eval.detail(z.data())).r; };
  std::vector<Eigen::Index> axes;
  for (Eigen::Index k = 0; k < dim; ++k)
    if (cell.hi[k] > cell.lo[k]) axes.push_back(k);
  const Eigen::Index d = static_cast<Eigen::Index>(axes.size());
  // The share of a box (lo, hi) that its samples leave undecided.
  auto undecided_of = [&](const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, const std::vector<const Sample*>& pts) {
    bool p = false, n = false;
    for (const Sample* q : pts) (q->r > 0 ? p : n) = true;
    if (!(p && n)) return 0.0;
    if (!cuts || static_cast<Eigen::Index>(pts.size()) < d + 2) return 1.0;
    Eigen::MatrixXd X(static_cast<Eigen::Index>(pts.size()), d + 1);
    Eigen::VectorXd y(X.rows());
    for (Eigen::Index i = 0; i < X.rows(); ++i) {
      const Sample& q = *pts[static_cast<std::size_t>(i)];
      X(i, 0) = 1;
      for (Eigen::Index j = 0; j < d; ++j) {
        const Eigen::Index k = axes[static_cast<std::size_t>(j)];
        X(i, j + 1) = (2 * q.z[k] - lo[k] - hi[k]) / (hi[k] - lo[k]);
      }
      y[i] = q.r;
    }
    const Eigen::VectorXd c = X.colPivHouseholderQr().solve(y);
    const double dev = (X * c - y).cwiseAbs().maxCoeff();
    std::mt19937_64 g(static_cast<std::uint64_t>(pts.size()) * 977 + static_cast<std::uint64_t>(std::fabs(c[0]) * 1e6));
    std::uniform_real_distribution<double> t(-1, 1);
    int open = 0;
    for (int s = 0; s < 256; ++s) {
      double v = c[0];
      for (Eigen::Index j = 0; j < d; ++j) v += c[j + 1] * t(g);
      open += std::fabs(v) <= dev;
    }
    return open / 256.0;
  };
  auto all = [](const std::vector<Sample>& v) {
    std::vector<const Sample*> p;
    for (const Sample& q : v) p.push_back(&q);
    return p;
  };
  // Tops a box up to kPoints samples (the centre and the udot vertices at its
  // (x, u) first, for a box that has none).
  auto fill = [&](Node& b) {
    if (b.pts.empty()) {
      Eigen::VectorXd z = 0.5 * (b.lo + b.hi);
      b.pts.push_back({z, r_at(z)});
      for (int v = 0; v < (1 << model.m); ++v) {
        for (int j = 0; j < model.m; ++j) z[nu + j] = (v >> j) & 1 ? b.hi[nu + j] : b.lo[nu + j];
        b.pts.push_back({z, r_at(z)});
      }
    }
    while (b.pts.size() < kPoints) {
      Eigen::VectorXd z(dim);
      for (Eigen::Index k = 0; k < dim; ++k) z[k] = b.lo[k] + w(rng) * (b.hi[k] - b.lo[k]);
      b.pts.push_back({z, r_at(z)});
    }
    b.undecided = undecided_of(b.lo, b.hi, all(b.pts));
  };
  auto less = [](const Node& a, const Node& b) { return a.share * a.undecided < b.share * b.undecided; };
  GreedyResult res;
  std::vector<Node> heap;
  Node root{cell.lo, cell.hi, 1.0, 0.0, {}};
  res.boxes = 1;
  fill(root);
  res.undecided = root.undecided;
  if (root.undecided > 0) heap.push_back(std::move(root));
  while (!heap.empty() && res.undecided > target && res.boxes + 2 <= budget) {
    std::pop_heap(heap.begin(), heap.end(), less);
    Node b = std::move(heap.back());
    heap.pop_back();
    int best = -1;
    double least = std::numeric_limits<double>::infinity(), widest = 0;
    for (Eigen::Index k : axes) {
      const double mid = 0.5 * (b.lo[k] + b.hi[k]);
      double left = 0;
      for (int side = 0; side < 2; ++side) {
        Eigen::VectorXd lo = b.lo, hi = b.hi;
        (side == 0 ? hi : lo)[k] = mid;
        std::vector<const Sample*> in;
        for (const Sample& q : b.pts)
          if ((q.z[k] < mid) == (side == 0)) in.push_back(&q);
        left += undecided_of(lo, hi, in);
      }
      const double rel = (b.hi[k] - b.lo[k]) / (domain.hi[k] - domain.lo[k]);
      if (left < least || (left == least && rel > widest)) best = static_cast<int>(k), least = left, widest = rel;
    }
    const double mid = 0.5 * (b.lo[best] + b.hi[best]);
    res.undecided -= b.share * b.undecided;
    for (int side = 0; side < 2; ++side) {
      Node h{b.lo, b.hi, 0.5 * b.share, 0.0, {}};
      (side == 0 ? h.hi : h.lo)[best] = mid;
      for (const Sample& q : b.pts)
        if ((q.z[best] < mid) == (side == 0)) h.pts.push_back(q);
      res.boxes += 1;
      fill(h);
      if (h.undecided > 0) {
        res.undecided += h.share * h.undecided;
        heap.push_back(std::move(h));
        std::push_heap(heap.begin(), heap.end(), less);
      }
    }
  }
  res.reached = res.undecided <= target;
  return res;
}

// Runs greedy_exact_splits on up to `cells` straddling cells of the region (in a
// fixed order, spread over the region), with the per-cell target that would
// leave `undecided` of the region straddling if the straddling cells are the
// share s0 of its volume (one cell: the target itself).
void exact_bound_greedy(const Model& model, const Region& region, double undecided, int cells, double budget) {
  const ResidualEvaluator eval(model);
  std::vector<std::size_t> order(region.cells.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), std::mt19937_64(11));
  // The straddling cells among the first ones in that order (their share s0).
  std::vector<std::size_t> straddling;
  std::size_t looked = 0;
  for (std::size_t i : order) {
    if (static_cast<int>(straddling.size()) >= cells) break;
    ++looked;
    const Box& c = region.cells[i];
    std::mt19937_64 rng(i);
    if (sample_signs(model, eval, c.lo, c.hi, rng).both()) straddling.push_back(i);
  }
  const double s0 = static_cast<double>(straddling.size()) / static_cast<double>(looked);
  const double target = region.cells.size() == 1 ? undecided : std::min(1.0, undecided / std::max(s0, 1e-300));
  std::printf("  with the best single-axis split (%zu of %zu cells looked at straddle; each brought to %.4g%% "
              "undecided, at most %.4g boxes):\n",
              straddling.size(), looked, 100 * target, budget);
  for (bool cuts : {false, true}) {
    std::vector<GreedyResult> out(straddling.size());
#pragma omp parallel for schedule(dynamic, 1)
    for (long i = 0; i < static_cast<long>(straddling.size()); ++i) {
      const std::size_t k = static_cast<std::size_t>(i);
      out[k] = greedy_exact_splits(model, eval, region.cells[straddling[k]], region.domain, target, budget, cuts,
                                   7 + static_cast<std::uint64_t>(i));
    }
    double sum = 0, mx = 0, left = 0;
    int reached = 0;
    for (const GreedyResult& g : out) {
      sum += g.boxes;
      mx = std::max(mx, g.boxes);
      left += g.undecided;
      reached += g.reached;
    }
    const double mean = out.empty() ? 0 : sum / static_cast<double>(out.size());
    const double C = static_cast<double>(region.cells.size());
    std::printf("  %s: boxes per straddling cell mean %.4g, max %.4g; %d of %zu reached the target (mean "
                "undecided share left %.4g%%); the region: about %.4g boxes%s\n",
                cuts ? "with ideal cuts" : "boxes only", mean, mx, reached, out.size(),
                out.empty() ? 0.0 : 100 * left / static_cast<double>(out.size()), C + s0 * C * (mean - 1),
                reached == static_cast<int>(out.size()) ? "" : " or more (some cells did not reach the target)");
  }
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
                 "[--overestimate-boxes N] [--orders decide,volume,worst] [--domain-box no] [--exact-levels K] "
                 "[--exact-samples N]\n");
    return 2;
  }
  std::string data;
  double seconds = 120;
  int cells = 16, dilate = 1, over_boxes = 200;
  bool box = true;
  int exact_levels = -1, exact_samples = 4000, greedy_cells = 0;
  double greedy_undecided = 0.01, greedy_budget = 2e5;
  std::vector<QueueOrder> orders = {QueueOrder::kVolume};
  for (int a = 2; a + 1 < argc; a += 2) {
    if (!std::strcmp(argv[a], "--data")) data = argv[a + 1];
    if (!std::strcmp(argv[a], "--seconds")) seconds = std::atof(argv[a + 1]);
    if (!std::strcmp(argv[a], "--cells")) cells = std::atoi(argv[a + 1]);
    if (!std::strcmp(argv[a], "--dilate")) dilate = std::atoi(argv[a + 1]);
    if (!std::strcmp(argv[a], "--overestimate-boxes")) over_boxes = std::atoi(argv[a + 1]);
    if (!std::strcmp(argv[a], "--domain-box")) box = std::strcmp(argv[a + 1], "no") != 0;
    if (!std::strcmp(argv[a], "--exact-levels")) exact_levels = std::atoi(argv[a + 1]);
    if (!std::strcmp(argv[a], "--exact-samples")) exact_samples = std::atoi(argv[a + 1]);
    if (!std::strcmp(argv[a], "--greedy-cells")) greedy_cells = std::atoi(argv[a + 1]);
    if (!std::strcmp(argv[a], "--greedy-undecided")) greedy_undecided = std::atof(argv[a + 1]);
    if (!std::strcmp(argv[a], "--greedy-budget")) greedy_budget = std::atof(argv[a + 1]);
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
  auto study = [&](const Region& region, const char* label) {
    if (exact_levels >= 0) {
      std::printf("\n%s (%.4g%% of the domain)\n", label, 100 * region.volume_fraction_of_domain);
      exact_bound_needs(model, region, exact_levels, exact_samples);
    }
    if (greedy_cells > 0) {
      if (exact_levels < 0) std::printf("\n%s (%.4g%% of the domain)\n", label, 100 * region.volume_fraction_of_domain);
      exact_bound_greedy(model, region, greedy_undecided, greedy_cells, greedy_budget);
    }
    if (seconds > 0)
      for (QueueOrder o : orders) decided_against_time(model, region, seconds, label, o);
  };
  if (box) study(box_region(model), "domain box");
  if (!data.empty()) {
    TubeStats st;
    Region tube = tube_region(model, read_points_csv(data, model.n, model.m), cells, dilate, &st);
    tube.data_file = data;
    const std::string label =
        "data tube (" + std::to_string(cells) + " cells per axis, dilated by " + std::to_string(dilate) + ")";
    study(tube, label.c_str());
  }
  return 0;
}
