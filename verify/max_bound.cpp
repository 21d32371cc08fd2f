#include "verify/max_bound.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <vector>

#include "models/error.hpp"
#include "verify/branch_and_bound.hpp"
#include "verify/residual_bounds.hpp"

namespace asnde {

double MaxBoundResult::relative_gap() const {
  const double gap = r_max_upper_bound - r_max;
  if (!(gap > 0)) return 0;
  return r_max != 0 ? gap / std::fabs(r_max) : std::numeric_limits<double>::infinity();
}

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kInf = std::numeric_limits<double>::infinity();

struct Node {
  Eigen::VectorXd lo, hi;
  double upper;           // proven over the box
  Eigen::VectorXd score;  // the bounder's split score per coordinate
  std::size_t id;         // creation order: ties, and determinism
};
struct ByUpper {
  bool operator()(const Node& a, const Node& b) const {
    if (a.upper != b.upper) return a.upper < b.upper;  // largest upper bound first
    return a.id > b.id;                                // then the oldest
  }
};

// The best point value over the centre of [lo, hi] with udot at each vertex of
// its udot range (m <= 6; the centre's udot otherwise).
struct PointValue {
  double r = -kInf;
  Eigen::VectorXd z;
};
PointValue centre_value(const ResidualEvaluator& eval, int n, int m, const Eigen::VectorXd& lo,
                        const Eigen::VectorXd& hi) {
  PointValue best;
  Eigen::VectorXd z = 0.5 * (lo + hi);
  const unsigned vertices = m > 0 && m <= 6 ? 1u << m : 1u;
  for (unsigned mask = 0; mask < vertices; ++mask) {
    if (m > 0 && m <= 6)
      for (int j = 0; j < m; ++j) z[n + m + j] = (mask >> j) & 1u ? hi[n + m + j] : lo[n + m + j];
    const double r = lambda_max_sym(eval.detail(z.data()).S);
    if (std::isfinite(r) && r > best.r) best.r = r, best.z = z;
  }
  return best;
}

// The coordinate to halve: the largest split score among those still wider than
// min_width (relative to the searched box); without scores, the widest. -1: none.
int split_axis(const Node& b, const Box& box, double min_width) {
  int best = -1;
  double top = -1;
  for (Eigen::Index k = 0; k < b.lo.size(); ++k) {
    const double W = box.hi[k] - box.lo[k];
    if (!(W > 0)) continue;
    const double w = (b.hi[k] - b.lo[k]) / W;
    if (!(w > min_width)) continue;
    const double s = b.score.size() == b.lo.size() && b.score.maxCoeff() > 0 ? b.score[k] : w;
    if (s > top) top = s, best = static_cast<int>(k);
  }
  return best;
}

}  // namespace

MaxBoundResult prove_max_r(const Model& model, const Box& box, const Eigen::VectorXd& start,
                           const MaxBoundConfig& cfg) {
  const auto t0 = Clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  if (!(cfg.rel_tol >= 0) || !(cfg.abs_tol >= 0))
    throw InputError("--rel-tol", "", "expected tolerances >= 0");
  if (!(cfg.min_width > 0)) throw InputError("--min-width", "", "expected a width > 0");
  if (box.size() != model.point_dim() || start.size() != model.point_dim())
    throw InternalError("prove_max_r: a box or start point of the wrong dimension");

  MaxBoundResult res;
  res.config = cfg;
  res.box = box;
  res.threads = cfg.threads > 0 ? cfg.threads : omp_get_max_threads();
  const int n = model.n, m = model.m;
  const ResidualEvaluator eval(model, cfg.options);

  res.argmax = start.cwiseMax(box.lo).cwiseMin(box.hi);
  res.r_max = lambda_max_sym(eval.detail(res.argmax.data()).S);
  if (!std::isfinite(res.r_max)) res.r_max = -kInf;

  // A binary heap in a vector (std::push_heap / pop_heap), so that the boxes left
  // at the end can be counted.
  struct Heap {
    std::vector<Node> v;
    bool empty() const { return v.empty(); }
    std::size_t size() const { return v.size(); }
    const Node& top() const { return v.front(); }
    void push(Node x) {
      v.push_back(std::move(x));
      std::push_heap(v.begin(), v.end(), ByUpper{});
    }
    void pop() {
      std::pop_heap(v.begin(), v.end(), ByUpper{});
      v.pop_back();
    }
  } queue;
  std::size_t next_id = 0;
  double upper_dropped = -kInf;  // the largest upper bound among the boxes dropped or left unsplittable
  {
    Node root{box.lo, box.hi, kInf, {}, next_id++};
    root.upper = bound_box(model, box.lo, box.hi, cfg.bounder, cfg.options, nullptr, &root.score).r_upper;
    ++res.boxes;
    res.initial_upper_bound = root.upper;
    const PointValue p = centre_value(eval, n, m, box.lo, box.hi);
    if (p.r > res.r_max) res.r_max = p.r, res.argmax = p.z;
    if (std::isnan(root.upper)) root.upper = kInf;
    queue.push(std::move(root));
  }

  auto upper_now = [&] { return std::max(upper_dropped, queue.empty() ? -kInf : queue.top().upper); };
  auto converged = [&] {
    const double U = upper_now();
    return U - res.r_max <= std::max(cfg.rel_tol * std::fabs(res.r_max), cfg.abs_tol);
  };
  auto report = [&] {
    if (cfg.progress) cfg.progress({res.boxes, queue.size(), res.r_max, upper_now(), elapsed()});
  };

  struct Child {
    Node node;
    PointValue point;
  };
  std::vector<Node> round;
  std::vector<Child> kids;
  res.stop_reason = "tolerance";
  for (;;) {
    // Boxes that can no longer hold a larger value leave the queue.
    while (!queue.empty() && queue.top().upper <= res.r_max) {
      upper_dropped = std::max(upper_dropped, queue.top().upper);
      queue.pop();
      ++res.pruned;
    }
    if (converged()) break;
    if (queue.empty()) {
      res.stop_reason = "min_width";
      break;
    }
    if (res.boxes >= cfg.max_boxes) {
      res.stop_reason = "max_boxes";
      break;
    }
    if (cfg.time_limit > 0 && elapsed() >= cfg.time_limit) {
      res.stop_reason = "time_limit";
      break;
    }
    if (queue.size() >= cfg.max_open) {
      res.stop_reason = "max_open";
      break;
    }
    round.clear();
    while (!queue.empty() && round.size() < std::max<std::size_t>(1, cfg.batch) && queue.top().upper > res.r_max) {
      round.push_back(queue.top());
      queue.pop();
    }
    kids.assign(2 * round.size(), Child{});
    for (std::size_t i = 0; i < round.size(); ++i) {
      const Node& b = round[i];
      const int axis = split_axis(b, box, cfg.min_width);
      for (int h = 0; h < 2; ++h) {
        Node& k = kids[2 * i + static_cast<std::size_t>(h)].node;
        k.lo = b.lo;
        k.hi = b.hi;
        k.upper = b.upper;
        k.id = next_id++;
        if (axis >= 0) {
          const double mid = 0.5 * (b.lo[axis] + b.hi[axis]);
          (h == 0 ? k.hi : k.lo)[axis] = mid;
        }
      }
      if (axis < 0) kids[2 * i + 1].node.upper = -kInf;  // one copy of an unsplittable box is enough
    }
    const long count = static_cast<long>(kids.size());
#pragma omp parallel for schedule(dynamic, 1) num_threads(res.threads)
    for (long i = 0; i < count; ++i) {
      Child& c = kids[static_cast<std::size_t>(i)];
      if (c.node.upper == -kInf) continue;
      const BoxBounds bb =
          bound_box(model, c.node.lo, c.node.hi, cfg.bounder, cfg.options, nullptr, &c.node.score);
      // The parent's bound holds on its halves too.
      if (bb.r_upper < c.node.upper) c.node.upper = bb.r_upper;
      c.point = centre_value(eval, n, m, c.node.lo, c.node.hi);
    }
    for (std::size_t i = 0; i < kids.size(); ++i) {
      Child& c = kids[i];
      if (c.node.upper == -kInf) continue;
      ++res.boxes;
      if (c.point.r > res.r_max) res.r_max = c.point.r, res.argmax = c.point.z;
      const bool unsplittable = split_axis(c.node, box, cfg.min_width) < 0;
      if (unsplittable) upper_dropped = std::max(upper_dropped, c.node.upper);
      else queue.push(std::move(c.node));
    }
    report();
  }
  res.r_max_upper_bound = upper_now();
  // Boxes left whose bound the best point has reached are dropped too.
  for (const Node& b : queue.v) (b.upper <= res.r_max ? res.pruned : res.open) += 1;
  // The best point, proven: an interval evaluation at it as a degenerate box.
  const ResidualEnclosure e = enclose_residual(model, res.argmax, res.argmax, cfg.options);
  res.r_max_lower_bound = e.r_lower;
  res.r_max = lambda_max_sym(eval.detail(res.argmax.data()).S);
  // The upper bound holds over the whole box, hence at the best point too.
  if (res.r_max_upper_bound < res.r_max_lower_bound)
    throw InternalError("prove_max_r: the proven upper bound lies below a proven point value");
  res.wall_s = elapsed();
  report();
  return res;
}

}  // namespace asnde
