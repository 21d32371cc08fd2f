#pragma once
// Rigorous bounds of the extreme eigenvalues of a set of symmetric matrices given
// as forms: X(eps) + D, X affine in the symbols eps in [-1, 1]^K, |D_ab| <= e_ab.
// Three bounds of lambda_max over the set, all outward rounded:
//  * the Rayleigh quotient at the centre's top eigenvector (a lower bound);
//  * for n = 2, the direction search over the half circle (lambda_max_upper_2),
//    exact up to a small tolerance;
//  * for any n, the bound in the centre's eigenbasis (lambda_max_upper_rotated):
//    with Q the centre's computed eigenvectors, T = Q^T X Q is nearly diagonal;
//    upper bounds of its diagonal and of its off-diagonal magnitudes over the
//    set, entry by entry from the forms, make a matrix G with nonnegative
//    off-diagonal entries whose top eigenvalue bounds lambda_max(T), and
//    Ostrowski's theorem takes the bound back from T to X through the computed
//    Q's departure from orthogonality.
//    For a constant X it is X's top eigenvalue up to rounding; a small box's
//    first-order term is the Rayleigh range at the top eigenvector, the coupling
//    to the other eigenvectors second order (W_ab^2 over the eigenvalue gap).
#include <Eigen/Dense>

#include <limits>
#include <utility>
#include <vector>

#include "verify/long_affine.hpp"
#include "verify/residual_bounds.hpp"  // IMat

namespace asnde {

/// The top eigenvector of a symmetric matrix (e_0 when n = 1 or the solver
/// fails): a direction for Rayleigh bounds (any vector gives a sound bound).
Eigen::VectorXd top_eigenvector(const Eigen::MatrixXd& C);

/// An upper bound of ||Q^T Q - I||_F, in interval arithmetic (inf when Q is not
/// finite): Q^T Q's eigenvalues lie within it of 1.
double orthogonality_defect(const Eigen::MatrixXd& Q);

/// A symmetric matrix of long forms (upper triangle), laid out for quadratic
/// forms w^T S w: one column of coefficients per entry (i <= j), zero-padded.
struct QuadForms {
  Eigen::Index n = 0, K = 0;
  std::vector<std::pair<Eigen::Index, Eigen::Index>> entries;
  Eigen::MatrixXd coef;                 ///< K x P
  Eigen::VectorXd centre, rem, absum;  ///< per entry: c, e, sum_k |a_k| (rounded up)
  bool finite = true;
  double norm_bound = 0;       ///< >= ||S||_2 for every matrix of the set
  double deviation_bound = 0;  ///< n = 2: >= sqrt(((S00 - S11) / 2)^2 + S01^2) over the set
  double spread = 0;           ///< sum over the entries of their radii (coefficients and remainder)

  QuadForms() = default;
  explicit QuadForms(const Mat<LongAffine>& S);
  /// The layout of S + sum_q scale[q] D[q] (S at a udot vertex): bit for bit
  /// QuadForms(T) for T(i) = S(i), then T(i) += scale_into(D[q](i), scale[q]) for
  /// q = 0, 1, ... (LongAffine's operations, each one's rounding in the
  /// remainder), made on the upper triangle alone and without T.
  QuadForms(const Mat<LongAffine>& S, const std::vector<Mat<LongAffine>>& D, const double* scale);
  /// An interval matrix as forms without symbols: centre the midpoints, each
  /// remainder at least the entry's radius (the upper triangle is read).
  explicit QuadForms(const IMat& S);

  /// A cut: the set restricted to eps with sum_{k < h.size()} h_k eps_k <= tau.
  std::vector<double> cut_h;
  double cut_tau = 0;

  /// max over eps in the cube with h . eps <= tau of t . eps (first h.size()
  /// coordinates), bounded above by weak duality: for mu >= 0,
  /// t . eps = (t - mu h) . eps + mu h . eps <= sum_k |t_k - mu h_k| + mu tau;
  /// the least over mu in {0} and the breakpoints t_k / h_k > 0 (outward).
  double cut_max(const double* t) const;
  /// With a cut over the first d symbols and alpha (P entries, then scratch for
  /// 2 d): the largest t . eps and -t . eps over the cut part for t's first d
  /// components, t = coef^T alpha, and the magnitude sum of t's other components.
  void cut_extremes(double* alpha, Eigen::Index d, double& up_cut, double& lo_cut, double& fresh) const;
  /// Bounds of w^T S w over the set, for the doubles w (the symbols' cube and the
  /// remainders exactly; rounding bounded).
  void range(const double* w, double& lo, double& hi) const;
  /// Bounds of a^T S b over the set (restricted by the cut, if any).
  void bilinear_range(const double* a, const double* b, double& lo, double& hi) const;
  /// For the columns v_a of V: G_aa >= v_a^T X v_a and G_ab >= |v_a^T X v_b| over
  /// the set, bilinear_range's bounds for every pair (without a cut, from one
  /// matrix product).
  Eigen::MatrixXd rotated_bounds(const Eigen::MatrixXd& V) const;
  /// The centre matrix's top eigenvector (the lower bound's and the cut's direction).
  Eigen::VectorXd centre_direction() const;
  /// range() divided by ||w||^2: bounds of the Rayleigh quotient.
  void rayleigh(const double* w, double& lo, double& hi) const;
};

/// An upper bound of lambda_max over the set for n = 2, by the direction search;
/// with a finite stop_above only refined while it could come out at or below it.
double lambda_max_upper_2(const QuadForms& Q, double stop_above);
/// A lower bound of lambda_max over the set: the Rayleigh quotient at the centre
/// matrix's top eigenvector, at its least over the set.
double lambda_max_lower_long(const QuadForms& Q);

/// An upper bound of lambda_max(X) for every symmetric X with T = Q^T X Q,
/// T_aa <= G_aa and |T_ab| <= G_ab (a != b), Q any nonsingular matrix (here the
/// computed eigenvectors of a centre); +inf when Q is too far from orthogonal.
double eigenbasis_upper(const Eigen::MatrixXd& Q, const Eigen::MatrixXd& G);
/// The bound in the centre's eigenbasis over the set (restricted by the cut, if any).
double lambda_max_upper_rotated(const QuadForms& F);
/// An upper bound of lambda_max over the set (no cut) by enumerating the
/// vertices of its up to max_symbols most influential symbols among the first
/// d (the input symbols), each vertex bounded in its own eigenbasis with every
/// other symbol and the remainders as a perturbation (the kept_symbols
/// heaviest as symbols, the rest folded into remainders); +inf where it fails.
/// With a finite stop_above it gives up early: +inf when some vertex's own top
/// eigenvalue is above it (no bound can come out below), otherwise the first
/// bound above it. 2^max_symbols eigen-decompositions of an n x n matrix.
double lambda_max_upper_vertices(const QuadForms& F, Eigen::Index d, int max_symbols,
                                 double stop_above = std::numeric_limits<double>::infinity(), int kept_symbols = 32);

}  // namespace asnde
