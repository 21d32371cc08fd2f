#pragma once
// Quantiles of a stream of values in bounded memory.
//
// Up to `exact_capacity` values are kept and the quantiles are exact order
// statistics with linear interpolation (type 7, numpy's default), found by
// selection (std::nth_element), not a full sort.
//
// Past that the values go through a deterministic compactor hierarchy (Manku,
// Rajagopalan and Lindsay, SIGMOD 1998; the compactor of Karnin, Lang and Liberty,
// FOCS 2016, with alternating instead of random offsets): level h holds values of
// weight 2^h; a full level (k values) is sorted and every second value, starting
// alternately at the first and the second, moves up a level. One compaction at
// level h moves the estimated rank of any value by at most 2^h, so the sketch
// accounts an exact worst-case bound E = sum over compactions of 2^h; a returned
// quantile's true rank is within E + (the largest weight) of p (N - 1). Memory:
// k values per level, log2(N / k) levels. The result depends only on the order of
// the values, which the sampler keeps fixed: deterministic.
#include <cstddef>
#include <vector>

namespace asnde {

class QuantileSketch {
 public:
  /// exact_capacity: values kept exactly (default 2^23); k: compactor size (default 2^16, even).
  explicit QuantileSketch(std::size_t exact_capacity = std::size_t(1) << 23, std::size_t k = std::size_t(1) << 16);

  void add(double v);
  std::size_t count() const { return count_; }
  bool exact() const { return levels_.empty(); }

  /// Q(p), p in [0, 1]; requires count() > 0.
  double quantile(double p);

  /// Q(p) for each p of `ps` (each in [0, 1]); one sort when exact.
  std::vector<double> quantiles(const std::vector<double>& ps);

  /// Worst-case rank error of quantile() in values (0 when exact).
  double rank_error_bound() const;

 private:
  void push(std::size_t level, double v);
  std::size_t exact_capacity_, k_;
  std::size_t count_ = 0;
  std::vector<double> exact_;
  std::vector<std::vector<double>> levels_;
  std::vector<unsigned char> offset_;
  double compaction_error_ = 0;
};

}  // namespace asnde
