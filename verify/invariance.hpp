#pragma once
// Forward invariance of the domain box, the premise of the ISS theorem: a
// trajectory that starts in X stays in X for every input u(t) in U when, on each
// face of X, the vector field does not point outward (Nagumo's condition for a
// box: f_i(x, u) <= 0 where x_i = hi_i and f_i(x, u) >= 0 where x_i = lo_i, for all
// u in U and all x of the face).
//
// Each of the 2n faces is checked in two ways, kept apart in the result:
//  * sampled: scrambled Sobol points on the face, the largest outward component
//    s f_i (s = +1 on the upper face, -1 on the lower) found - evidence;
//  * proven: branch and bound over the face's (x, u) box with the verifier's
//    bounders (affine forms where the model fits them, outward-rounded intervals
//    always, the smaller upper bound taken), proving s f_i <= 0 on the whole
//    face (inward), or s f_i > 0 at a point by an interval evaluation at that
//    point (outward: the face refutes invariance), or neither within the budget.
// udot does not enter f; it is held at the domain's lower corner.
#include <Eigen/Dense>

#include <cstdint>
#include <string>
#include <vector>

#include "models/checkpoint.hpp"

namespace asnde {

struct InvarianceConfig {
  /// Sobol points per face. Default: 4096.
  std::size_t samples_per_face = 4096;
  /// Boxes bounded per face before giving up. Default: 4000.
  std::size_t max_boxes_per_face = 4000;
  /// Wall-clock limit for all faces together, seconds; 0 = none. Default: 20.
  double time_limit = 20;
  /// Seed of the Sobol scramble. Default: 0.
  std::uint64_t seed = 0;
};

struct FaceCheck {
  int axis = 0;        ///< the state coordinate x_axis held at a bound
  bool upper = false;  ///< x_axis = hi (outward normal +e_axis) or lo (-e_axis)
  /// "inward" (proven on the whole face), "outward" (proven at a point), "undecided".
  std::string verdict = "undecided";
  double sampled_max_outward = 0;    ///< max over the samples of s f_axis
  Eigen::VectorXd sampled_argmax;    ///< (x, u) of it
  double proven_max_outward_upper = 0;  ///< s f_axis <= this on the whole face (proven)
  Eigen::VectorXd outward_point;     ///< (x, u) where s f_axis > 0 is proven ("outward")
  double outward_lower = 0;          ///< proven lower bound of s f_axis there
  double undecided_fraction = 0;     ///< of the face's (x, u) volume
  std::size_t boxes = 0;
};

struct InvarianceResult {
  InvarianceConfig config;
  /// "proven" (every face inward), "refuted" (a face proven outward somewhere),
  /// "undecided".
  std::string verdict = "undecided";
  bool sampled_inward = false;  ///< no sample on any face pointed outward
  std::vector<FaceCheck> faces;
  double wall_s = 0;
};

InvarianceResult check_forward_invariance(const Model& model, const InvarianceConfig& config = {});

}  // namespace asnde
