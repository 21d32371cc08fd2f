#pragma once
// Proving claimed bounds over a box again, from its coordinates alone: what
// recheck does for every leaf of a certificate and resume for every leaf and
// queued box of a state file.
//
// The box is bounded with both bounders (affine with carried symbols, then
// interval), then with the folded affine bounder, then, when a forms box that
// holds it is given, from that box's forms restricted to it. Where these leave a
// claim unproven, the box is halved along its widest coordinate (relative to the
// domain) up to `depth` levels and every part must prove it: each part's bounds
// hold on the part, so the claim holds on their union. Sound whatever the claims
// are; only the effort is bounded.
#include <Eigen/Dense>

#include <limits>
#include <string>

#include "models/checkpoint.hpp"
#include "models/residual.hpp"
#include "verify/affine_bounds.hpp"
#include "verify/box_bounds.hpp"

namespace asnde {

/// What the bounds over a box are claimed to be (every limit at every point).
struct BoundClaims {
  static constexpr double kInf = std::numeric_limits<double>::infinity();
  double r_upper = kInf;        ///< lambda_max(S) <= r_upper
  double r_lower = -kInf;       ///< lambda_max(S) >= r_lower (> with r_lower_strict)
  bool r_lower_strict = false;
  double eig_min = -kInf;       ///< lambda_min(M) >= eig_min
  double eig_max = kInf;        ///< lambda_max(M) <= eig_max
  double b_u = kInf, b_w = kInf;  ///< ||M^{1/2} B||, ||M^{1/2} E|| <= these
  /// The claims a proven BoxBounds makes (r_lower not strict).
  static BoundClaims of(const BoxBounds& b);
};

enum ClaimBit : unsigned { kClaimRUpper = 1, kClaimRLower = 2, kClaimEigMin = 4, kClaimEigMax = 8, kClaimBu = 16, kClaimBw = 32 };

/// The claims that `b` does not prove (a bit mask of ClaimBit). NaN proves nothing.
unsigned unmet_claims(const BoxBounds& b, const BoundClaims& c);
/// "r_upper, metric_eig_min_lower", ...: the names of the bits in `mask`.
std::string claim_names(unsigned mask);

/// The bounds over [lo, hi] (no subdivision), the bounders tried in turn until
/// `claims` hold (or all were tried).
BoxBounds bound_again(const Model& model, const Box& domain, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                      const Eigen::VectorXd& forms_lo, const Eigen::VectorXd& forms_hi, EvalOptions options,
                      const BoundClaims& claims);

/// Proves `claims` over [lo, hi] (inside `domain`), using the forms of
/// [forms_lo, forms_hi] where given (size 0: none; used only when it holds the
/// box and lies in the domain). Returns the bits left unproven (those of the
/// first part that could not be proven; an r claim refuted at a part's centre
/// is not subdivided further).
unsigned prove_claims(const Model& model, const Box& domain, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                      const Eigen::VectorXd& forms_lo, const Eigen::VectorXd& forms_hi, EvalOptions options,
                      const BoundClaims& claims, int depth);

/// Whether an undecided box's cut slices are proven again: each slice's forms box
/// lies in the domain and holds the box's (x, u) (a joint cut's: the whole box,
/// and it is the only slice), proves both parts, and no two slices share volume
/// of the box (some udot coordinate of positive width along which their ranges
/// share no interior). Needs the affine bounder.
bool confirm_cut_slices(const Model& model, const Box& domain, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                        const CutSlices& cuts, EvalOptions options);

}  // namespace asnde
