#include "verify/max_bound.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <vector>

#include "models/error.hpp"
#include "verify/affine_bounds.hpp"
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
  int levels = 1;         // how many times it is halved when split (look_ahead_levels)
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
int split_axis(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, const Eigen::VectorXd& score, const Box& box,
               double min_width) {
  int best = -1;
  double top = -1;
  const bool scored = score.size() == lo.size() && score.maxCoeff() > 0;
  for (Eigen::Index k = 0; k < lo.size(); ++k) {
    const double W = box.hi[k] - box.lo[k];
    if (!(W > 0)) continue;
    const double w = (hi[k] - lo[k]) / W;
    if (!(w > min_width)) continue;
    const double s = scored ? score[k] : w;
    if (s > top) top = s, best = static_cast<int>(k);
  }
  return best;
}
int split_axis(const Node& b, const Box& box, double min_width) { return split_axis(b.lo, b.hi, b.score, box, min_width); }

// How many halvings a box gets when it is split. Over a box much wider than
// the networks' own scale the bounds saturate: a half's proven bound is no
// better than its box's (on the trained cart-pole's domain it stays near 4e4
// from the whole box down to an eighth of it per axis, then falls a
// hundredfold per halving). Bounding the halves there only to split them
// again is wasted, so a box whose own bound closed less than a quarter of its
// parent's gap to the best point is split into 4, one that closed none of it
// into 8, and only the final pieces are bounded; once the bounds move, boxes are
// halved again. Which pieces are bounded changes, not what they prove: each
// piece's bound holds on it, and the parent's on all of them.
int look_ahead_levels(double own, double parent, double best) {
  const double gap_parent = parent - best, gap_own = own - best;
  if (!(gap_parent > 0) || !std::isfinite(gap_parent) || !(gap_own > 0)) return 1;
  if (!std::isfinite(own) || gap_own >= gap_parent) return 3;
  return gap_own > 0.75 * gap_parent ? 2 : 1;
}

// The pieces of b after `levels` rounds of halving each piece along its own
// split axis; after an axis is halved its score is halved (the part of S's
// radius it carries is proportional to its width). Unsplittable pieces stay whole.
void halve(const Node& b, int levels, const Box& box, double min_width, std::vector<Node>& out) {
  struct Piece {
    Eigen::VectorXd lo, hi, score;
  };
  std::vector<Piece> pieces{{b.lo, b.hi, b.score}}, next;
  for (int l = 0; l < levels; ++l) {
    next.clear();
    for (Piece& p : pieces) {
      const int axis = split_axis(p.lo, p.hi, p.score, box, min_width);
      if (axis < 0) {
        next.push_back(std::move(p));
        continue;
      }
      if (p.score.size() == p.lo.size()) p.score[axis] *= 0.5;
      const double mid = 0.5 * (p.lo[axis] + p.hi[axis]);
      Piece a = p, c = std::move(p);
      a.hi[axis] = mid;
      c.lo[axis] = mid;
      next.push_back(std::move(a));
      next.push_back(std::move(c));
    }
    pieces.swap(next);
  }
  for (Piece& p : pieces) {
    Node k;
    k.lo = std::move(p.lo);
    k.hi = std::move(p.hi);
    k.upper = b.upper;
    out.push_back(std::move(k));
  }
}

// r's proven upper bound over [lo, hi] and the split score: the affine
// bounder's r_upper alone where it carries its forms (r's lower bound and the
// metric's and gains' bounds are not needed here), bound_box otherwise.
BoxBounds r_bounds_of(const Model& model, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                      const MaxBoundConfig& cfg, Eigen::VectorXd* score) {
  if (cfg.bounder == Bounder::kAffine && cfg.options.bounder.carry_fresh_symbols && affine_supported(model))
    return LongBoxForms(model, lo, hi, cfg.options, LongBoxForms::Use::kROnly).r_upper_only(score);
  return bound_box(model, lo, hi, cfg.bounder, cfg.options, nullptr, score);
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
    root.upper = r_bounds_of(model, box.lo, box.hi, cfg, &root.score).r_upper;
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
    double parent_upper;  // the bound of the box it was cut from
    double own = kInf;    // its own bound
  };
  std::vector<Node> round, pieces;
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
    // Each box's pieces (two, or with look-ahead four or eight); a box that
    // cannot be split is bounded no further.
    kids.clear();
    for (const Node& b : round) {
      pieces.clear();
      if (split_axis(b, box, cfg.min_width) >= 0) halve(b, b.levels, box, cfg.min_width, pieces);
      for (Node& k : pieces) {
        k.id = next_id++;
        kids.push_back(Child{std::move(k), {}, b.upper});
      }
      if (pieces.empty()) upper_dropped = std::max(upper_dropped, b.upper);
    }
    const long count = static_cast<long>(kids.size());
#pragma omp parallel for schedule(dynamic, 1) num_threads(res.threads)
    for (long i = 0; i < count; ++i) {
      Child& c = kids[static_cast<std::size_t>(i)];
      const BoxBounds bb = r_bounds_of(model, c.node.lo, c.node.hi, cfg, &c.node.score);
      c.own = std::isnan(bb.r_upper) ? kInf : bb.r_upper;
      // The parent's bound holds on its pieces too.
      if (c.own < c.node.upper) c.node.upper = c.own;
      c.point = centre_value(eval, n, m, c.node.lo, c.node.hi);
    }
    for (std::size_t i = 0; i < kids.size(); ++i) {
      Child& c = kids[i];
      ++res.boxes;
      if (c.point.r > res.r_max) res.r_max = c.point.r, res.argmax = c.point.z;
      c.node.levels = cfg.look_ahead ? look_ahead_levels(c.own, c.parent_upper, res.r_max) : 1;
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
