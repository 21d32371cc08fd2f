#pragma once
// The template bodies of Metric (metric.hpp), for the scalar types instantiated
// in metric.cpp (double, Dual) and by the verifier (verify/affine.hpp).
#include "models/error.hpp"
#include "models/form_products.hpp"
#include "models/metric.hpp"

namespace asnde {

template <class T>
void Metric::factor(const Vec<T>& l, const Mat<T>& dl, Mat<T>& L, std::vector<Mat<T>>& dL) const {
  if (!is_network()) throw InternalError("Metric::factor on a metric without a network");
  const Eigen::Index p = dl.cols();
  L = Mat<T>::Zero(n, n);
  dL.assign(static_cast<std::size_t>(p), Mat<T>::Zero(n, n));
  for (Eigen::Index k = 0; k < l.size(); ++k) {
    const FactorEntry e = factor_position(static_cast<int>(k));
    T slope;
    factor_entry(e, l[k], L(e.row, e.col), slope);
    for (Eigen::Index q = 0; q < p; ++q) dL[q](e.row, e.col) = slope * dl(k, q);
  }
}

template <class T>
void Metric::forward(const Vec<T>& x, const Vec<T>& u, const Mat<T>& dv, Mat<T>& M,
                     std::vector<Mat<T>>& dM) const {
  const Eigen::Index p = dv.cols();
  if (!is_network()) {
    M = kind == MetricKind::kIdentity ? Mat<T>(Mat<T>::Identity(n, n)) : Mat<T>(constant.cast<T>());
    dM.assign(static_cast<std::size_t>(p), Mat<T>::Zero(n, n));
    return;
  }
  const Vec<T> v = network_input<T>(net, x, u);
  // The network reads the first input_width() rows of the (x, u) tangents.
  const Mat<T> dvin = dv.topRows(net.input_width());
  Vec<T> l;
  Mat<T> dl;
  net.forward<T>(v, dvin, l, dl);
  Mat<T> L;
  std::vector<Mat<T>> dL;
  factor<T>(l, dl, L, dL);
  M = product_transposed<T>(L, L);
  M.diagonal().array() += T(eps);
  dM.resize(static_cast<std::size_t>(p));
  for (Eigen::Index q = 0; q < p; ++q) {
    const Mat<T> G = product_transposed<T>(dL[q], L);
    dM[q] = G + G.transpose();
  }
}

template <class T>
Mat<T> Metric::value(const Vec<T>& x, const Vec<T>& u) const {
  Mat<T> M;
  std::vector<Mat<T>> dM;
  forward<T>(x, u, Mat<T>(x.size() + u.size(), 0), M, dM);
  return M;
}


}  // namespace asnde
