// The residual's matrix products on long forms (declared in verify/long_affine.hpp).
//
// Eigen's products of a matrix of LongAffine build a temporary form for every
// product and every partial sum (and, above its coefficient-wise threshold,
// pack copies of the operands). Here each entry is the same left-to-right sum
// of the same products, computed into one scratch form and added in place
// (operator+= is operator+ bit for bit). A product with an exact zero factor is
// left out of its sum: it is exactly zero, whatever the other factor encloses,
// so leaving it out is exact. The remainders differ from Eigen's only by what
// those zero terms' sums added (u times the sum's magnitude, and up()'s
// factor 1 + 2^-40): they are never larger.
#include <Eigen/Core>

#include "verify/long_affine.hpp"

namespace asnde {

namespace {

bool exact_zero(const LongAffine& x) { return x.c == 0 && x.e == 0 && x.a.empty(); }

// out = sum_k x(k) y(k) over k < len (x, y: strided views), left to right.
template <class X, class Y>
void dot_into(LongAffine& out, LongAffine& scratch, const X& x, const Y& y, Eigen::Index len) {
  bool first = true;
  for (Eigen::Index k = 0; k < len; ++k) {
    const LongAffine& a = x(k);
    const LongAffine& b = y(k);
    if (exact_zero(a) || exact_zero(b)) continue;
    if (first) {
      multiply_into(out, a, b);
      first = false;
    } else {
      multiply_into(scratch, a, b);
      out += scratch;
    }
  }
  if (first) out = LongAffine();
}

}  // namespace

template <>
Mat<LongAffine> product<LongAffine>(const Mat<LongAffine>& X, const Mat<LongAffine>& Y) {
  Mat<LongAffine> R(X.rows(), Y.cols());
  LongAffine scratch;
  for (Eigen::Index j = 0; j < Y.cols(); ++j)
    for (Eigen::Index i = 0; i < X.rows(); ++i)
      dot_into(
          R(i, j), scratch, [&](Eigen::Index k) -> const LongAffine& { return X(i, k); },
          [&](Eigen::Index k) -> const LongAffine& { return Y(k, j); }, X.cols());
  return R;
}

template <>
Mat<LongAffine> product_transposed<LongAffine>(const Mat<LongAffine>& X, const Mat<LongAffine>& Y) {
  const bool gram = &X == &Y;
  Mat<LongAffine> R(X.rows(), Y.rows());
  LongAffine scratch;
  for (Eigen::Index j = 0; j < Y.rows(); ++j)
    for (Eigen::Index i = gram ? j : 0; i < X.rows(); ++i)
      dot_into(
          R(i, j), scratch, [&](Eigen::Index k) -> const LongAffine& { return X(i, k); },
          [&](Eigen::Index k) -> const LongAffine& { return Y(j, k); }, X.cols());
  if (gram)
    for (Eigen::Index j = 0; j < R.cols(); ++j)
      for (Eigen::Index i = 0; i < j; ++i) R(i, j) = R(j, i);
  return R;
}

template <>
void add_scaled<LongAffine>(Mat<LongAffine>& acc, const Mat<LongAffine>& X, const LongAffine& s) {
  if (exact_zero(s)) return;
  LongAffine scratch;
  for (Eigen::Index i = 0; i < X.size(); ++i) {
    if (exact_zero(X(i))) continue;
    multiply_into(scratch, X(i), s);
    acc(i) += scratch;
  }
}

}  // namespace asnde
