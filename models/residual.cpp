#include "models/residual.hpp"
#include "models/residual_impl.hpp"

#include "models/batched_residual.hpp"
#include "models/dual.hpp"

#include <cmath>

namespace asnde {

ResidualEvaluator::ResidualEvaluator(const Model& model, EvalOptions options) : model_(model), options_(options) {}

double lambda_max_sym(const Eigen::MatrixXd& S) {
  if (S.size() == 0) return 0.0;
  if (S.rows() == 1) return S(0, 0);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(S, Eigen::EigenvaluesOnly);
  return es.eigenvalues()[S.rows() - 1];
}

PointDetail ResidualEvaluator::detail(const double* z) const {
  const int n = model_.n, m = model_.m;
  return detail(Eigen::Map<const Eigen::VectorXd>(z, n), Eigen::Map<const Eigen::VectorXd>(z + n, m),
                Eigen::Map<const Eigen::VectorXd>(z + n + m, m));
}

template void assemble_residual<double>(const Model&, const EvalOptions&, const Vec<double>&, const Vec<double>&,
                                        const Vec<double>&, ResidualParts<double>&,
                                        const Eigen::MatrixXd*, bool);
template void assemble_residual<Dual>(const Model&, const EvalOptions&, const Vec<Dual>&, const Vec<Dual>&,
                                      const Vec<Dual>&, ResidualParts<Dual>&,
                                      const Eigen::MatrixXd*, bool);

PointDetail ResidualEvaluator::detail(const Eigen::VectorXd& x, const Eigen::VectorXd& u,
                                      const Eigen::VectorXd& udot) const {
  PointDetail d;
  d.x = x;
  d.u = u;
  d.udot = udot;
  assemble_residual<double>(model_, options_, x, u, udot, d);
  return d;
}

PointSummary ResidualEvaluator::summarize(const PointDetail& d) const {
  PointSummary s;
  const int n = model_.n;
  s.r = lambda_max_sym(d.S);

  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> em(d.M, Eigen::EigenvaluesOnly);
  if (model_.metric.is_dual()) {
    // d.M is W = M^-1: M's eigenvalues are W's reciprocals, and
    // ||M^{1/2} B||^2 = lambda_max(B^T W^-1 B).
    s.metric_eig_min = 1.0 / em.eigenvalues()[n - 1];
    s.metric_eig_max = 1.0 / em.eigenvalues()[0];
    const Eigen::LLT<Eigen::MatrixXd> llt(d.M);
    auto gain = [&](const Eigen::MatrixXd& G) {
      const Eigen::MatrixXd H = llt.matrixL().solve(G);  // L^-1 G, with W = L L^T
      return std::sqrt(std::max(0.0, lambda_max_sym(H.transpose() * H)));
    };
    if (model_.m > 0) s.b_u = gain(d.B);
    s.b_w = gain(model_.E);
  } else {
    s.metric_eig_min = em.eigenvalues()[0];
    s.metric_eig_max = em.eigenvalues()[n - 1];
    if (model_.m > 0) s.b_u = std::sqrt(std::max(0.0, lambda_max_sym(d.B.transpose() * d.M * d.B)));
    s.b_w = std::sqrt(std::max(0.0, lambda_max_sym(model_.E.transpose() * d.M * model_.E)));
  }
  s.metric_cond = s.metric_eig_max / s.metric_eig_min;

  // rate: eigenvalues of M^{-1} T, via the symmetric-definite pencil (T, M)
  // (for a dual metric (T_W, W): S_W = T_W + 2 lambda W <= 0 for the same lambdas).
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> eg(d.T, d.M, Eigen::EigenvaluesOnly | Eigen::Ax_lBx);
  s.rate = -eg.eigenvalues()[n - 1] / 2.0;
  return s;
}

void ResidualEvaluator::summarize_block(const double* z, std::size_t count, PointSummary* out) const {
  BatchedResidual(model_, options_).evaluate(z, count, out);
}

}  // namespace asnde
