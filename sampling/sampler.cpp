#include "sampling/sampler.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <cmath>
#include <limits>
#include <vector>

#include "models/error.hpp"
#include "sampling/quantile_sketch.hpp"
#include "sampling/statistics.hpp"

namespace asnde {

int resolve_threads(int requested) { return requested > 0 ? requested : omp_get_max_threads(); }

namespace {

// The reduction of one block of points, in point order.
struct Partial {
  double r_max = -std::numeric_limits<double>::infinity();
  std::size_t r_arg = 0;
  double rate_min = std::numeric_limits<double>::infinity();
  std::size_t rate_arg = 0;
  std::size_t violations = 0, nonfinite = 0;
  CompensatedSum r_sum;
  double eig_min = std::numeric_limits<double>::infinity();
  double eig_max = -std::numeric_limits<double>::infinity();
  double cond_max = 0, b_u_max = 0, b_w_max = 0;
  bool empty = true;
};

}  // namespace

RegionStats sample_region(const ResidualEvaluator& eval, const PointSet& points, const std::string& region,
                          std::uint64_t seed, const SampleOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const std::size_t total = points.size();
  const auto d = static_cast<std::size_t>(points.dim());
  if (static_cast<int>(d) != eval.model().point_dim())
    throw InternalError("point set of dimension " + std::to_string(d) + " for a model with points of dimension " +
                        std::to_string(eval.model().point_dim()));
  if (total == 0) throw InputError(region, "", "the region has no points", "ask for at least one point");
  const std::size_t block = std::max<std::size_t>(1, options.block);
  const std::size_t chunk = std::max(block, options.chunk);
  const int threads = resolve_threads(options.threads);

  RegionStats st;
  st.region = region;
  st.points = points.describe();
  st.count = total;
  st.threads = threads;
  st.seed = seed;

  QuantileSketch r_q, cond_q;
  Partial all;
  std::vector<double> z(chunk * d), r(chunk), cond(chunk);
  std::vector<PointSummary> s(chunk);
  std::vector<Partial> partial((chunk + block - 1) / block);
  std::vector<double> argmax_z(d), argmin_z(d);

  for (std::size_t first = 0; first < total; first += chunk) {
    const std::size_t count = std::min(chunk, total - first);
    const auto blocks = static_cast<long>((count + block - 1) / block);
    BlockSpread* const spread = options.spread;
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
    for (long b = 0; b < blocks; ++b) {
      if (spread && !spread->owns(static_cast<std::size_t>(b))) continue;
      const std::size_t lo = static_cast<std::size_t>(b) * block;
      const std::size_t k = std::min(block, count - lo);
      points.fill(first + lo, k, &z[lo * d]);
      eval.summarize_block(&z[lo * d], k, &s[lo]);
      Partial& p = partial[static_cast<std::size_t>(b)];
      p = Partial{};
      for (std::size_t i = lo; i < lo + k; ++i) {
        const PointSummary& q = s[i];
        double ri = q.r;
        if (!std::isfinite(ri)) {
          ++p.nonfinite;
          ri = std::numeric_limits<double>::infinity();
        }
        if (ri > 0) ++p.violations;
        if (p.empty || ri > p.r_max) p.r_max = ri, p.r_arg = i;
        if (p.empty || q.rate < p.rate_min) p.rate_min = q.rate, p.rate_arg = i;
        p.empty = false;
        p.r_sum.add(ri);
        r[i] = ri;
        cond[i] = std::isfinite(q.metric_cond) ? q.metric_cond : std::numeric_limits<double>::infinity();
        p.eig_min = std::min(p.eig_min, q.metric_eig_min);
        p.eig_max = std::max(p.eig_max, q.metric_eig_max);
        p.cond_max = std::max(p.cond_max, q.metric_cond);
        p.b_u_max = std::max(p.b_u_max, q.b_u);
        p.b_w_max = std::max(p.b_w_max, q.b_w);
      }
    }
    // Spread over processes: every block's results to the root, which has the
    // points of its own blocks only (the others' are generated again where needed).
    std::vector<char> here(static_cast<std::size_t>(blocks), 1);
    if (spread) {
      std::string mine;
      auto put = [&mine](const void* v, std::size_t n) { mine.append(static_cast<const char*>(v), n); };
      for (long b = 0; b < blocks; ++b) {
        if (!spread->owns(static_cast<std::size_t>(b))) continue;
        const Partial& p = partial[static_cast<std::size_t>(b)];
        const std::size_t lo = static_cast<std::size_t>(b) * block, k = std::min(block, count - lo);
        const double sum = p.r_sum.value();
        const std::uint64_t head[6] = {static_cast<std::uint64_t>(b), p.r_arg, p.rate_arg, p.violations, p.nonfinite,
                                       p.empty ? 1u : 0u};
        const double vals[8] = {p.r_max, p.rate_min, sum, p.eig_min, p.eig_max, p.cond_max, p.b_u_max, p.b_w_max};
        put(head, sizeof head);
        put(vals, sizeof vals);
        put(&r[lo], k * sizeof(double));
        put(&cond[lo], k * sizeof(double));
      }
      const std::vector<std::string> all_bytes = spread->gather(mine);
      if (!spread->is_root()) {
        if (options.progress) options.progress(first + count, total);
        continue;
      }
      std::fill(here.begin(), here.end(), 0);
      for (const std::string& bytes : all_bytes) {
        std::size_t at = 0;
        auto get = [&](void* v, std::size_t n) {
          if (at + n > bytes.size()) throw InternalError("sample: a process's block results ended early");
          std::memcpy(v, bytes.data() + at, n);
          at += n;
        };
        while (at < bytes.size()) {
          std::uint64_t head[6];
          double vals[8];
          get(head, sizeof head);
          get(vals, sizeof vals);
          if (head[0] >= static_cast<std::uint64_t>(blocks)) throw InternalError("sample: a block of no chunk");
          const std::size_t b = head[0], lo = b * block, k = std::min(block, count - lo);
          Partial& p = partial[b];
          p = Partial{};
          p.r_arg = head[1], p.rate_arg = head[2], p.violations = head[3], p.nonfinite = head[4], p.empty = head[5] != 0;
          p.r_max = vals[0], p.rate_min = vals[1], p.eig_min = vals[3], p.eig_max = vals[4], p.cond_max = vals[5];
          p.b_u_max = vals[6], p.b_w_max = vals[7];
          p.r_sum.add(vals[2]);
          get(&r[lo], k * sizeof(double));
          get(&cond[lo], k * sizeof(double));
          here[b] = spread->owns(b) ? 1 : 0;
        }
      }
    }
    // The point of index i of this chunk, generated again if another process evaluated it.
    auto point = [&](long b, std::size_t i) -> const double* {
      if (!here[static_cast<std::size_t>(b)]) points.fill(first + i, 1, &z[i * d]);
      return &z[i * d];
    };
    // Combine the blocks in point order: identical for any thread count.
    for (long b = 0; b < blocks; ++b) {
      const Partial& p = partial[static_cast<std::size_t>(b)];
      if (all.empty || p.r_max > all.r_max) {
        all.r_max = p.r_max;
        const double* zp = point(b, p.r_arg);
        std::copy(zp, zp + d, argmax_z.begin());
      }
      if (all.empty || p.rate_min < all.rate_min) {
        all.rate_min = p.rate_min;
        const double* zp = point(b, p.rate_arg);
        std::copy(zp, zp + d, argmin_z.begin());
      }
      all.empty = false;
      all.violations += p.violations;
      all.nonfinite += p.nonfinite;
      all.r_sum.add(p.r_sum.value());
      all.eig_min = std::min(all.eig_min, p.eig_min);
      all.eig_max = std::max(all.eig_max, p.eig_max);
      all.cond_max = std::max(all.cond_max, p.cond_max);
      all.b_u_max = std::max(all.b_u_max, p.b_u_max);
      all.b_w_max = std::max(all.b_w_max, p.b_w_max);
    }
    for (std::size_t i = 0; i < count; ++i) {
      r_q.add(r[i]);
      cond_q.add(cond[i]);
    }
    if (options.progress) options.progress(first + count, total);
  }
  // Another process's share: its figures are the root's to compute.
  if (options.spread && !options.spread->is_root()) return st;
  st.r_max = all.r_max;
  st.rate_min = all.rate_min;
  st.r_argmax = Eigen::Map<Eigen::VectorXd>(argmax_z.data(), static_cast<Eigen::Index>(d));
  st.rate_argmin = Eigen::Map<Eigen::VectorXd>(argmin_z.data(), static_cast<Eigen::Index>(d));
  st.violations = all.violations;
  st.nonfinite = all.nonfinite;
  st.r_mean = all.r_sum.value() / static_cast<double>(total);
  st.metric_eig_min = all.eig_min;
  st.metric_eig_max = all.eig_max;
  st.metric_cond_max = all.cond_max;
  st.b_u_max = all.b_u_max;
  st.b_w_max = all.b_w_max;
  {
    std::vector<double> ps;
    for (int k = 0; k <= RegionStats::kCdfSteps; ++k) ps.push_back(static_cast<double>(k) / RegionStats::kCdfSteps);
    st.r_cdf = r_q.quantiles(ps);
  }
  st.r_p50 = r_q.quantile(0.50);
  st.r_p90 = r_q.quantile(0.90);
  st.r_p95 = r_q.quantile(0.95);
  st.r_p99 = r_q.quantile(0.99);
  st.metric_cond_p95 = cond_q.quantile(0.95);
  st.quantiles_exact = r_q.exact();
  st.quantile_rank_error = std::max(r_q.rank_error_bound(), cond_q.rank_error_bound());
  st.violation_rate = static_cast<double>(st.violations) / static_cast<double>(total);
  std::tie(st.violation_ci95_lo, st.violation_ci95_hi) = wilson_interval(st.violations, total);
  st.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return st;
}

}  // namespace asnde
