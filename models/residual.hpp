#pragma once
// The contraction residual of a model at one point z = (x, u, udot), in physical
// units, with exact forward-mode derivatives:
//
//   A = df/dx, B = df/du
//   Mdot = sum_i dM/dx_i f_i + sum_j dM/du_j udot_j
//   S = Mdot + A^T M + M A + 2 lambda M,        r = lambda_max(S)
//   b_u = ||M^{1/2} B||_2 = sqrt(lambda_max(B^T M B)),  b_w = ||M^{1/2} E||_2
//   rate = -lambda_max(M^{-1/2} (Mdot + A^T M + M A) M^{-1/2}) / 2
//        = the largest lambda with S <= 0 at z (a generalized eigenproblem in (T, M)).
//
// With `drop_dMdu_udot` the sum over j is left out of Mdot: the paper's ablation (iv),
// showing what a regularizer that omits the input-derivative term gets wrong.
#include <Eigen/Dense>

#include <string>
#include <vector>

#include "models/checkpoint.hpp"

namespace asnde {

/// Which nonlinear errors inside a network get a fresh symbol of their own in
/// the affine bounder (verify/affine_network.cpp): none (all go to the
/// remainder), the activations' (values), or also the products of slopes and
/// tangents (all, the default).
enum class FreshSymbols { kNone, kValues, kAll };

/// The affine bounder's settings (verify/affine_bounds.hpp). Data, not globals:
/// they travel in EvalOptions into every bound, and from VerifyConfig into the
/// state file and the certificate. Point evaluations ignore them.
struct BounderOptions {
  FreshSymbols fresh_symbols = FreshSymbols::kAll;
  /// How many fresh symbols a network's forms keep after each layer (the rest
  /// are folded into the remainders: zonotope order reduction). Default 2048
  /// (more than a paper-size network makes: 4 x 64 tanh layers with 3 tangents, 1028).
  int fresh_symbol_budget = 2048;
  /// Carry the networks' fresh symbols through the rest of the residual as long
  /// forms (verify/long_affine.hpp) instead of folding them into remainders at
  /// the networks' outputs. Default: true.
  bool carry_fresh_symbols = true;
  /// Keep the second-order terms of the box's (x, u) symbols as monomial
  /// symbols (affine_network.cpp). Default: true.
  bool second_order = true;
  /// Keep their third-order terms too, as cubic symbols, where the box has at
  /// most this many (x, u) coordinates (n + m), with second_order; 0: never.
  /// Default 6: cubic_count(n + m) symbols more per form (56 at n + m = 6),
  /// which pays on the small systems and would not on a 13-coordinate one (455).
  /// At most 8.
  int third_order_inputs = 6;
  /// For n > 2: carry the state's derivatives along the eigenvectors of S at
  /// the box's centre instead of along the coordinate axes, and bound S's
  /// eigenvalues in that frame (verify/box_forms.cpp). Default: true.
  bool eigen_frame = true;
  /// Whether a box of nu (x, u) coordinates gets cubic symbols.
  bool keeps_cubic(int nu) const { return second_order && nu > 0 && nu <= third_order_inputs; }
  /// Empty when the settings are valid; otherwise what is wrong (in the manner
  /// of Ceres' Solver::Options::IsValid).
  std::string invalid() const {
    if (fresh_symbol_budget < 1 || fresh_symbol_budget > (1 << 20))
      return "fresh_symbol_budget must be from 1 to 1048576, found " + std::to_string(fresh_symbol_budget);
    if (fresh_symbols != FreshSymbols::kNone && fresh_symbols != FreshSymbols::kValues &&
        fresh_symbols != FreshSymbols::kAll)
      return "fresh_symbols must be none, values or all";
    if (third_order_inputs < 0 || third_order_inputs > 8)
      return "third_order_inputs must be from 0 to 8, found " + std::to_string(third_order_inputs);
    return {};
  }
  bool operator==(const BounderOptions& o) const {
    return fresh_symbols == o.fresh_symbols && fresh_symbol_budget == o.fresh_symbol_budget &&
           carry_fresh_symbols == o.carry_fresh_symbols && second_order == o.second_order &&
           third_order_inputs == o.third_order_inputs && eigen_frame == o.eigen_frame;
  }
};
const char* fresh_symbols_name(FreshSymbols f);

struct EvalOptions {
  /// Drop sum_j dM/du_j udot_j from Mdot (ablation iv). Default: false.
  bool drop_dMdu_udot = false;
  /// The affine bounder's settings.
  BounderOptions bounder;
};

/// The matrices of the residual at one point, for any scalar type.
template <class Scalar>
struct ResidualParts {
  Vec<Scalar> f;                       ///< n
  Mat<Scalar> A, B;                    ///< n x n, n x m
  Mat<Scalar> M;                       ///< n x n (W = M^-1 for a dual metric kind)
  std::vector<Mat<Scalar>> dM_dx;      ///< n matrices n x n
  std::vector<Mat<Scalar>> dM_du;      ///< m matrices n x n
  Mat<Scalar> Mdot;                    ///< n x n
  Mat<Scalar> T;                       ///< Mdot + A^T M + M A (S without its rate term); dual: -Wdot + A W + W A^T
  Mat<Scalar> S;                       ///< T + 2 lambda M
  /// S is affine in udot: S = S(udot = 0) + udot_sign sum_j udot_j dM_du[j]
  /// (-1 for a dual metric, whose residual holds -Wdot).
  double udot_sign = 1.0;
};

/// f, A, B, M, dM, Mdot, T and S at (x, u, udot): the one body of the residual,
/// for double (the scalar path) and Dual (second derivatives for the search).
///
/// With a `frame` Q (n x n, invertible), the state's tangents are Q's columns
/// instead of the coordinate axes: A holds A Q (the vector field's derivatives
/// along Q's columns, each its own forward-mode tangent), and T and S hold
/// Q^T T Q and Q^T S Q, congruent to T and S; f, B, M, dM and Mdot stay in the
/// coordinates. The affine bounder uses it to carry the derivatives along the
/// centre's eigenvectors (verify/box_forms.cpp).
///
/// input_jacobian = false skips the vector field's derivatives along u (open
/// loop only; a closed loop's A needs them): B then holds the prior's B0 alone.
/// For bounds of S, which does not read B (the proven max r).
template <class Scalar>
void assemble_residual(const Model& model, const EvalOptions& options, const Vec<Scalar>& x, const Vec<Scalar>& u,
                       const Vec<Scalar>& udot, ResidualParts<Scalar>& out, const Eigen::MatrixXd* frame = nullptr,
                       bool input_jacobian = true);

/// Everything known about one point.
struct PointDetail : ResidualParts<double> {
  Eigen::VectorXd x, u, udot;
};

/// The scalar figures of one point (what the sampler aggregates).
struct PointSummary {
  double r = 0;               ///< lambda_max(S)
  double metric_eig_min = 0;  ///< lambda_min(M)
  double metric_eig_max = 0;  ///< lambda_max(M)
  double metric_cond = 0;     ///< lambda_max(M) / lambda_min(M)
  double b_u = 0;             ///< ||M^{1/2} B||_2 (0 when m = 0)
  double b_w = 0;             ///< ||M^{1/2} E||_2
  double rate = 0;            ///< the largest lambda the point supports
};

/// Evaluates the residual at points. Thread-safe (const); keeps a reference to the model.
class ResidualEvaluator {
 public:
  explicit ResidualEvaluator(const Model& model, EvalOptions options = {});

  const Model& model() const { return model_; }
  const EvalOptions& options() const { return options_; }

  /// Full detail at z = (x, u, udot).
  PointDetail detail(const Eigen::VectorXd& x, const Eigen::VectorXd& u, const Eigen::VectorXd& udot) const;
  /// Detail at a packed point z (n + 2m values).
  PointDetail detail(const double* z) const;

  /// The scalar figures of a detailed point.
  PointSummary summarize(const PointDetail& d) const;

  /// Summaries of `count` packed points, row-major (count x (n + 2m)), by the
  /// batched path (batched_residual.hpp): the block interface the sampler calls.
  void summarize_block(const double* z, std::size_t count, PointSummary* out) const;

 private:
  const Model& model_;
  EvalOptions options_;
};

/// lambda_max of a symmetric matrix (0 x 0: 0).
double lambda_max_sym(const Eigen::MatrixXd& S);

}  // namespace asnde
