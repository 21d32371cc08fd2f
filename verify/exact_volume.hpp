#pragma once
// Exact volumes of boxes whose corners are doubles, for the checks that a set of
// leaves covers a region exactly (recheck, resume).
//
// Every double is an integer times a power of two, so along each axis all the
// coordinates that occur are integers times 2^E_k, E_k the smallest exponent of
// a coordinate's lowest set bit on that axis. A box's volume is then an integer
// (the product of its widths in those units) times 2^(sum E_k), and sums of
// volumes are compared exactly with GMP integers: no rounding, no tolerance.
// Boxes that do not overlap, lie inside the region, and whose volumes add up
// exactly to the region's, cover it (the uncovered rest is open and of measure
// zero, hence empty).
//
// Only the axes where the domain has positive width count; along the others
// every box has width zero and the volume is that of the remaining axes.
#include <Eigen/Dense>

#include <utility>
#include <vector>

namespace asnde {

struct BoxRef {
  const Eigen::VectorXd* lo;
  const Eigen::VectorXd* hi;
};

struct VolumeTally {
  /// Per class: the exact sum of its boxes' volumes over the reference's, rounded
  /// to a double (toward zero).
  std::vector<double> fraction;
  /// Per class: whether its exact sum is zero.
  std::vector<bool> empty;
  /// The sign of (the sum over all classes) - (the reference's volume): 0 when
  /// they are equal exactly.
  int total_vs_reference = 0;
  /// The reference has volume zero along the counted axes.
  bool reference_empty = false;
};

/// Sums the volumes of `boxes` by class (`cls[i]` in [0, classes)) against the
/// volume of the union of `reference` boxes (which must not overlap), over the
/// coordinates in `axes`. Every coordinate must be finite.
VolumeTally tally_volumes(const std::vector<BoxRef>& reference, const std::vector<BoxRef>& boxes,
                          const std::vector<int>& cls, int classes, const std::vector<int>& axes);

/// The pairs of boxes whose interiors overlap over the coordinates in `axes` (a
/// sweep along the axis where the boxes are narrowest relative to `domain`);
/// at most `limit` pairs are listed, `count` gets them all.
std::vector<std::pair<std::size_t, std::size_t>> overlapping_boxes(const std::vector<BoxRef>& boxes,
                                                                   const std::vector<int>& axes,
                                                                   const Eigen::VectorXd& domain_width,
                                                                   std::size_t limit, std::size_t* count = nullptr);

}  // namespace asnde
