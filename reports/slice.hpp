#pragma once
// r = lambda_max(S) over a 2-D slice of z = (x, u, udot): two coordinates on a
// grid over the domain, the others fixed; with the verifier's leaf boxes that
// meet the slice, projected onto it, for the heatmap figures. The grid values are
// point evaluations (evidence); the rectangles are the verifier's proven verdicts.
#include <Eigen/Dense>

#include <string>
#include <vector>

#include "models/checkpoint.hpp"
#include "verify/branch_and_bound.hpp"

namespace asnde {

struct SliceConfig {
  /// The two z coordinates on the axes (0-based into z = (x, u, udot)). Default: x1, x2
  /// (x1, u1 when n = 1).
  int axis_a = 0, axis_b = 1;
  /// The other coordinates' values; empty = the domain box's centre.
  Eigen::VectorXd fixed;
  /// Grid cells per axis. Default: 64.
  int resolution = 64;
};

struct SliceRect {
  double a_lo, a_hi, b_lo, b_hi;
  Verdict verdict;
};

struct Slice {
  SliceConfig config;
  std::string name_a, name_b;
  double a_lo = 0, a_hi = 1, b_lo = 0, b_hi = 1;
  Eigen::VectorXd fixed;           ///< the full z of the slice (the axes' entries unused)
  /// r at the cell centres: r(i, j) at a = a_lo + (i + 1/2) da, b = b_lo + (j + 1/2) db.
  Eigen::MatrixXd r;
  std::vector<SliceRect> rects;    ///< leaf boxes meeting the slice (certified and violated only), merged
};

/// Joins rectangles of the same verdict that share a whole edge, until none do:
/// the same union with far fewer rectangles.
void merge_slice_rects(std::vector<SliceRect>& rects);

/// "x1", "u2", "udot1" for a 0-based z coordinate.
std::string coordinate_name(const Model& model, int k);
/// The z index of a coordinate name, or -1.
int coordinate_index(const Model& model, const std::string& name);

/// Validates the config against the model (throws InputError naming `flag`).
void check_slice_config(const Model& model, const SliceConfig& config, const std::string& flag);

Slice compute_slice(const Model& model, const SliceConfig& config, const VerifyResult* verify, bool drop_dMdu_udot);

}  // namespace asnde
