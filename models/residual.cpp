#include "models/residual.hpp"

#include "models/batched_residual.hpp"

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

PointDetail ResidualEvaluator::detail(const Eigen::VectorXd& x, const Eigen::VectorXd& u,
                                      const Eigen::VectorXd& udot) const {
  const int n = model_.n, m = model_.m;
  const VectorField& vf = model_.f;
  PointDetail d;
  d.x = x;
  d.u = u;
  d.udot = udot;

  // f, A, B: the prior plus the network's Jacobian over the inputs it reads.
  d.f = vf.A0 * x + vf.B0 * u + vf.c;
  d.A = vf.A0;
  d.B = vf.B0;
  if (!vf.net.empty()) {
    Eigen::VectorXd y;
    Eigen::MatrixXd J;
    vf.net.value_and_jacobian<double>(network_input<double>(vf.net, x, u), y, J);
    d.f += y;
    d.A += J.leftCols(n);
    if (vf.net.reads_u()) d.B += J.rightCols(m);
  }

  // M and its partial derivatives along each coordinate of (x, u).
  std::vector<Eigen::MatrixXd> dM;
  model_.metric.forward<double>(x, u, Eigen::MatrixXd::Identity(n + m, n + m), d.M, dM);
  d.dM_dx.assign(dM.begin(), dM.begin() + n);
  d.dM_du.assign(dM.begin() + n, dM.end());

  d.Mdot = Eigen::MatrixXd::Zero(n, n);
  if (model_.metric.is_network()) {
    for (int i = 0; i < n; ++i) d.Mdot += d.dM_dx[i] * d.f[i];
    if (!options_.drop_dMdu_udot)
      for (int j = 0; j < m; ++j) d.Mdot += d.dM_du[j] * udot[j];
  }
  const Eigen::MatrixXd MA = d.M * d.A;
  d.T = d.Mdot + MA.transpose() + MA;
  // Exact arithmetic gives a symmetric T; average away rounding asymmetry.
  d.T = (0.5 * (d.T + d.T.transpose())).eval();
  d.S = d.T + 2.0 * model_.lambda * d.M;
  return d;
}

PointSummary ResidualEvaluator::summarize(const PointDetail& d) const {
  PointSummary s;
  const int n = model_.n;
  s.r = lambda_max_sym(d.S);

  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> em(d.M, Eigen::EigenvaluesOnly);
  s.metric_eig_min = em.eigenvalues()[0];
  s.metric_eig_max = em.eigenvalues()[n - 1];
  s.metric_cond = s.metric_eig_max / s.metric_eig_min;

  if (model_.m > 0) s.b_u = std::sqrt(std::max(0.0, lambda_max_sym(d.B.transpose() * d.M * d.B)));
  s.b_w = std::sqrt(std::max(0.0, lambda_max_sym(model_.E.transpose() * d.M * model_.E)));

  // rate: eigenvalues of M^{-1} T, via the symmetric-definite pencil (T, M).
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> eg(d.T, d.M, Eigen::EigenvaluesOnly | Eigen::Ax_lBx);
  s.rate = -eg.eigenvalues()[n - 1] / 2.0;
  return s;
}

void ResidualEvaluator::summarize_block(const double* z, std::size_t count, PointSummary* out) const {
  BatchedResidual(model_, options_).evaluate(z, count, out);
}

}  // namespace asnde
