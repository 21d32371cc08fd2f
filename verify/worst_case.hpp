#pragma once
// Worst-case search: the largest r = lambda_max(S(z)) over a box in z = (x, u, udot).
//
// Formulation (Ipopt, TNLP interface): maximize phi(z, v) = v^T S(z) v subject to
// v^T v = 1 and z in the box (contraction_objective.hpp); its optimum is
// max_z lambda_max(S(z)). Gradients are exact (forward mode); the Hessian is
// Ipopt's limited-memory quasi-Newton approximation.
//
// udot: S is affine in udot, so for fixed (x, u) lambda_max(S) is convex in udot
// and its maximum over the udot box is at a vertex. The search keeps udot as
// bounded variables (phi is linear in them, so their bounds go active), and
// every converged point is then polished over udot exactly: all 2^m vertices of
// the udot box are evaluated at the found (x, u) (m <= 12) and the best is kept.
//
// Multi-start: from the best points of a scrambled Sobol sample (spread apart),
// uniform random points and any given points; converged optima are deduplicated.
// NLopt adds global methods (DIRECT-L; MLSL with BOBYQA local steps) on r(z)
// itself, derivative-free, each optimum then polished by Ipopt. The default is
// the portfolio of all three: a local multi-start alone stops short on boxes with
// many basins (a trained PMSM model: Ipopt 2535.75, DIRECT-L 2627.81, MLSL
// 2627.91), and each method's own best is listed beside the overall one. Every reported r is re-evaluated with the plain point
// evaluation at the reported z: never a solver's internal value. The seed
// sample's best point is a candidate too, so the search is never beaten by the
// sample it starts from.
//
// Starts run in parallel in worker processes, not threads: MUMPS, Debian's only
// linear solver for Ipopt, is not thread-safe (coin-or/Ipopt#733). Each start is
// deterministic, so results are identical for any worker count (unless the time
// limit cuts a start short).
#include <Eigen/Dense>

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "models/checkpoint.hpp"
#include "models/residual.hpp"

namespace asnde {

struct SearchConfig {
  enum class Method { kPortfolio, kIpopt, kDirect, kMlsl };
  /// portfolio (default): NLopt MLSL and DIRECT-L and the Ipopt multi-start in one
  /// budget, the best of all kept; or one of them alone. NLopt results are polished
  /// by Ipopt. In the portfolio each NLopt run may use at most half of the time limit.
  Method method = Method::kPortfolio;
  /// Scrambled Sobol points evaluated to choose starts. Default: 16384.
  std::size_t seed_points = 16384;
  /// Starts from the best Sobol points (kept apart by 5% of the box). Default: 12.
  int top_starts = 12;
  /// Uniform random starts. Default: 4.
  int random_starts = 4;
  /// Further starts, each a point z = (x, u, udot) in the box.
  std::vector<Eigen::VectorXd> given_starts;
  /// Ipopt's convergence tolerance `tol`. Default: 1e-10.
  double tolerance = 1e-10;
  /// Ipopt's `max_iter` per start. Default: 500.
  int max_iterations = 500;
  /// Wall-clock limit of the whole search in seconds; 0 = none. Default: 0.
  double time_limit = 0;
  /// Seed of the Sobol scramble and the random starts. Default: 0.
  std::uint64_t seed = 0;
  /// Worker processes for the starts (and threads for the seed sample); 0 = all cores.
  int threads = 0;
  /// Search the domain box grown by this fraction of each side (the exterior
  /// shell's outer box); 0 = the domain box. Default: 0.
  double shell_delta = 0;
  /// NLopt's evaluation budget (methods direct and mlsl). Default: 20000.
  long nlopt_max_evals = 20000;
  /// Drop the dM/du udot term from Mdot (the paper's ablation iv). Default: false.
  bool drop_dMdu_udot = false;

  static const char* method_name(Method m);
};

/// One start and where it went.
struct StartResult {
  int index = 0;
  std::string origin;     ///< "sobol-top", "random", "given", "nlopt-direct", "nlopt-mlsl"
  Eigen::VectorXd z0;     ///< the start
  double r0 = 0;          ///< r at the start
  Eigen::VectorXd z;      ///< the converged point after the udot polish
  Eigen::VectorXd v;      ///< the top eigenvector of S(z)
  double r = 0;           ///< r(z), re-evaluated
  std::string status;     ///< Ipopt's (or NLopt's) return status
  int iterations = 0;
  long f_evals = 0, g_evals = 0;
  double wall_s = 0;
};

struct LocalMaximum {
  double r;
  Eigen::VectorXd z;
  int start;  ///< the start that found it (-1: the seed sample)
};

/// What one method of the search found by itself (SearchResult::methods).
struct MethodResult {
  std::string method;  ///< "ipopt", "mlsl", "direct", or "sample" (the seed sample's best point)
  double r_max = -std::numeric_limits<double>::infinity();  ///< re-evaluated, after the udot polish
  Eigen::VectorXd argmax;
  int starts = 0;      ///< its starts (0 for the sample)
  double wall_s = 0;   ///< summed over its starts (they may have run in parallel)
  long evals = 0;      ///< objective and gradient evaluations
};

struct SearchResult {
  SearchConfig config;
  Box box;                         ///< the box searched
  double r_max = 0;                ///< the best r found, re-evaluated
  Eigen::VectorXd argmax;          ///< its z
  Eigen::VectorXd eigvec;          ///< the top eigenvector of S there
  std::vector<LocalMaximum> maxima;  ///< distinct local maxima, best first
  std::vector<StartResult> starts;
  std::vector<MethodResult> methods;  ///< per method, in the order ipopt, mlsl, direct, sample
  double seed_r_max = 0;           ///< the best r of the seed sample
  bool on_boundary = false;        ///< the best point has an x or u coordinate on the box's boundary
  std::vector<std::string> active_bounds;  ///< e.g. "x1 = lo"; udot coordinates listed too
  int workers = 1;
  double wall_s = 0;
  std::string best_origin = "search";  ///< what found the best point: "search", or "proof" (adopt_best_point)
};

SearchResult worst_case_search(const Model& model, const SearchConfig& config);

/// Makes z the result's best point if r(z), re-evaluated, beats r_max (the proof
/// of max r, max_bound.hpp, may find a better one); `origin` records what found
/// it. Returns whether it did.
bool adopt_best_point(const Model& model, SearchResult& res, const Eigen::VectorXd& z, const std::string& origin);

/// Runs Ipopt's first-order derivative checker on the search problem at (z0, v0)
/// and returns what it printed ("No errors detected by derivative checker." when
/// the gradients agree with Ipopt's finite differences).
std::string ipopt_derivative_check(const Model& model, const Box& box, const Eigen::VectorXd& z0,
                                   const Eigen::VectorXd& v0, EvalOptions options = {});

}  // namespace asnde
