#include "models/metric.hpp"

#include "models/dual.hpp"

#include "models/error.hpp"

namespace asnde {

const char* metric_kind_name(MetricKind k) {
  switch (k) {
    case MetricKind::kIdentity: return "identity";
    case MetricKind::kConstant: return "constant";
    case MetricKind::kNetwork: return "network";
    case MetricKind::kNetworkFull: return "network_full";
  }
  return "?";
}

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
  M = L * L.transpose();
  M.diagonal().array() += T(eps);
  dM.resize(static_cast<std::size_t>(p));
  for (Eigen::Index q = 0; q < p; ++q) {
    const Mat<T> G = dL[q] * L.transpose();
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

template void Metric::factor<double>(const Vec<double>&, const Mat<double>&, Mat<double>&,
                                     std::vector<Mat<double>>&) const;
template void Metric::forward<double>(const Vec<double>&, const Vec<double>&, const Mat<double>&, Mat<double>&,
                                      std::vector<Mat<double>>&) const;
template Mat<double> Metric::value<double>(const Vec<double>&, const Vec<double>&) const;

template void Metric::factor<Dual>(const Vec<Dual>&, const Mat<Dual>&, Mat<Dual>&, std::vector<Mat<Dual>>&) const;
template void Metric::forward<Dual>(const Vec<Dual>&, const Vec<Dual>&, const Mat<Dual>&, Mat<Dual>&,
                                    std::vector<Mat<Dual>>&) const;
template Mat<Dual> Metric::value<Dual>(const Vec<Dual>&, const Vec<Dual>&) const;

}  // namespace asnde
