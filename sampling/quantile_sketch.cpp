#include "sampling/quantile_sketch.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "models/error.hpp"

namespace asnde {

QuantileSketch::QuantileSketch(std::size_t exact_capacity, std::size_t k) : exact_capacity_(exact_capacity), k_(k) {
  if (k_ < 2 || k_ % 2) throw InternalError("QuantileSketch: k must be even and >= 2");
}

void QuantileSketch::push(std::size_t level, double v) {
  if (level >= levels_.size()) {
    levels_.resize(level + 1);
    offset_.resize(level + 1, 0);
    levels_[level].reserve(k_);
  }
  std::vector<double>& buf = levels_[level];
  buf.push_back(v);
  if (buf.size() < k_) return;
  std::sort(buf.begin(), buf.end());
  std::vector<double> up;
  up.reserve(k_ / 2);
  for (std::size_t i = offset_[level]; i < buf.size(); i += 2) up.push_back(buf[i]);
  offset_[level] ^= 1;
  buf.clear();
  compaction_error_ += std::ldexp(1.0, static_cast<int>(level));
  for (double u : up) push(level + 1, u);
}

void QuantileSketch::add(double v) {
  ++count_;
  if (levels_.empty()) {
    exact_.push_back(v);
    if (exact_.size() <= exact_capacity_) return;
    // Switch to the sketch, feeding the kept values in their order.
    std::vector<double> kept;
    kept.swap(exact_);
    levels_.resize(1);
    offset_.resize(1, 0);
    levels_[0].reserve(k_);
    for (double u : kept) push(0, u);
    return;
  }
  push(0, v);
}

double QuantileSketch::quantile(double p) {
  if (count_ == 0 || !(p >= 0 && p <= 1)) throw InternalError("QuantileSketch::quantile: empty or p outside [0, 1]");
  if (exact()) {
    const double h = static_cast<double>(exact_.size() - 1) * p;
    const auto lo = static_cast<std::size_t>(std::floor(h));
    std::nth_element(exact_.begin(), exact_.begin() + static_cast<std::ptrdiff_t>(lo), exact_.end());
    const double a = exact_[lo];
    if (lo + 1 >= exact_.size()) return a;
    const double b = *std::min_element(exact_.begin() + static_cast<std::ptrdiff_t>(lo) + 1, exact_.end());
    return a + (h - static_cast<double>(lo)) * (b - a);
  }
  std::vector<std::pair<double, double>> items;
  for (std::size_t h = 0; h < levels_.size(); ++h)
    for (double v : levels_[h]) items.emplace_back(v, std::ldexp(1.0, static_cast<int>(h)));
  std::sort(items.begin(), items.end());
  const double target = p * static_cast<double>(count_ - 1);
  double cum = 0;
  for (const auto& [v, w] : items) {
    cum += w;
    if (cum - 1 >= target) return v;
  }
  return items.back().first;
}

std::vector<double> QuantileSketch::quantiles(const std::vector<double>& ps) {
  std::vector<double> q;
  q.reserve(ps.size());
  if (exact() && count_ > 0) {
    std::sort(exact_.begin(), exact_.end());
    for (double p : ps) {
      if (!(p >= 0 && p <= 1)) throw InternalError("QuantileSketch::quantiles: p outside [0, 1]");
      const double h = static_cast<double>(exact_.size() - 1) * p;
      const auto lo = static_cast<std::size_t>(std::floor(h));
      const double a = exact_[lo];
      q.push_back(lo + 1 >= exact_.size() ? a : a + (h - static_cast<double>(lo)) * (exact_[lo + 1] - a));
    }
    return q;
  }
  for (double p : ps) q.push_back(quantile(p));
  return q;
}

double QuantileSketch::rank_error_bound() const {
  if (exact()) return 0;
  return compaction_error_ + std::ldexp(1.0, static_cast<int>(levels_.size() - 1));
}

}  // namespace asnde
