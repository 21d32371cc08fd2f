#pragma once
// The template body of assemble_residual (residual.hpp), for the scalar types
// instantiated in residual.cpp (double, Dual) and by the verifier (verify/affine.hpp).
#include "models/error.hpp"
#include "models/form_products.hpp"
#include "models/residual.hpp"

namespace asnde {

template <class Scalar>
void assemble_residual(const Model& model, const EvalOptions& options, const Vec<Scalar>& x, const Vec<Scalar>& u,
                       const Vec<Scalar>& udot, ResidualParts<Scalar>& d, const Eigen::MatrixXd* frame,
                       bool input_jacobian) {
  const int n = model.n, m = model.m;
  const VectorField& vf = model.f;

  // A closed loop u = k(x) + v (`u` here is v): f and M see k(x) + v, and the
  // derivatives along x carry the controller's Jacobian K = dk/dx (m x n).
  Vec<Scalar> ue = u;
  Mat<Scalar> K;
  if (model.closed_loop()) {
    Vec<Scalar> k;
    model.controller.value_and_jacobian<Scalar>(x, k, K);
    ue = u + k;
  }

  // f, A, B: the prior plus the network's Jacobian over the inputs it reads;
  // in a closed loop A = f_x + f_u K, and B = f_u (the input v's).
  d.f = vf.A0.cast<Scalar>() * x + vf.B0.cast<Scalar>() * ue + vf.c.cast<Scalar>();
  // The frame's products are of scalars (for forms: rounding included).
  const Mat<Scalar> Qs = frame ? Mat<Scalar>(frame->cast<Scalar>()) : Mat<Scalar>();
  d.A = frame ? product<Scalar>(Mat<Scalar>(vf.A0.cast<Scalar>()), Qs) : Mat<Scalar>(vf.A0.cast<Scalar>());
  d.B = vf.B0.cast<Scalar>();
  if (!vf.net.empty()) {
    Vec<Scalar> y;
    Mat<Scalar> J;
    const Vec<Scalar> v = network_input<Scalar>(vf.net, x, ue);
    // The derivatives along u only where B is wanted (or a closed loop's A needs them).
    const bool along_u = vf.net.reads_u() && (input_jacobian || model.closed_loop());
    if (frame || (vf.net.reads_u() && !along_u)) {
      // The tangents: Q's columns (or the axes) in the state's block, the input
      // axes after it if wanted.
      Mat<Scalar> dv = Mat<Scalar>::Zero(v.size(), along_u ? v.size() : n);
      if (frame)
        dv.topLeftCorner(n, n) = Qs;
      else
        for (int i = 0; i < n; ++i) dv(i, i) = Scalar(1.0);
      if (along_u)
        for (Eigen::Index j = n; j < v.size(); ++j) dv(j, j) = Scalar(1.0);
      vf.net.forward<Scalar>(v, dv, y, J);
    } else {
      vf.net.value_and_jacobian<Scalar>(v, y, J);
    }
    d.f += y;
    d.A += J.leftCols(n);
    if (along_u) d.B += J.rightCols(m);
  }
  if (model.closed_loop()) {
    if (frame) {
      d.A += product<Scalar>(d.B, product<Scalar>(K, Qs));
    } else {
      d.A += d.B * K;
    }
  }

  // M and its derivatives along each coordinate of (x, v): the tangents of
  // (x, u) along x_i are (e_i, K e_i) in a closed loop, along v_j (0, e_j).
  Mat<Scalar> tangents = Mat<Scalar>::Identity(n + m, n + m);
  if (model.closed_loop()) tangents.bottomLeftCorner(m, n) = K;
  std::vector<Mat<Scalar>> dM;
  model.metric.forward<Scalar>(x, ue, tangents, d.M, dM);
  d.dM_dx.assign(dM.begin(), dM.begin() + n);
  d.dM_du.assign(dM.begin() + n, dM.end());

  d.Mdot = Mat<Scalar>::Zero(n, n);
  if (model.metric.is_network()) {
    for (int i = 0; i < n; ++i) add_scaled<Scalar>(d.Mdot, d.dM_dx[i], d.f[i]);
    if (!options.drop_dMdu_udot)
      for (int j = 0; j < m; ++j) add_scaled<Scalar>(d.Mdot, d.dM_du[j], udot[j]);
  }
  d.udot_sign = model.metric.is_dual() ? -1.0 : 1.0;
  if (frame) {
    // In the frame: Q^T M (A Q), and Q^T Mdot Q, Q^T M Q by products with the
    // constant Q. The dual metric's A W + W A^T has no A Q factor.
    if (model.metric.is_dual())
      throw InternalError("assemble_residual: a frame for a dual metric");
    const Mat<Scalar> Qt = Qs.transpose();
    const Mat<Scalar> QtM = product<Scalar>(Qt, d.M);
    const Mat<Scalar> MA = product<Scalar>(QtM, d.A);
    d.T = product<Scalar>(product<Scalar>(Qt, d.Mdot), Qs) + MA.transpose() + MA;
    d.T = (Scalar(0.5) * (d.T + d.T.transpose())).eval();
    d.S = d.T + Scalar(2.0 * model.lambda) * product<Scalar>(QtM, Qs);
    return;
  }
  if (model.metric.is_dual()) {
    // The dual metric: M and Mdot hold W = M^-1 and Wdot, and the residual is
    // -Wdot + A W + W A^T + 2 lambda W = W S W, congruent to S.
    const Mat<Scalar> AW = product<Scalar>(d.A, d.M);
    d.T = AW + AW.transpose() - d.Mdot;
  } else {
    const Mat<Scalar> MA = product<Scalar>(d.M, d.A);
    d.T = d.Mdot + MA.transpose() + MA;
  }
  // Exact arithmetic gives a symmetric T; average away rounding asymmetry.
  d.T = (Scalar(0.5) * (d.T + d.T.transpose())).eval();
  d.S = d.T + Scalar(2.0 * model.lambda) * d.M;
}


}  // namespace asnde
