#pragma once
// The template bodies of Network (network.hpp), for the scalar types instantiated
// in network.cpp (double, Dual) and by the verifier (verify/affine.hpp).
#include "models/graph_impl.hpp"
#include "models/network.hpp"

namespace asnde {

template <class T>
void Network::forward(const Vec<T>& v, const Mat<T>& dv, Vec<T>& y, Mat<T>& dy) const {
  if (graph) {
    graph->forward<T>(v, dv, y, dy);
    return;
  }
  const Eigen::Index k = input_width();
  Vec<T> z(k);
  Mat<T> dz(k, dv.cols());
  for (Eigen::Index i = 0; i < k; ++i) {
    const T inv = T(1) / T(input_std[i]);
    z[i] = (v[i] - T(input_mean[i])) * inv;
    dz.row(i) = dv.row(i) * inv;
  }
  for (const Layer& layer : layers) {
    const Mat<T> W = layer.weight.cast<T>();
    Vec<T> pre = W * z + layer.bias.cast<T>();
    Mat<T> dpre = W * dz;
    z.resize(pre.size());
    for (Eigen::Index i = 0; i < pre.size(); ++i) {
      T d(0);
      activate(layer.activation, layer.activation_param, pre[i], z[i], d);
      dpre.row(i) *= d;
    }
    dz = std::move(dpre);
  }
  y.resize(z.size());
  dy.resize(dz.rows(), dz.cols());
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    y[i] = T(output_offset[i]) + T(output_scale[i]) * z[i];
    dy.row(i) = dz.row(i) * T(output_scale[i]);
  }
}

template <class T>
Vec<T> Network::value(const Vec<T>& v) const {
  Vec<T> y;
  Mat<T> dy;
  forward<T>(v, Mat<T>(v.size(), 0), y, dy);
  return y;
}

template <class T>
void Network::value_and_jacobian(const Vec<T>& v, Vec<T>& y, Mat<T>& jac) const {
  forward<T>(v, Mat<T>::Identity(v.size(), v.size()), y, jac);
}

template <class T>
Vec<T> network_input(const Network& net, const Vec<T>& x, const Vec<T>& u) {
  if (!net.reads_u()) return x;
  Vec<T> v(x.size() + u.size());
  v << x, u;
  return v;
}


}  // namespace asnde
