#include "sampling/sampler.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <vector>

#include "models/error.hpp"
#include "sampling/statistics.hpp"

namespace asnde {

int resolve_threads(int requested) { return requested > 0 ? requested : omp_get_max_threads(); }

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
  st.r_max = -std::numeric_limits<double>::infinity();
  st.rate_min = std::numeric_limits<double>::infinity();
  st.metric_eig_min = std::numeric_limits<double>::infinity();
  st.metric_eig_max = -std::numeric_limits<double>::infinity();
  st.metric_cond_max = 0;
  st.b_u_max = 0;
  st.b_w_max = 0;

  std::vector<double> r_all, cond_all;
  r_all.reserve(total);
  cond_all.reserve(total);
  CompensatedSum r_sum;
  std::vector<double> z(chunk * d);
  std::vector<PointSummary> s(chunk);
  std::vector<double> argmax_z(d), argmin_z(d);

  for (std::size_t first = 0; first < total; first += chunk) {
    const std::size_t count = std::min(chunk, total - first);
    const auto blocks = static_cast<long>((count + block - 1) / block);
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
    for (long b = 0; b < blocks; ++b) {
      const std::size_t lo = static_cast<std::size_t>(b) * block;
      const std::size_t k = std::min(block, count - lo);
      points.fill(first + lo, k, &z[lo * d]);
      eval.summarize_block(&z[lo * d], k, &s[lo]);
    }
    // Serial reduction in point order: identical for any thread count.
    for (std::size_t i = 0; i < count; ++i) {
      const PointSummary& p = s[i];
      double r = p.r;
      if (!std::isfinite(r)) {
        ++st.nonfinite;
        r = std::numeric_limits<double>::infinity();
      }
      if (r > 0) ++st.violations;
      if (r > st.r_max || (first + i == 0)) {
        st.r_max = r;
        std::copy(&z[i * d], &z[i * d] + d, argmax_z.begin());
      }
      if (p.rate < st.rate_min || (first + i == 0)) {
        st.rate_min = p.rate;
        std::copy(&z[i * d], &z[i * d] + d, argmin_z.begin());
      }
      r_sum.add(r);
      r_all.push_back(r);
      cond_all.push_back(std::isfinite(p.metric_cond) ? p.metric_cond : std::numeric_limits<double>::infinity());
      st.metric_eig_min = std::min(st.metric_eig_min, p.metric_eig_min);
      st.metric_eig_max = std::max(st.metric_eig_max, p.metric_eig_max);
      st.metric_cond_max = std::max(st.metric_cond_max, p.metric_cond);
      st.b_u_max = std::max(st.b_u_max, p.b_u);
      st.b_w_max = std::max(st.b_w_max, p.b_w);
    }
    if (options.progress) options.progress(first + count, total);
  }
  st.r_argmax = Eigen::Map<Eigen::VectorXd>(argmax_z.data(), static_cast<Eigen::Index>(d));
  st.rate_argmin = Eigen::Map<Eigen::VectorXd>(argmin_z.data(), static_cast<Eigen::Index>(d));
  st.r_mean = r_sum.value() / static_cast<double>(total);
  std::sort(r_all.begin(), r_all.end());
  st.r_p50 = quantile_sorted(r_all, 0.50);
  st.r_p90 = quantile_sorted(r_all, 0.90);
  st.r_p95 = quantile_sorted(r_all, 0.95);
  st.r_p99 = quantile_sorted(r_all, 0.99);
  std::sort(cond_all.begin(), cond_all.end());
  st.metric_cond_p95 = quantile_sorted(cond_all, 0.95);
  st.violation_rate = static_cast<double>(st.violations) / static_cast<double>(total);
  std::tie(st.violation_ci95_lo, st.violation_ci95_hi) = wilson_interval(st.violations, total);
  st.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return st;
}

}  // namespace asnde
