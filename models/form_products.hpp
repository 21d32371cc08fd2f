#pragma once
// The matrix products of the residual's template bodies (metric_impl.hpp,
// residual_impl.hpp), as function templates so that a scalar type whose values
// are costly can specialize them. Long affine forms do (verify/long_products.cpp):
// they skip exact zeros (the metric's factor is triangular) and accumulate in
// place instead of building a temporary form per product and per sum.
#include "models/network.hpp"

namespace asnde {

/// X Y.
template <class T>
Mat<T> product(const Mat<T>& X, const Mat<T>& Y) {
  return X * Y;
}

/// X Y^T (with X and Y the same object: a Gram matrix, symmetric).
template <class T>
Mat<T> product_transposed(const Mat<T>& X, const Mat<T>& Y) {
  return X * Y.transpose();
}

/// acc += X s.
template <class T>
void add_scaled(Mat<T>& acc, const Mat<T>& X, const T& s) {
  acc += X * s;
}

}  // namespace asnde
