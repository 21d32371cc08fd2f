#pragma once
// Where the model is looked at: finite point sets over z = (x, u, udot).
//
// Every set generates point i from i alone (and the seed), so any block of
// points can be produced on any thread, in any order, and streamed: the numbers
// never depend on the thread count or the block size.
//
//   GridPoints     full tensor grid, k points per axis (endpoints included; k = 1: centre)
//   SobolPoints    scrambled (or plain) Sobol points mapped to the box
//   UniformPoints  independent uniform points
//   ShellPoints    uniform on the exterior shell {z outside the box : d(z) <= delta},
//                  d(z) = max_k dist(z_k, [lo_k, hi_k]) / (hi_k - lo_k), the distance
//                  to the box in units of each side (the box grown by delta per side,
//                  minus the box); axes of zero width are held at their value
//   HullPoints     random convex combinations (flat Dirichlet weights) of d + 1
//                  observed points: every point lies in the convex hull of the data,
//                  which it covers but not uniformly; udot from the data when recorded,
//                  else uniform over the domain's udot box
#include <Eigen/Dense>

#include <cstdint>
#include <memory>
#include <string>

#include "models/checkpoint.hpp"
#include "sampling/sobol.hpp"

namespace asnde {

class PointSet {
 public:
  virtual ~PointSet() = default;
  virtual std::size_t size() const = 0;
  virtual int dim() const = 0;
  /// Writes points first .. first + count - 1, row-major, into out (count x dim()).
  virtual void fill(std::size_t first, std::size_t count, double* out) const = 0;
  /// A short label such as "sobol(65536, seed 1)".
  virtual std::string describe() const = 0;
};

class GridPoints : public PointSet {
 public:
  /// Throws InputError (naming `flag`) when k < 1 or k^d exceeds 2^40 points.
  GridPoints(Box box, long per_axis, const std::string& flag = "--grid");
  std::size_t size() const override { return size_; }
  int dim() const override { return static_cast<int>(box_.size()); }
  void fill(std::size_t first, std::size_t count, double* out) const override;
  std::string describe() const override;

 private:
  Box box_;
  long k_;
  std::size_t size_;
};

class SobolPoints : public PointSet {
 public:
  SobolPoints(Box box, std::size_t count, bool scramble, std::uint64_t seed);
  std::size_t size() const override { return count_; }
  int dim() const override { return static_cast<int>(box_.size()); }
  void fill(std::size_t first, std::size_t count, double* out) const override;
  std::string describe() const override;

 private:
  Box box_;
  std::size_t count_;
  Sobol sobol_;
  bool scramble_;
  std::uint64_t seed_;
};

class UniformPoints : public PointSet {
 public:
  UniformPoints(Box box, std::size_t count, std::uint64_t seed, std::uint64_t stream = 1);
  std::size_t size() const override { return count_; }
  int dim() const override { return static_cast<int>(box_.size()); }
  void fill(std::size_t first, std::size_t count, double* out) const override;
  std::string describe() const override;

 private:
  Box box_;
  std::size_t count_;
  std::uint64_t seed_, stream_;
};

class ShellPoints : public PointSet {
 public:
  /// delta in [1e-4, 1]; throws InputError when the box has no axis of positive width.
  ShellPoints(Box box, std::size_t count, double delta, std::uint64_t seed);
  std::size_t size() const override { return count_; }
  int dim() const override { return static_cast<int>(box_.size()); }
  void fill(std::size_t first, std::size_t count, double* out) const override;
  std::string describe() const override;
  /// The normalized distance d(z) of a point to the box (0 inside).
  static double normalized_distance(const Box& box, const double* z);

 private:
  Box box_;
  std::size_t count_;
  double delta_;
  std::uint64_t seed_;
};

class HullPoints : public PointSet {
 public:
  /// `observed`: one row per observation, columns (x, u) or (x, u, udot) as
  /// `has_udot` says. `udot_box`: where udot is drawn when the data has none.
  HullPoints(Eigen::MatrixXd observed, bool has_udot, Box udot_box, std::size_t count, std::uint64_t seed,
             std::string source);
  std::size_t size() const override { return count_; }
  int dim() const override { return static_cast<int>(observed_.cols() + (has_udot_ ? 0 : udot_box_.size())); }
  void fill(std::size_t first, std::size_t count, double* out) const override;
  std::string describe() const override;

 private:
  Eigen::MatrixXd observed_;
  bool has_udot_;
  Box udot_box_;
  std::size_t count_;
  std::uint64_t seed_;
  std::string source_;
};

}  // namespace asnde
