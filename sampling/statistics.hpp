#pragma once
// Summary statistics of a sampled region.
//
// Quantiles are exact order statistics, interpolated linearly between the two
// nearest ranks (Hyndman and Fan's type 7, numpy.quantile's default): with the
// values sorted x_0 <= ... <= x_{N-1} and h = (N - 1) p,
//   Q(p) = x_floor(h) + (h - floor(h)) (x_floor(h)+1 - x_floor(h)).
// The violation rate's 95% interval is Wilson's score interval (E. B. Wilson,
// JASA 22 (1927) 209-212), which stays inside [0, 1] and is not degenerate at
// k = 0 or k = N:
//   centre = (k + z^2/2) / (N + z^2),
//   half   = z sqrt(k (N - k) / N + z^2 / 4) / (N + z^2),   z = 1.959963984540054.
#include <Eigen/Dense>

#include <utility>
#include <vector>

namespace asnde {

/// Q(p) of sorted values (type 7). Requires a non-empty vector and p in [0, 1].
double quantile_sorted(const std::vector<double>& sorted, double p);

/// Wilson's score interval for k successes in n trials at normal quantile z.
std::pair<double, double> wilson_interval(std::size_t k, std::size_t n, double z = 1.959963984540054);

/// Neumaier's compensated sum, for means that do not drift with N.
class CompensatedSum {
 public:
  void add(double v) {
    const double t = sum_ + v;
    comp_ += std::abs(sum_) >= std::abs(v) ? (sum_ - t) + v : (v - t) + sum_;
    sum_ = t;
  }
  double value() const { return sum_ + comp_; }

 private:
  double sum_ = 0, comp_ = 0;
};

}  // namespace asnde
