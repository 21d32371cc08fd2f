#include "sampling/statistics.hpp"

#include <cmath>

#include "models/error.hpp"

namespace asnde {

double quantile_sorted(const std::vector<double>& sorted, double p) {
  if (sorted.empty() || !(p >= 0 && p <= 1)) throw InternalError("quantile_sorted: empty input or p outside [0, 1]");
  const double h = static_cast<double>(sorted.size() - 1) * p;
  const auto lo = static_cast<std::size_t>(std::floor(h));
  if (lo + 1 >= sorted.size()) return sorted.back();
  return sorted[lo] + (h - static_cast<double>(lo)) * (sorted[lo + 1] - sorted[lo]);
}

std::pair<double, double> wilson_interval(std::size_t k, std::size_t n, double z) {
  if (n == 0) return {0.0, 1.0};
  const double N = static_cast<double>(n), K = static_cast<double>(k), z2 = z * z;
  const double centre = (K + z2 / 2) / (N + z2);
  const double half = z * std::sqrt(K * (N - K) / N + z2 / 4) / (N + z2);
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

}  // namespace asnde
