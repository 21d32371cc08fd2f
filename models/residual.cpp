#include "models/residual.hpp"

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

template <class Scalar>
void assemble_residual(const Model& model, const EvalOptions& options, const Vec<Scalar>& x, const Vec<Scalar>& u,
                       const Vec<Scalar>& udot, ResidualParts<Scalar>& d) {
  const int n = model.n, m = model.m;
  const VectorField& vf = model.f;

  // f, A, B: the prior plus the network's Jacobian over the inputs it reads.
  d.f = vf.A0.cast<Scalar>() * x + vf.B0.cast<Scalar>() * u + vf.c.cast<Scalar>();
  d.A = vf.A0.cast<Scalar>();
  d.B = vf.B0.cast<Scalar>();
  if (!vf.net.empty()) {
    Vec<Scalar> y;
    Mat<Scalar> J;
    vf.net.value_and_jacobian<Scalar>(network_input<Scalar>(vf.net, x, u), y, J);
    d.f += y;
    d.A += J.leftCols(n);
    if (vf.net.reads_u()) d.B += J.rightCols(m);
  }

  // M and its partial derivatives along each coordinate of (x, u).
  std::vector<Mat<Scalar>> dM;
  model.metric.forward<Scalar>(x, u, Mat<Scalar>::Identity(n + m, n + m), d.M, dM);
  d.dM_dx.assign(dM.begin(), dM.begin() + n);
  d.dM_du.assign(dM.begin() + n, dM.end());

  d.Mdot = Mat<Scalar>::Zero(n, n);
  if (model.metric.is_network()) {
    for (int i = 0; i < n; ++i) d.Mdot += d.dM_dx[i] * d.f[i];
    if (!options.drop_dMdu_udot)
      for (int j = 0; j < m; ++j) d.Mdot += d.dM_du[j] * udot[j];
  }
  const Mat<Scalar> MA = d.M * d.A;
  d.T = d.Mdot + MA.transpose() + MA;
  // Exact arithmetic gives a symmetric T; average away rounding asymmetry.
  d.T = (Scalar(0.5) * (d.T + d.T.transpose())).eval();
  d.S = d.T + Scalar(2.0 * model.lambda) * d.M;
}

template void assemble_residual<double>(const Model&, const EvalOptions&, const Vec<double>&, const Vec<double>&,
                                        const Vec<double>&, ResidualParts<double>&);
template void assemble_residual<Dual>(const Model&, const EvalOptions&, const Vec<Dual>&, const Vec<Dual>&,
                                      const Vec<Dual>&, ResidualParts<Dual>&);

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
