#include "verify/shards.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>

#include "models/error.hpp"
#include "verify/box_bounds.hpp"

namespace asnde {

namespace {

constexpr int kMaxShards = 4096;
constexpr std::size_t kUnitsPerShard = 16;
constexpr std::size_t kMaxEstimated = 4096;

// The (x, u) axis of largest width relative to the domain (ties: the lowest
// index); -1 when none has a positive width.
int widest_axis(const Box& b, const Box& domain, int xu) {
  int best = -1;
  double top = 0;
  for (int k = 0; k < xu; ++k) {
    const double W = domain.hi[k] - domain.lo[k];
    if (!(W > 0)) continue;
    const double w = (b.hi[k] - b.lo[k]) / W;
    if (w > top) top = w, best = k;
  }
  return best;
}

}  // namespace

std::pair<int, int> parse_shard(const std::string& text, const std::string& option) {
  const auto slash = text.find('/');
  auto bad = [&] {
    return InputError(option, "", "expected I/N with 0 <= I < N <= " + std::to_string(kMaxShards) + ", found \"" +
                                      text + "\"",
                      "e.g. --shard 0/8 for the first of eight shards (Slurm: --shard $SLURM_ARRAY_TASK_ID/8)");
  };
  if (slash == std::string::npos) throw bad();
  const std::string a = text.substr(0, slash), b = text.substr(slash + 1);
  auto integer = [&](const std::string& s) {
    if (s.empty() || s.size() > 6 || !std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; }))
      throw bad();
    return std::stoi(s);
  };
  const int i = integer(a), n = integer(b);
  if (n < 1 || n > kMaxShards || i >= n) throw bad();
  return {i, n};
}

std::vector<Box> shard_units(const Region& region, int count, int xu) {
  const std::size_t target = kUnitsPerShard * static_cast<std::size_t>(std::max(1, count));
  std::vector<Box> units = region.cells;
  while (units.size() < target) {
    std::vector<Box> next;
    next.reserve(2 * units.size());
    bool split = false;
    for (const Box& b : units) {
      const int k = widest_axis(b, region.domain, std::min(xu, static_cast<int>(b.size())));
      if (k < 0) {
        next.push_back(b);
        continue;
      }
      split = true;
      const double mid = 0.5 * (b.lo[k] + b.hi[k]);
      Box lo = b, hi = b;
      lo.hi[k] = mid;
      hi.lo[k] = mid;
      next.push_back(std::move(lo));
      next.push_back(std::move(hi));
    }
    units.swap(next);
    if (!split) break;
  }
  return units;
}

ShardPlan plan_shards(const Model& model, const Region& region, int count, const VerifyConfig& config) {
  ShardPlan p;
  p.units = shard_units(region, count, model.n + model.m);
  const std::size_t U = p.units.size();
  p.estimate.assign(U, 1.0);
  p.shard_of.assign(U, 0);
  p.load.assign(static_cast<std::size_t>(count), 0.0);
  if (U <= kMaxEstimated) {
    // The first bounding pass. Each bound is deterministic, so the plan is the
    // same in every shard's process whatever its thread count.
    const EvalOptions opts = config.eval_options();
    const ResidualEvaluator eval(model, opts);
    int dims = 0;
    for (int k = 0; k < model.n + model.m; ++k) dims += region.domain.hi[k] > region.domain.lo[k];
    const int threads = config.threads > 0 ? config.threads : omp_get_max_threads();
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
    for (long i = 0; i < static_cast<long>(U); ++i) {
      const Box& b = p.units[static_cast<std::size_t>(i)];
      const BoxBounds bb = bound_box(model, b.lo, b.hi, config.bounder, opts);
      double& e = p.estimate[static_cast<std::size_t>(i)];
      if (bb.r_upper <= 0 || bb.r_lower > 0) {
        e = 1;
        continue;
      }
      const Eigen::VectorXd c = b.center();
      const double rc = lambda_max_sym(eval.detail(c.data()).S);
      const double gap = bb.r_upper - bb.r_lower;
      if (!std::isfinite(gap) || !std::isfinite(rc)) {
        e = 1e12;
        continue;
      }
      // The bounds' overestimate shrinks about fourfold per halving of every (x, u)
      // axis; the value at the centre says how far it must shrink.
      const double ratio = 1 + gap / std::max(std::fabs(rc), 1e-9 * gap);
      e = std::min(1e12, std::pow(ratio, 0.5 * std::max(1, dims)));
    }
  }
  // LPT: the largest estimates first (ties: the lowest unit index), each to the
  // shard with the least load (ties: the lowest shard index).
  std::vector<std::size_t> order(U);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return p.estimate[a] > p.estimate[b]; });
  for (std::size_t i : order) {
    const auto s = static_cast<std::size_t>(std::min_element(p.load.begin(), p.load.end()) - p.load.begin());
    p.shard_of[i] = static_cast<int>(s);
    p.load[s] += p.estimate[i];
  }
  return p;
}

Region shard_region(const Region& full, const ShardPlan& plan, int index) {
  Region r = full;
  r.cells.clear();
  for (std::size_t i = 0; i < plan.units.size(); ++i)
    if (plan.shard_of[i] == index) r.cells.push_back(plan.units[i]);
  const int count = static_cast<int>(plan.load.size());
  r.shard_index = index;
  r.shard_count = count;
  r.shard_units = plan.units.size();
  double dom = 1, vol = 0;
  for (Eigen::Index k = 0; k < full.domain.size(); ++k)
    if (full.domain.hi[k] > full.domain.lo[k]) dom *= full.domain.hi[k] - full.domain.lo[k];
  for (const Box& b : r.cells) {
    double v = 1;
    for (Eigen::Index k = 0; k < full.domain.size(); ++k)
      if (full.domain.hi[k] > full.domain.lo[k]) v *= b.hi[k] - b.lo[k];
    vol += v;
  }
  r.volume_fraction_of_domain = dom > 0 ? vol / dom : 0;
  return r;
}

Region restrict_to_units(const Region& full, int xu, int index, int count, const std::vector<Box>& cells,
                         const std::string& file, const std::string& json_path, std::vector<std::size_t>* unit_index) {
  const std::string fix = "the shard's certificate or state was altered, or made from another region or shard count";
  if (count < 1 || count > kMaxShards || index < 0 || index >= count)
    throw InputError(file, json_path, "a shard index and count that are not 0 <= I < N <= 4096", fix);
  const std::vector<Box> units = shard_units(full, count, xu);
  std::map<std::vector<double>, std::size_t> at;
  for (std::size_t i = 0; i < units.size(); ++i) {
    std::vector<double> key(units[i].lo.data(), units[i].lo.data() + units[i].lo.size());
    key.insert(key.end(), units[i].hi.data(), units[i].hi.data() + units[i].hi.size());
    at.emplace(std::move(key), i);
  }
  std::vector<char> seen(units.size(), 0);
  if (cells.empty()) throw InputError(file, json_path, "a shard without cells", fix);
  if (unit_index) unit_index->clear();
  for (std::size_t c = 0; c < cells.size(); ++c) {
    const Box& b = cells[c];
    std::vector<double> key(b.lo.data(), b.lo.data() + b.lo.size());
    key.insert(key.end(), b.hi.data(), b.hi.data() + b.hi.size());
    const auto it = at.find(key);
    if (b.size() != full.domain.size() || it == at.end())
      throw InputError(file, json_path + "/" + std::to_string(c), "a shard cell that is not a unit of the region", fix);
    if (seen[it->second]++) throw InputError(file, json_path + "/" + std::to_string(c), "a shard cell listed twice", fix);
    if (unit_index) unit_index->push_back(it->second);
  }
  ShardPlan plan;
  plan.units = units;
  plan.shard_of.assign(units.size(), -1);
  plan.load.assign(static_cast<std::size_t>(count), 0.0);
  for (std::size_t i = 0; i < units.size(); ++i)
    if (seen[i]) plan.shard_of[i] = index;
  Region r = shard_region(full, plan, index);
  // Keep the certificate's order of the cells (leaf indices refer to nothing, but
  // the order is what the run used).
  r.cells = cells;
  return r;
}

}  // namespace asnde
