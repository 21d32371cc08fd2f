#pragma once
// Long affine forms: the scalar of the affine bounder when the networks' fresh
// symbols are carried through the rest of the residual instead of being folded
// into remainders at the networks' outputs.
//
// A value is  c + sum_k a_k eps_k + [-e, e]  as in Affine (verify/affine.hpp), but
// over a symbol space of any size: the box's n + 2m input symbols first, then,
// for each network evaluated on the box, the fresh symbols it made (one per
// nonlinear error of its neurons, verify/affine_network.cpp). A symbol beyond a
// form's stored coefficients has coefficient 0. Carried on, a fresh symbol keeps
// its sign through M A, A^T M, dM f and the rest, so that errors of one neuron
// that enter f, A and dM together can cancel in S, and the eigenvalue bound
// (affine_bounds.hpp) can weigh each symbol along the direction that matters.
//
// The soundness argument is Affine's: every coefficient is rounded to nearest
// and each operation adds u times the magnitude of what it computed to the
// remainder; remainders are stepped up by up(); a nonlinear function uses the
// min-range linearization. Symbols are consistent because every form that
// carries symbol k got it from the same network evaluation of the same box.
#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "models/form_products.hpp"
#include "models/network.hpp"
#include "verify/affine.hpp"

namespace asnde {

/// Where long forms keep the monomials of the first nu input symbols
/// (affine_detail::monomial_index, from symbol `base` on) and, with `cubic`,
/// their cubic symbols after those (affine_detail::cubic_index); nu = 0: none
/// (the networks' second-order terms are folded into remainders). Per thread;
/// long_affine_residual sets it before the residual is assembled.
struct LongMonomials {
  std::size_t base = 0, nu = 0;
  bool cubic = false;
  /// How many symbols the layout takes from base on.
  Eigen::Index symbols() const {
    const Eigen::Index n = static_cast<Eigen::Index>(nu);
    return affine_detail::monomial_count(n) + (cubic ? affine_detail::cubic_count(n) : 0);
  }
  std::size_t cubic_base() const { return base + static_cast<std::size_t>(affine_detail::monomial_count(static_cast<Eigen::Index>(nu))); }
};
void set_long_monomials(LongMonomials layout);
const LongMonomials& long_monomials();

class LongAffine {
 public:
  double c = 0;           ///< centre
  std::vector<double> a;  ///< coefficients of symbols 0, 1, ... (the rest are 0)
  double e = 0;           ///< remainder radius, >= 0

  LongAffine() = default;
  LongAffine(double v) : c(v) {}  // NOLINT: a constant, exactly

  /// The short form with the same first kAffineSymbols symbols (the rest folded in).
  explicit LongAffine(const Affine& x) : c(x.c), a(x.a, x.a + kAffineSymbols), e(x.e) {}

  /// sum_k |a_k|, an upper bound of the exact sum: the sum is computed in any
  /// order and rounded to nearest, within gamma_{len} of the exact one.
  double linear_radius() const { return abs_sum(a, 0); }
  /// sum_{k >= from} |a_k|.
  double linear_radius_from(std::size_t from) const { return abs_sum(a, from); }
  static double abs_sum(const std::vector<double>& v, std::size_t from) {
    if (from >= v.size()) return 0.0;
    return abs_sum(v.data() + from, v.size() - from);
  }
  /// The same for the k values at v.
  static double abs_sum(const double* v, std::size_t k) {
    if (k == 0) return 0.0;
    const double s = affine_detail::abs_sum(v, static_cast<Eigen::Index>(k));
    // gamma_k <= 2 k u for k u < 1/2; one more ulp for the product's own rounding.
    return s * (1.0 + 2.0 * static_cast<double>(k + 1) * affine_detail::kU);
  }
  Interval range() const {
    const double R = affine_detail::up(linear_radius() + e);
    return Interval::outward(c - R, c + R);
  }
  bool is_finite() const {
    double s = c + e;
    for (double v : a) s += v;
    return std::isfinite(s);
  }
  double magnitude() const { return std::fabs(c) + linear_radius(); }
  /// Coefficient k (0 beyond the stored ones).
  double coef(std::size_t k) const { return k < a.size() ? a[k] : 0.0; }
};

/// The short form keeping symbols [0, d) and folding the rest into the remainder.
inline Affine fold_to_affine(const LongAffine& x, int d) {
  Affine r;
  r.c = x.c;
  const std::size_t keep = std::min<std::size_t>(static_cast<std::size_t>(d), x.a.size());
  for (std::size_t k = 0; k < keep; ++k) r.a[k] = x.a[k];
  r.e = affine_detail::up(x.e + x.linear_radius_from(keep));
  return r;
}

inline LongAffine operator-(const LongAffine& x) {
  LongAffine r;
  r.c = -x.c;
  r.a.resize(x.a.size());
  for (std::size_t i = 0; i < x.a.size(); ++i) r.a[i] = -x.a[i];
  r.e = x.e;
  return r;
}

inline LongAffine operator+(const LongAffine& x, const LongAffine& y) {
  LongAffine r;
  r.c = x.c + y.c;
  const LongAffine& lng = x.a.size() >= y.a.size() ? x : y;
  const LongAffine& sht = x.a.size() >= y.a.size() ? y : x;
  r.a = lng.a;
  for (std::size_t i = 0; i < sht.a.size(); ++i) r.a[i] += sht.a[i];
  r.e = affine_detail::up(x.e + y.e + affine_detail::kU * r.magnitude());
  return r;
}

inline LongAffine operator-(const LongAffine& x, const LongAffine& y) { return x + (-y); }


inline LongAffine divided(const LongAffine& x, double s) {
  LongAffine r;
  r.c = x.c / s;
  r.a.resize(x.a.size());
  for (std::size_t i = 0; i < x.a.size(); ++i) r.a[i] = x.a[i] / s;
  r.e = affine_detail::up(x.e / std::fabs(s) + affine_detail::kU * r.magnitude());
  return r;
}

/// r = x s, reusing r's storage (r must not be x).
inline void scale_into(LongAffine& r, const LongAffine& x, double s) {
  r.c = x.c * s;
  r.a.resize(x.a.size());
  for (std::size_t i = 0; i < x.a.size(); ++i) r.a[i] = x.a[i] * s;
  r.e = affine_detail::up(x.e * std::fabs(s) + affine_detail::kU * r.magnitude());
}

/// r = x y, reusing r's storage (r must be neither x nor y): what operator*
/// returns, bit for bit, without allocating once r has grown to the length.
inline void multiply_into(LongAffine& r, const LongAffine& x, const LongAffine& y) {
  using affine_detail::kU;
  // A constant factor: a scaling (tighter, and cheaper).
  if (x.a.empty() && x.e == 0) return scale_into(r, y, x.c);
  if (y.a.empty() && y.e == 0) return scale_into(r, x, y.c);
  r.c = x.c * y.c;
  const std::size_t len = std::max(x.a.size(), y.a.size());
  r.a.assign(len, 0.0);
  double acc = std::fabs(r.c);
  const double sx = x.linear_radius(), sy = y.linear_radius();
  for (std::size_t i = 0; i < x.a.size(); ++i) r.a[i] = y.c * x.a[i];
  for (std::size_t i = 0; i < y.a.size(); ++i) r.a[i] += x.c * y.a[i];
  // The bilinear part (lx + ex)(ly + ey), by polarization (affine_detail::bilinear_part):
  // first-order, the whole of it bounded; second-order below, part of it kept.
  const std::size_t common = std::min(x.a.size(), y.a.size());
  double mid = 0, rad = std::numeric_limits<double>::infinity();
  auto take_first_order = [&] {
    const affine_detail::Bilinear bl = affine_detail::bilinear_part(
        x.a.data(), y.a.data(), static_cast<Eigen::Index>(common), x.linear_radius_from(common),
        y.linear_radius_from(common), sx, sy, x.e, y.e, len + 2);
    mid = bl.mid;
    rad = bl.rad;
  };
  // Second order (long_monomials() set, both forms holding all its nu input
  // symbols): the product of the (x, u) parts Lx Ly as monomial symbols, and only
  // the rest of the bilinear part, Lx (Ry + ey) + (Rx + ex)(Ly + Ry + ey) (Rx: the
  // coefficients after Lx), bounded; taken where that bound is below the
  // first-order one. With the layout's cubic symbols, Lx Qy + Qx Ly (Q: the
  // monomials' coefficients) are kept too, and Rx in the cross terms becomes
  // R'x, the coefficients after Lx but for the monomials.
  const LongMonomials& ml = long_monomials();
  const std::size_t nu = ml.nu;
  const Eigen::Index M = affine_detail::monomial_count(static_cast<Eigen::Index>(nu));
  if (nu > 0 && nu <= common && ml.base >= nu && M <= affine_detail::kMaxMonomials) {
    const double Lx = affine_detail::abs_sum(x.a.data(), static_cast<Eigen::Index>(nu));
    const double Ly = affine_detail::abs_sum(y.a.data(), static_cast<Eigen::Index>(nu));
    const double Rx = x.linear_radius_from(nu), Ry = y.linear_radius_from(nu);
    const affine_detail::Bilinear br = affine_detail::bilinear_part(
        x.a.data() + nu, y.a.data() + nu, static_cast<Eigen::Index>(common - nu), x.linear_radius_from(common),
        y.linear_radius_from(common), Rx, Ry, x.e, y.e, len + 2);
    const double g = 1 + 2 * static_cast<double>(len + 4) * kU;
    // The cubic symbols: both forms must reach past the monomials (then both
    // hold them all, zeros included, up to the layout's end).
    const std::size_t qend = ml.base + static_cast<std::size_t>(M);
    const bool cubic = ml.cubic && nu <= static_cast<std::size_t>(affine_detail::kMaxCubicInputs) &&
                       x.a.size() >= qend && y.a.size() >= qend;
    // R' = R less the monomials' part: the coefficients in [nu, base) and after qend.
    auto rest_of = [&](const LongAffine& f) {
      return LongAffine::abs_sum(f.a.data() + nu, ml.base - nu) + f.linear_radius_from(qend);
    };
    const double Rxc = cubic ? rest_of(x) : Rx, Ryc = cubic ? rest_of(y) : Ry;
    const double cross = std::min(
        (Lx * g) * (Ryc + y.e) * g + (Rxc + x.e) * (Ly * g) * g,
        affine_detail::linear_cross_bound(x.a.data(), y.a.data(), static_cast<Eigen::Index>(nu),
                                          next_up((Rxc + x.e) * g), next_up((Ryc + y.e) * g), Lx * g, Ly * g));
    const double rad2 = br.rad + cross * (1 + 4 * kU);
    // Where the second-order radius is below the first-order one's floor, the
    // first-order bound would lose: it is not made (the same result, bit for
    // bit, without its pass). Skipped, rad stays infinite and rad2 is taken.
    if (!(rad2 < affine_detail::bilinear_radius_floor(sx, sy, x.e, y.e))) take_first_order();
    if (rad2 < rad) {
      double mono[affine_detail::kMaxMonomials] = {};
      double shift = 0;
      const Eigen::Index n = static_cast<Eigen::Index>(nu);
      double acc2 = affine_detail::add_monomials(x.a.data(), y.a.data(), n, 1.0, mono, shift);
      if (r.a.size() < ml.base + static_cast<std::size_t>(M)) r.a.resize(ml.base + static_cast<std::size_t>(M), 0.0);
      for (Eigen::Index k = 0; k < M; ++k) {
        double& t = r.a[ml.base + static_cast<std::size_t>(k)];
        t += mono[k];
        acc2 += std::fabs(t);
      }
      if (cubic) {
        const Eigen::Index C = affine_detail::cubic_count(n);
        const std::size_t cb = ml.cubic_base();
        if (r.a.size() < cb + static_cast<std::size_t>(C)) r.a.resize(cb + static_cast<std::size_t>(C), 0.0);
        // Into r's own coefficients: r.a[0..nu) already hold x_c y + y_c x.
        acc2 += affine_detail::add_linear_times_monomials(x.a.data(), y.a.data() + ml.base, n, 1.0, r.a.data(),
                                                          r.a.data() + cb);
        acc2 += affine_detail::add_linear_times_monomials(y.a.data(), x.a.data() + ml.base, n, 1.0, r.a.data(),
                                                          r.a.data() + cb);
      }
      mid = br.mid + shift;
      rad = rad2;
      acc += 2 * acc2 + std::fabs(br.mid) + std::fabs(shift);
    }
  } else {
    take_first_order();
  }
  r.c += mid;
  acc += std::fabs(r.c) + std::fabs(mid);
  // |fl(p)| <= (1 + u) |p| for each product; the sums' own rounding is kU |r.a_i|.
  acc += (std::fabs(x.c) * sy + std::fabs(y.c) * sx) * (1.0 + 0x1p-50);
  for (double v : r.a) acc += std::fabs(v);
  // (x_c + lx + ex)(y_c + ly + ey) - x_c y_c - x_c ly - y_c lx
  //   = x_c ey + y_c ex + (lx + ex)(ly + ey), the last in (mid, rad).
  const double rem = std::fabs(x.c) * y.e + std::fabs(y.c) * x.e + rad;
  r.e = affine_detail::up(rem + kU * acc);
}

inline LongAffine operator*(const LongAffine& x, const LongAffine& y) {
  LongAffine r;
  multiply_into(r, x, y);
  return r;
}

inline LongAffine scaled(const LongAffine& x, double s) {
  LongAffine r;
  scale_into(r, x, s);
  return r;
}

inline bool operator==(const LongAffine& x, const LongAffine& y) {
  if (x.c != y.c || x.e != y.e) return false;
  const std::size_t len = std::max(x.a.size(), y.a.size());
  for (std::size_t i = 0; i < len; ++i)
    if (x.coef(i) != y.coef(i)) return false;
  return true;
}
inline bool operator!=(const LongAffine& x, const LongAffine& y) { return !(x == y); }

// x += sign y in place (sign +-1, an exact scaling): the same values bit for
// bit as x = x + y and x = x - y (the coefficients' sums commute; x.a grows
// with zeros where y is longer), without the temporaries. y may be x.
inline LongAffine& add_in_place(LongAffine& x, const LongAffine& y, double sign) {
  const double e = x.e + y.e;
  x.c += sign * y.c;
  if (x.a.size() < y.a.size()) x.a.resize(y.a.size(), 0.0);
  for (std::size_t i = 0; i < y.a.size(); ++i) x.a[i] += sign * y.a[i];
  x.e = affine_detail::up(e + affine_detail::kU * x.magnitude());
  return x;
}
inline LongAffine& operator+=(LongAffine& x, const LongAffine& y) { return add_in_place(x, y, 1.0); }
inline LongAffine& operator-=(LongAffine& x, const LongAffine& y) { return add_in_place(x, y, -1.0); }
inline LongAffine& operator*=(LongAffine& x, const LongAffine& y) { return x = x * y; }

inline LongAffine tanh(const LongAffine& x) { return affine_detail::tanh_form(x); }
inline LongAffine sigmoid(const LongAffine& x) { return affine_detail::sigmoid_form(x); }
inline LongAffine softplus(const LongAffine& x) { return affine_detail::softplus_form(x); }

/// Where a network evaluated on long forms puts its fresh symbols: from `next`
/// on, which it then advances. Per thread; long_affine_residual sets it to the
/// box's symbol count before the residual is assembled.
void set_next_long_symbol(std::size_t next);
std::size_t next_long_symbol();

// The network's forward pass on long forms (verify/affine_network.cpp): the same
// zonotope pass as for Affine, with the fresh symbols handed out instead of folded.
template <>
void Network::forward<LongAffine>(const Vec<LongAffine>& v, const Mat<LongAffine>& dv, Vec<LongAffine>& y,
                                  Mat<LongAffine>& dy) const;

// The residual's matrix products on long forms (verify/long_products.cpp): each
// entry a left-to-right sum as Eigen's coefficient-wise product makes it, with
// the products of an exact zero left out (they are exactly zero) and the sum
// accumulated in place. A Gram matrix X X^T is computed on and below the
// diagonal and mirrored: its entries (i, j) and (j, i) enclose the same number.
template <>
Mat<LongAffine> product<LongAffine>(const Mat<LongAffine>& X, const Mat<LongAffine>& Y);
template <>
Mat<LongAffine> product_transposed<LongAffine>(const Mat<LongAffine>& X, const Mat<LongAffine>& Y);
template <>
void add_scaled<LongAffine>(Mat<LongAffine>& acc, const Mat<LongAffine>& X, const LongAffine& s);

}  // namespace asnde

namespace Eigen {
template <>
struct NumTraits<asnde::LongAffine> : NumTraits<double> {
  using Real = asnde::LongAffine;
  using NonInteger = asnde::LongAffine;
  using Nested = asnde::LongAffine;
  using Literal = asnde::LongAffine;
  enum { IsComplex = 0, IsInteger = 0, IsSigned = 1, RequireInitialization = 1, ReadCost = 50, AddCost = 200, MulCost = 400 };
};
}  // namespace Eigen
