#pragma once
// The affine bounder (bounder 3 of the verifier): the residual over a box of
// z = (x, u, udot) as affine forms of the box's n + 2m input symbols
// (verify/affine.hpp), carried exactly through every affine layer of both
// networks, their forward-mode Jacobian tangents, the metric factor,
// M = L L^T + eps I, dM, Mdot and S, with rigorous remainders for everything
// nonlinear and for rounding. The same code that evaluates the residual at a
// point (models/residual_impl.hpp) runs on the forms. Inside each network the
// forms also carry a fresh symbol per nonlinear error (verify/affine_network.cpp),
// so that those errors pass through the later layers with their signs.
//
// From the forms to eigenvalue bounds. S(z) = S_lin(eps) + D with S_lin affine in
// eps in [-1, 1]^d and |D_ab| <= e_ab. lambda_max is convex on symmetric matrices,
// so lambda_max(S_lin(eps)) is largest at a vertex of the eps-cube, and
// lambda_max(S_lin + D) <= lambda_max(S_lin) + ||D||_2 <= ... + max_a sum_b e_ab.
// Hence (d <= kMaxVertexSymbols; otherwise the entries' ranges are used)
//   r_upper = max over the 2^d vertices of an outward bound of lambda_max(S_lin(v))
//             + max row sum of e.
// Each vertex matrix is evaluated in interval arithmetic and bounded by
// lambda_max_bounds (exact for n <= 2); for n > 2 the set is also bounded in its
// centre's eigenbasis (verify/eigen_bounds.hpp), which is the tighter unless the
// box is wide. A lower bound, for the violated verdict:
// for the top eigenvector w of the centre matrix, lambda_max(S(z)) >= w^T S(z) w / w^T w
// for every z, and w^T S(z) w is affine in eps plus a remainder; its minimum over
// the cube is the centre value minus the coefficient magnitudes.
// The metric's extreme eigenvalues (lambda_min concave, lambda_max convex) and
// lambda_max(B^T M B), lambda_max(E^T M E) are bounded at the vertices the same way.
#include <Eigen/Dense>

#include <limits>
#include <vector>

#include "models/checkpoint.hpp"
#include "models/residual.hpp"
#include "verify/affine.hpp"
#include "verify/box_bounds.hpp"
#include "verify/long_affine.hpp"

namespace asnde {

/// The bounder's settings (FreshSymbols, BounderOptions) are in
/// models/residual.hpp and travel in EvalOptions::bounder.

/// The settings the networks' forward passes on forms read, for the duration of
/// a scope, on this thread (the pass is reached through Network::forward, which
/// takes no options): set by affine_residual and LongBoxForms from their
/// EvalOptions. Outside any scope the defaults apply.
class ScopedBounderOptions {
 public:
  explicit ScopedBounderOptions(const BounderOptions& o);
  ~ScopedBounderOptions();
  ScopedBounderOptions(const ScopedBounderOptions&) = delete;
  ScopedBounderOptions& operator=(const ScopedBounderOptions&) = delete;
  /// The settings in force on this thread.
  static const BounderOptions& current();

 private:
  const BounderOptions* previous_;
};

/// Vertex enumeration is used up to this many active symbols (2^10 vertices).
constexpr int kMaxVertexSymbols = 10;
/// For n > 2, the upper bound of lambda_max over long forms enumerates the
/// vertices of this many of the input symbols, the most influential
/// (lambda_max_upper_vertices, verify/eigen_bounds.hpp), where the centre's
/// eigenbasis does not decide.
constexpr int kEigenVertexSymbols = 6;
/// Its work cap, in multiply-adds per call: the other symbols are kept as
/// symbols (their signs cancel along each vertex's eigenvectors) as far as it
/// allows and folded into the entries' remainders beyond. All of a 4-state
/// model's (2456 symbols, 64 vertices, 10 entries: 1.6e7); about 250 of a
/// 10-state one's.
constexpr double kEigenVertexWork = 5e7;

/// The residual's forms over the box [lo, hi] of z = (x, u, udot).
ResidualParts<Affine> affine_residual(const Model& model, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                                      EvalOptions options = {});

/// Bounds of lambda_max over the set { S_lin(eps) + D } of a symmetric matrix of forms
/// (the upper triangle is read).
void affine_lambda_max_bounds(const Mat<Affine>& S, double& lower, double& upper);
/// A lower bound of lambda_min over the same set.
double affine_lambda_min_lower(const Mat<Affine>& S);

/// Everything the branch and bound needs from the affine bounder for one box.
BoxBounds affine_box_bounds(const Model& model, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                            EvalOptions options = {});
/// The same from the residual's forms.
BoxBounds affine_box_bounds_from(const Model& model, const ResidualParts<Affine>& parts);


/// The residual's long forms over the box [lo, hi] (fresh symbols carried); with
/// a frame Q, A, T and S in it; without input_jacobian B is the prior's alone
/// (assemble_residual).
ResidualParts<LongAffine> long_affine_residual(const Model& model, const Eigen::VectorXd& lo,
                                               const Eigen::VectorXd& hi, EvalOptions options = {},
                                               const Eigen::MatrixXd* frame = nullptr, bool input_jacobian = true);
/// Bounds of lambda_max over the set of a symmetric matrix of long forms: the
/// lower bound from the Rayleigh quotient at the centre's top eigenvector; the
/// upper bound for n <= 2 exact over the symbols' cube up to a small tolerance
/// (angle refinement), for n > 2 in the centre's eigenbasis (or, where that
/// fails, from the short forms over the first `short_symbols` symbols).
/// With vertex_stop_above > -inf, for n > 2 the input symbols' vertices refine
/// the upper bound while it could come out at or below it (long_lambda_max_upper).
void long_lambda_max_bounds(const Mat<LongAffine>& S, int short_symbols, double& lower, double& upper,
                            double vertex_stop_above = -std::numeric_limits<double>::infinity());
double long_lambda_min_lower(const Mat<LongAffine>& S, int short_symbols);
/// Everything the branch and bound needs, from the long forms (udot carried as a symbol).
BoxBounds long_affine_box_bounds_from(const Model& model, const ResidualParts<LongAffine>& parts);
/// Up to this many inputs, udot is not a symbol: S is bounded at each of the 2^m
/// vertices of the udot box (S is affine in udot) from one evaluation of the networks.
constexpr int kMaxUdotVertexInputs = 4;
/// The branch and bound's bounder on long forms, with udot at the vertices; also the
/// splitter's score per coordinate (width x sensitivity) if asked.
///
/// With pieces.out, an undecided box is also cut along one udot coordinate (the
/// one S is most sensitive to) into consecutive pieces, each with its own bounds
/// from the same evaluation of the networks: S is affine in udot, so a piece is
/// bounded at its own vertices, exactly as this function bounds the piece as a
/// box. Bisection to an eighth of the range where undecided, no piece narrower
/// than pieces.min_width (per coordinate of z). Left empty when the box is decided
/// or no piece is.
BoxBounds long_affine_box_bounds(const Model& model, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                                 EvalOptions options = {}, Eigen::VectorXd* split_score = nullptr,
                                 UdotPieceRequest pieces = {});
/// The carried affine bounder's forms over one box [lo, hi]: S, or, with udot at
/// the vertices, S without its dM/du udot term and dM/du, with the metric's. From
/// one evaluation of the networks they bound the box and, restricted, any sub-box
/// of it: the box's input symbol eps_k, restricted to the sub-interval that holds
/// the sub-box's coordinate k, is eps_k = mid + half eta with eta in [-1, 1], so a
/// form's coefficient a_k becomes a_k half and its centre gains a_k mid (rounding
/// to its remainder). The fresh symbols and remainders keep their whole-box size,
/// so a sub-box's bounds from these forms are looser than its own evaluation
/// would give by about the nonlinear part, and they cost no network evaluation.
/// A half-space cut of an undecided box, in the input symbols of the box whose
/// forms made it (eps_k = (z_k - c_k) / r_k, Affine::symbol's centre and radius
/// over forms_lo, forms_hi): at every point of that box with
/// h . eps <= certified_below, lambda_max(S) <= 0 (certified), and at every
/// point with h . eps >= violated_above, lambda_max(S) > 0 (violated).
/// -inf / +inf: no such part. h is the direction in which r grows (the Rayleigh
/// quotient's coefficients), so the two parts lie on either side of the surface
/// r = 0 that such a box straddles. Two kinds, told apart by h's length:
///  * joint (n + 2m symbols, the default): a plane in (x, u, udot). With udot at
///    the vertices, S = S0 + sum_j (c_j + r_j eta_j) dM/du_j over the forms box's
///    udot range, the products eta_j eps_k as symbols of their own;
///  * sliced (n + m symbols): a plane in (x, u) that holds for every udot of the
///    forms box's range (udot at that range's vertices).
struct FormsCut {
  Eigen::VectorXd forms_lo, forms_hi;
  std::vector<double> h;  ///< over the n + 2m or n + m first symbols; empty: no cut
  double certified_below = -std::numeric_limits<double>::infinity();
  double violated_above = std::numeric_limits<double>::infinity();
  bool any() const { return certified_below > -std::numeric_limits<double>::infinity() ||
                            violated_above < std::numeric_limits<double>::infinity(); }
};

/// The cuts of one box: one over the whole box, or one per slice of its udot
/// range (the slices' udot ranges do not overlap; their (x, u) are the box's).
using CutSlices = std::vector<FormsCut>;

/// A lower bound of the fraction of [0, 1]^d where a . y <= b: the closed form
/// over the cube's vertices in interval arithmetic, with coefficients below 1e-3
/// of the largest, and all but the 12 largest, taken at their worst.
double halfspace_fraction(const std::vector<double>& a, double b);
/// The shares of the box [lo, hi] (inside the cut's forms box; over its (x, u)
/// coordinates) in the cut's certified and violated parts.
void cut_shares(const FormsCut& cut, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, double& certified,
                double& violated);
/// The shares of the box [lo, hi] ((x, u) inside the cuts' forms boxes) in the
/// slices' parts: each slice's shares (the violated one at most 1 minus the
/// certified one) times the share of the box's udot range in the slice's,
/// reduced by a relative 1e-12, summed.
void cut_shares(const CutSlices& cuts, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, double& certified,
                double& violated);
/// The share of the box [lo, hi]'s udot range (coordinates from `first` on) in
/// [flo, fhi]'s (a degenerate coordinate counts 1 inside, 0 outside), rounded
/// down by a relative 1e-12.
double udot_overlap(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, const Eigen::VectorXd& flo,
                    const Eigen::VectorXd& fhi, Eigen::Index first);

/// r's bounds of Q^T S Q taken back to S (LongBoxForms' frame Q, delta >=
/// ||Q^T Q - I||_F, delta < 1): by Ostrowski, lambda_max(Q^T S Q) = theta
/// lambda_max(S) with theta in [1 - delta, 1 + delta]; signs are kept.
void frame_to_coordinates(BoxBounds& b, double delta);

/// How far any bound made from a box's forms restricted to a sub-box can go
/// (LongBoxForms::limiter): r_upper no lower than upper_floor, r_lower no higher
/// than lower_ceiling, both in S's coordinates. Every such bound holds for every
/// value the forms' symbols may take; the limits are the values at a few choices
/// of them: the sub-box's centre (the input symbols and their monomials fixed
/// there), udot at each vertex of the sub-box, and for upper_floor the other
/// symbols and the remainder of one diagonal entry of S set against a verdict
/// (e_i^T S e_i), for lower_ceiling all of them 0 (lambda_max of the centre
/// matrix). Plain floating point: a heuristic that spares the restrictions that
/// cannot decide a sub-box, never a bound itself.
class SubBoxLimiter {
 public:
  struct Limits {
    double upper_floor = -std::numeric_limits<double>::infinity();
    double lower_ceiling = std::numeric_limits<double>::infinity();
    /// The margin for the limits' own rounding, far above it.
    double margin = 0;
    /// False where no restriction can decide the sub-box: upper_floor above the
    /// margin and lower_ceiling below minus the margin.
    bool may_decide = true;
  };
  Limits limits(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) const;

 private:
  friend class LongBoxForms;
  int n_ = 0, m_ = 0, d_ = 0;
  bool vertices_ = false, usable_ = false;
  double udot_sign_ = 1, frame_delta_ = 0;
  bool frame_ = false;
  /// The box's input symbols: x_k = centre_k + radius_k eps_k (radius 0: none).
  std::vector<double> centre_, radius_;
  LongMonomials monomials_;
  /// Per entry (i <= j, row-major) and form (S, then each dM/du_j): the centre and
  /// the coefficients of the symbols fixed by the point ([0, d), then the
  /// monomial block), `width` numbers each.
  std::size_t width_ = 0;
  std::vector<double> fixed_;
  /// Per diagonal entry: the other symbols of S at their signs plus its remainder,
  /// and per udot_j, dM/du_j's other symbols at those signs and its remainder.
  std::vector<double> rest_, rest_du_, e_du_;
};

/// One evaluation of the residual's long forms over a box (verify/box_forms.cpp,
/// cuts in verify/cuts.cpp). For n > 2 (BounderOptions::eigen_frame) the forms
/// are made in the frame of S's eigenvectors at the box's centre, and every r
/// bound is taken back to S's coordinates.
class LongBoxForms {
 public:
  /// What the forms are made for: everything bounds() gives, or r's bounds
  /// alone (r_upper_only, sub_box_bounds, the cuts): then the vector field's
  /// derivatives along u, which only B and the gain b_u read, are not made, and
  /// bounds() refuses.
  enum class Use { kAll, kROnly };
  LongBoxForms(const Model& model, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, EvalOptions options = {},
               Use use = Use::kAll);
  /// The bounds over the box (what long_affine_box_bounds returns).
  BoxBounds bounds(Eigen::VectorXd* split_score = nullptr, UdotPieceRequest pieces = {}) const;
  /// r's upper bound alone, as bounds() gives it, and bounds()' split score;
  /// everything else is left unbounded (r >= -inf, lambda_min(M) >= -inf, the
  /// upper ends +inf). The metric's and gains' bounds cost as much as an eighth
  /// of a box, the lower bound's Rayleigh ranges a few percent; for the proven
  /// max of r.
  BoxBounds r_upper_only(Eigen::VectorXd* split_score = nullptr) const;
  /// r's bounds over the sub-box [lo, hi] from the forms restricted to it; the
  /// metric's and the gains' bounds are `inherited`'s (the box's hold on it).
  /// The upper bound is refined only while it could still certify, and not
  /// computed where the lower bound proves a violation (inherited's kept). If
  /// asked, `linear` receives S's sensitivity per coordinate (the magnitudes of
  /// its coefficients of the input symbols over the sub-box, summed over the
  /// entries) and `nonlinear` the part that restricting does not shrink (the
  /// fresh symbols' and the remainders' magnitudes).
  BoxBounds sub_box_bounds(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, const BoxBounds& inherited,
                           Eigen::VectorXd* linear = nullptr, double* nonlinear = nullptr,
                           UdotPieceRequest pieces = {}) const;
  /// What the forms restricted to sub-boxes can decide (SubBoxLimiter).
  SubBoxLimiter limiter() const;
  /// The box's cut (n >= 2; for n = 1 empty): h from the Rayleigh quotient at the
  /// centre's top eigenvector, the thresholds by six steps of false position
  /// from a quarter of h . eps's range, steered by the box's bounds r_upper and
  /// r_lower if given (they only steer the search).
  /// With `joint` (and udot at the vertices) a joint cut, else a sliced one.
  FormsCut cut(double r_upper = std::numeric_limits<double>::quiet_NaN(),
               double r_lower = std::numeric_limits<double>::quiet_NaN(), bool joint = false) const;
  /// The cut of the udot piece [lo, hi] of the box ((x, u) the box's, udot inside
  /// its range; with udot at the vertices): the forms over the piece are these,
  /// since the networks do not see udot, so the cut is the one the piece's own
  /// forms make, and its forms box is the piece.
  FormsCut piece_cut(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                     double r_upper = std::numeric_limits<double>::quiet_NaN(),
                     double r_lower = std::numeric_limits<double>::quiet_NaN(), bool joint = false) const;
  /// The cuts of `slices` equal slices of the udot piece [lo, hi]'s range along
  /// its widest udot coordinate (relative to `domain_width`), each piece_cut's;
  /// those that cut nothing are left out. Without udot at the vertices, or with
  /// one slice, the piece's own sliced cut; with 0 slices its joint cut.
  CutSlices slice_cuts(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, int slices,
                       const Eigen::VectorXd& domain_width,
                       double r_upper = std::numeric_limits<double>::quiet_NaN(),
                       double r_lower = std::numeric_limits<double>::quiet_NaN()) const;
  /// Whether these forms (over the cut's forms box) prove the cut's parts.
  bool confirms(const FormsCut& cut) const;
  const Eigen::VectorXd& lo() const { return lo_; }
  const Eigen::VectorXd& hi() const { return hi_; }

 private:
  /// r's bounds from the forms, in the frame, taken back to S (Ostrowski).
  void to_coordinates(BoxBounds& b) const;
  /// r's bounds over the box (and the udot pieces, if asked) into b, in S's coordinates.
  /// upper_only: r_lower is not computed (see r_upper_only).
  void r_into(BoxBounds& b, Eigen::VectorXd* split_score, UdotPieceRequest pieces, bool upper_only) const;

  const Model& model_;
  Eigen::VectorXd lo_, hi_;
  bool vertices_;
  Use use_;
  /// The frame of p_'s A, T, S and dM_du (BounderOptions::eigen_frame, n > 2):
  /// S's eigenvectors at the box's centre; empty: the coordinates.
  Eigen::MatrixXd frame_;
  double frame_delta_ = 0;  ///< >= ||frame_^T frame_ - I||_F
  ResidualParts<LongAffine> p_;
  LongMonomials monomials_;  ///< where p_ holds the (x, u) monomials (long_affine_residual's)
};
/// x with the symbols k < mid.size() restricted: eps_k = mid_k + half_k eta_k.
/// With `monomials`, the monomial symbols of the first monomials.nu symbols are
/// restricted too (exactly, into the eta_k and the eta's own monomials).
LongAffine restricted(const LongAffine& x, const std::vector<double>& mid, const std::vector<double>& half,
                      const LongMonomials& monomials = {});

/// Per (x, u) coordinate, how much one unit of its width feeds the networks'
/// nonlinear errors: the sum over the networks that read it (vector field,
/// metric, controller) of its first layer's column |W_:k|_1 / input_std_k, i.e.
/// how far the first pre-activations move per unit; for an ONNX graph, whose
/// first layer is not known, one over the domain's width. Zero weights
/// everywhere (no network) become one over the domain's widths. A splitter's
/// heuristic only: it chooses which axis is halved, never a verdict.
Eigen::VectorXd nonlinear_axis_weights(const Model& model);

/// The splitter's score from per-coordinate sensitivities s and the nonlinear
/// part rem of S: rem is shared among the first nu coordinates (x, u) by their
/// widths in the networks' own units, width_k x weights_k (nonlinear_axis_weights;
/// it shrinks when they are split, not when udot is). Empty when not finite.
Eigen::VectorXd finish_split_score(Eigen::VectorXd s, double rem, const Eigen::VectorXd& lo,
                                   const Eigen::VectorXd& hi, Eigen::Index nu, const Eigen::VectorXd& weights);

}  // namespace asnde
