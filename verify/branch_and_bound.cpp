#include "verify/branch_and_bound.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <queue>

#include "models/error.hpp"
#include "verify/residual_bounds.hpp"

namespace asnde {

const char* verdict_name(Verdict v) {
  switch (v) {
    case Verdict::kCertified: return "certified";
    case Verdict::kViolated: return "violated";
    case Verdict::kUndecided: return "undecided";
  }
  return "?";
}

namespace {

struct Node {
  Eigen::VectorXd lo, hi;
  double priority;     // the parent's upper bound: the worst boxes first
  std::uint64_t id;    // creation order, to break ties deterministically
  double volume;
};

struct NodeOrder {
  bool operator()(const Node& a, const Node& b) const {
    if (a.priority != b.priority) return a.priority < b.priority;
    return a.id > b.id;
  }
};

struct Outcome {
  double r_lower = 0, r_upper = 0;
  bool centre_violates = false;
  double centre_r_lower = 0;
  Eigen::VectorXd centre;
};

// The splitter: the axis of largest width relative to the region's.
int split_axis(const Node& b, const Box& region) {
  int best = -1;
  double widest = 0;
  for (Eigen::Index k = 0; k < b.lo.size(); ++k) {
    const double W = region.hi[k] - region.lo[k];
    if (!(W > 0)) continue;
    const double w = (b.hi[k] - b.lo[k]) / W;
    if (w > widest) widest = w, best = static_cast<int>(k);
  }
  return best;
}

}  // namespace

VerifyResult verify_region(const Model& model, const Box& region, const VerifyConfig& cfg) {
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  if (region.size() != model.point_dim()) throw InternalError("verify_region: region of the wrong dimension");
  if (!(cfg.min_width > 0)) throw InputError("--min-width", "", "expected a width > 0");
  const EvalOptions opts{cfg.drop_dMdu_udot};
  VerifyResult res;
  res.config = cfg;
  res.region = region;
  res.threads = cfg.threads > 0 ? cfg.threads : omp_get_max_threads();
  res.r_upper_bound = -std::numeric_limits<double>::infinity();

  std::priority_queue<Node, std::vector<Node>, NodeOrder> queue;
  std::uint64_t next_id = 0;
  queue.push({region.lo, region.hi, std::numeric_limits<double>::infinity(), next_id++, 1.0});
  res.stop_reason = "complete";

  while (!queue.empty()) {
    if (res.boxes >= cfg.max_boxes) {
      res.stop_reason = "max_boxes";
      break;
    }
    if (cfg.time_limit > 0 && elapsed() > cfg.time_limit) {
      res.stop_reason = "time_limit";
      break;
    }
    std::vector<Node> batch;
    while (!queue.empty() && batch.size() < cfg.batch && res.boxes + batch.size() < cfg.max_boxes) {
      batch.push_back(queue.top());
      queue.pop();
    }
    std::vector<Outcome> out(batch.size());
#pragma omp parallel for schedule(dynamic, 1) num_threads(res.threads)
    for (long i = 0; i < static_cast<long>(batch.size()); ++i) {
      const Node& b = batch[static_cast<std::size_t>(i)];
      Outcome& o = out[static_cast<std::size_t>(i)];
      const ResidualEnclosure e = enclose_residual(model, b.lo, b.hi, opts);
      o.r_lower = e.r_lower;
      o.r_upper = e.r_upper;
      if (o.r_upper > 0 && o.r_lower <= 0) {
        // A counterexample, proven at one point: the centre as a degenerate box.
        o.centre = 0.5 * (b.lo + b.hi);
        const ResidualEnclosure c = enclose_residual(model, o.centre, o.centre, opts);
        o.centre_violates = c.r_lower > 0;
        o.centre_r_lower = c.r_lower;
      }
    }
    res.boxes += batch.size();
    for (std::size_t i = 0; i < batch.size(); ++i) {
      const Node& b = batch[i];
      const Outcome& o = out[i];
      if (o.centre_violates && (!res.have_counterexample || o.centre_r_lower > res.counterexample_r_lower)) {
        res.have_counterexample = true;
        res.counterexample = o.centre;
        res.counterexample_r_lower = o.centre_r_lower;
      }
      Verdict v = Verdict::kUndecided;
      if (o.r_upper <= 0)
        v = Verdict::kCertified;
      else if (o.r_lower > 0)
        v = Verdict::kViolated;
      const int axis = v == Verdict::kUndecided ? split_axis(b, region) : -1;
      const bool splittable =
          axis >= 0 && (b.hi[axis] - b.lo[axis]) > cfg.min_width * (region.hi[axis] - region.lo[axis]);
      if (v != Verdict::kUndecided || !splittable) {
        res.leaves.push_back({b.lo, b.hi, v, o.r_lower, o.r_upper, b.volume});
        continue;
      }
      const double mid = 0.5 * (b.lo[axis] + b.hi[axis]);
      Node left{b.lo, b.hi, o.r_upper, next_id++, 0.5 * b.volume};
      Node right{b.lo, b.hi, o.r_upper, next_id++, 0.5 * b.volume};
      left.hi[axis] = mid;
      right.lo[axis] = mid;
      queue.push(left);
      queue.push(right);
    }
  }
  // Whatever is left in the queue is undecided; its bound is its parent's.
  while (!queue.empty()) {
    const Node& b = queue.top();
    res.leaves.push_back({b.lo, b.hi, Verdict::kUndecided, -std::numeric_limits<double>::infinity(), b.priority,
                          b.volume});
    queue.pop();
  }
  for (const LeafBox& l : res.leaves) {
    (l.verdict == Verdict::kCertified  ? res.certified_fraction
     : l.verdict == Verdict::kViolated ? res.violated_fraction
                                       : res.undecided_fraction) += l.volume;
    res.r_upper_bound = std::max(res.r_upper_bound, l.r_upper);
  }
  res.wall_s = elapsed();
  return res;
}

}  // namespace asnde
