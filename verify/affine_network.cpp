// The network's forward pass and its forward-mode tangents on affine forms
// (the specialization Network::forward<Affine> declared in verify/affine.hpp).
//
// Inside the network, forms are long: besides the box's input symbols they get a
// fresh symbol for every nonlinear error (DeepZ-style zonotopes): the remainder
// of each neuron's activation, and (FreshSymbols::kAll) of each product of an
// activation slope with a tangent entry. A fresh symbol stands for one real
// quantity known to lie in [-1, 1] times its coefficient, used consistently
// by every form that carries it, so its contributions propagate through the next
// layers' weights with their signs (the weights' cancellations are kept) instead
// of through |W| as a remainder would. At the network's outputs the fresh symbols
// are folded into the remainder of the short forms that the rest of the residual
// uses.
//
// Layout: the forms of a layer are the columns of a (1 + symbols) x width matrix
// (the centre first), so each layer is one matrix product per group of forms.
// Rounding: Y = X W^T errs, per coefficient, by at most gamma_{k+1} (|X| |W|^T)
// (Higham's dot-product bound, any order, FMA included); summed over a form's
// coefficients (each multiplies an |eps| <= 1) that is gamma_{k+1} times the
// form's coefficient magnitudes pushed through |W|, which goes into the form's
// remainder together with |W| times the incoming remainders, both inflated for
// their own rounding.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <memory>
#include <vector>

#include "verify/affine.hpp"
#include "models/error.hpp"
#include "verify/affine_bounds.hpp"
#include "verify/graph_scalars.hpp"
#include "verify/long_affine.hpp"

namespace asnde {

namespace {

using affine_detail::kU;
using affine_detail::abs_sum;
using affine_detail::up;



using rounding::gamma;

// A group of forms in a reusable buffer: coefficients (rows: centre, then
// symbols; one column per form; the top-left D x k corner is in use) and
// remainders. Buffers live per thread and only grow, so bounding a box does not
// allocate.
struct Forms {
  Eigen::MatrixXd C;
  Eigen::VectorXd e;
  // Exactly `rows` rows, so that every column lies where it did the last time
  // (see WorkspaceCache); at least `cols` columns.
  void reserve(Eigen::Index rows, Eigen::Index cols) {
    if (C.rows() != rows || C.cols() < cols) C.resize(rows, std::max(cols, C.cols()));
    if (e.size() < cols) e.resize(cols);
  }
};

// sum_j |C_jk| over the first `rows` rows of each of the first `cols` columns, in
// abs_sum's fixed order: the buffers' row count depends on what this thread
// evaluated before, so a column's alignment does, and Eigen's reductions would
// round differently with it.
Eigen::VectorXd column_abs_sums(const Eigen::MatrixXd& C, Eigen::Index rows, Eigen::Index cols) {
  Eigen::VectorXd mag(cols);
  for (Eigen::Index k = 0; k < cols; ++k) mag[k] = abs_sum(C.col(k).data(), rows);
  return mag;
}

// Y = W X for the k_in forms X -> k_out forms, rigorous (see above); rows D..Dn of
// Y are zeroed (room for the layer's fresh symbols).
void multiply(const Eigen::MatrixXd& W, const Eigen::MatrixXd& Wabs, const Forms& X, Eigen::Index D, Eigen::Index Dn,
              Forms& Y) {
  const Eigen::Index kin = W.cols(), kout = W.rows();
  const double g = gamma(static_cast<double>(kin + 1)), g2 = 1 + gamma(static_cast<double>(kin + 2));
  Y.C.topLeftCorner(D, kout).noalias() = X.C.topLeftCorner(D, kin) * W.transpose();
  Y.C.block(D, 0, Dn - D, kout).setZero();
  const Eigen::VectorXd mag = column_abs_sums(X.C, D, kin);
  Y.e.head(kout).noalias() = Wabs * (X.e.head(kin) + g * mag);
  for (Eigen::Index i = 0; i < kout; ++i) Y.e[i] = up(Y.e[i] * g2);
}

// Tangent forms split in two row blocks: the rows they share with the values
// (centre, input symbols, the activations' fresh symbols) and their own rows (the
// fresh symbols of their own slope x tangent products, which no other group of
// forms carries). Only the rows a group can hold are multiplied.
struct Split {
  Forms S, O;
};

// Y = W X for split forms: both blocks multiplied, the remainder (kept in S.e)
// from both.
void multiply_split(const Eigen::MatrixXd& W, const Eigen::MatrixXd& Wabs, const Split& X, Eigen::Index Ds,
                    Eigen::Index Dsn, Eigen::Index Do, Eigen::Index Don, Split& Y) {
  const Eigen::Index kin = W.cols(), kout = W.rows();
  const double g = gamma(static_cast<double>(kin + 1)), g2 = 1 + gamma(static_cast<double>(kin + 2));
  Y.S.C.topLeftCorner(Ds, kout).noalias() = X.S.C.topLeftCorner(Ds, kin) * W.transpose();
  Y.S.C.block(Ds, 0, Dsn - Ds, kout).setZero();
  Eigen::VectorXd mag = column_abs_sums(X.S.C, Ds, kin);
  if (Do > 0) {
    Y.O.C.topLeftCorner(Do, kout).noalias() = X.O.C.topLeftCorner(Do, kin) * W.transpose();
    mag += column_abs_sums(X.O.C, Do, kin);
  }
  Y.O.C.block(Do, 0, Don - Do, kout).setZero();
  Y.S.e.head(kout).noalias() = Wabs * (X.S.e.head(kin) + g * mag);
  for (Eigen::Index i = 0; i < kout; ++i) Y.S.e[i] = up(Y.S.e[i] * g2);
}

struct Workspace {
  Forms V, Vn, P;
  std::vector<Split> T, Tn, dP;
  std::vector<double> slope, score, alt, alt2, tmpS;
  std::vector<Eigen::Index> order;
  std::vector<char> keep;
};



// Zonotope order reduction of rows [first, first + count) of the given groups of
// forms: keeps the `budget` rows of largest total magnitude and folds the others
// into each form's remainder (|coefficient| per form: sound, since each
// |eps| <= 1); group g's remainders are *rem[g]. Returns the new row count.
Eigen::Index reduce_rows(Workspace& w, const std::vector<Forms*>& groups, const std::vector<Eigen::VectorXd*>& rem,
                         Eigen::Index first, Eigen::Index count, Eigen::Index k, Eigen::Index budget) {
  if (count <= budget) return count;
  w.score.assign(static_cast<std::size_t>(count), 0.0);
  for (Forms* f : groups)
    for (Eigen::Index i = 0; i < k; ++i) {
      const double* c = f->C.col(i).data() + first;
      for (Eigen::Index j = 0; j < count; ++j) w.score[static_cast<std::size_t>(j)] += std::fabs(c[j]);
    }
  w.order.resize(static_cast<std::size_t>(count));
  for (Eigen::Index j = 0; j < count; ++j) w.order[static_cast<std::size_t>(j)] = j;
  std::stable_sort(w.order.begin(), w.order.end(), [&](Eigen::Index a, Eigen::Index b) {
    return w.score[static_cast<std::size_t>(a)] > w.score[static_cast<std::size_t>(b)];
  });
  w.keep.assign(static_cast<std::size_t>(count), 0);
  for (Eigen::Index j = 0; j < budget; ++j) w.keep[static_cast<std::size_t>(w.order[static_cast<std::size_t>(j)])] = 1;
  for (std::size_t g = 0; g < groups.size(); ++g)
    for (Eigen::Index i = 0; i < k; ++i) {
      double* c = groups[g]->C.col(i).data() + first;
      double folded = 0;
      Eigen::Index to = 0;
      for (Eigen::Index j = 0; j < count; ++j) {
        if (w.keep[static_cast<std::size_t>(j)]) c[to++] = c[j];
        else folded += std::fabs(c[j]);
      }
      (*rem[g])[i] = up((*rem[g])[i] + folded);
    }
  return budget;
}

// A long form held in a column, with its remainder.
struct Long {
  const double* a;  // centre a[0], coefficients a[1..D-1]
  Eigen::Index D;
  double e;
  // sum_j |a_j| (any summation order: the callers' bounds go through up()).
  double radius() const { return D > 1 ? abs_sum(a + 1, D - 1) : 0.0; }
};

using CMap = Eigen::Map<const Eigen::VectorXd>;
using VMap = Eigen::Map<Eigen::VectorXd>;
// A bound of sum_j |fl(c y_j)| from c and sum_j |y_j|: each |fl(c y_j)| <= (1 + u) |c| |y_j|.
inline double product_magnitude(double c, double sum_abs) { return std::fabs(c) * sum_abs * (1.0 + 0x1p-50); }

// out = alpha * x + zeta, returning the rounding bound of the operation.
double affine_map(const Long& x, double alpha, double zeta, double* out) {
  VMap(out, x.D) = alpha * CMap(x.a, x.D);
  double acc = product_magnitude(alpha, abs_sum(x.a, x.D));
  out[0] += zeta;
  acc += std::fabs(out[0]);
  return kU * acc;
}

// out = alpha x + zeta for the linearization L of g over the range of x; returns
// the remainder alpha e_x + delta (+ rounding).
double linearized_long(const Long& x, const affine_detail::Linearization& L, double* out) {
  const double zeta = 0.5 * L.lower + 0.5 * L.upper;
  const double delta = std::max((Interval(L.upper) - Interval(zeta)).hi(), (Interval(zeta) - Interval(L.lower)).hi());
  const double rnd = affine_map(x, L.alpha, zeta, out);
  return up(std::fabs(L.alpha) * x.e + delta + rnd);
}

// The activation Fns over the range of x, linearized (affine_detail::linearize):
// out = alpha x + zeta and the remainder alpha e_x + delta (+ rounding) returned.
template <class Fns>
double activation_long(const Long& x, double* out) {
  const double R = up(x.radius() + x.e);
  const Interval X = Interval::outward(x.a[0] - R, x.a[0] + R);
  if (!std::isfinite(X.lo()) || !std::isfinite(X.hi())) {
    const Interval fallback = Fns::range();
    std::fill(out, out + x.D, 0.0);
    out[0] = fallback.mid();
    return up(std::max(fallback.hi() - out[0], out[0] - fallback.lo()));
  }
  return linearized_long(x, affine_detail::linearize<Fns>(X), out);
}

// A 1.1 activation (verify/activation_bounds.hpp) of x: its value (slope = false)
// or its slope g' (slope = true), linearized over the range of x.
double generic_activation_long(const Long& x, Activation a, double p, bool slope, double* out) {
  const double R = up(x.radius() + x.e);
  const Interval X = Interval::outward(x.a[0] - R, x.a[0] + R);
  if (!std::isfinite(X.lo()) || !std::isfinite(X.hi())) {
    const Interval v = slope ? activation_slope_over(a, p, X) : activation_value_over(a, p, X);
    std::fill(out, out + x.D, 0.0);
    if (!std::isfinite(v.lo()) || !std::isfinite(v.hi())) return std::numeric_limits<double>::infinity();
    out[0] = v.mid();
    return up(std::max(v.hi() - out[0], out[0] - v.lo()));
  }
  return linearized_long(x, slope ? linearize_activation_slope(a, p, X) : linearize_activation(a, p, X), out);
}

// out = 1 - x^2 (tanh') or x - x^2 (sigmoid'), keeping sum a_j^2 eps_j^2 centred;
// returns the remainder.
double slope_from_value(const Long& t, bool sigmoid_form, double* out) {
  const Eigen::Index n = t.D - 1;
  const CMap lin(t.a + 1, n);
  const double c = t.a[0];
  const double SA = abs_sum(t.a + 1, n);
  // x^2 = c^2 + sum 2 c a_j eps_j + (sum a_j eps_j)^2 + [rem], and the square lies
  // in [0, SAu^2] (SAu >= sum |a_j|): centre h = SAu^2 / 2, radius max(h, SAu^2 - h);
  // rem = 2 (|c| + SA) e + e^2. SA is a sum of n nonnegative terms: the exact value
  // lies below SA / (1 - gamma_{n+1}).
  const double g = gamma(static_cast<double>(n + 2));
  const double SAu = (Interval(SA) / Interval(1.0 - g)).hi();
  const double h = 0.5 * (SAu * SAu);
  const double quad = std::max(h, ((Interval(SAu) * Interval(SAu)) - Interval(h)).hi());
  const double cc = c * c;
  const double sq_c = cc + h;
  double acc = cc + h + std::fabs(sq_c);
  if (sigmoid_form) {
    out[0] = c - sq_c;
    VMap(out + 1, n) = lin - (2.0 * c) * lin;
    acc += product_magnitude(2.0 * c, SA);
  } else {
    out[0] = 1.0 - sq_c;
    VMap(out + 1, n) = (-2.0 * c) * lin;
  }
  acc += std::fabs(out[0]) + abs_sum(out + 1, n);
  const double rem = quad + 2.0 * (std::fabs(c) + SA) * t.e + t.e * t.e;
  return up(rem + (sigmoid_form ? t.e : 0.0) + kU * acc);
}

// out = s * y for a slope s (shared rows only) and a tangent form y (shared rows
// yS, own rows yO): shared part s_c yS + y_c s, own part s_c yO; returns the
// remainder.
double split_product(const Long& s, const double* yS, const double* yO, Eigen::Index Do, double ye, double* outS,
                     double* outO) {
  const double sc = s.a[0], yc = yS[0];
  const Eigen::Index n = s.D - 1;
  outS[0] = sc * yc;
  const double ss = abs_sum(s.a + 1, n);
  const double syS = abs_sum(yS + 1, n);
  VMap(outS + 1, n) = sc * CMap(yS + 1, n) + yc * CMap(s.a + 1, n);
  double acc = std::fabs(outS[0]) + product_magnitude(sc, syS) + product_magnitude(yc, ss) +
               abs_sum(outS + 1, n);
  double syO = 0;
  if (Do > 0) {
    syO = abs_sum(yO, Do);
    VMap(outO, Do) = sc * CMap(yO, Do);
    acc += product_magnitude(sc, syO);
  }
  // The bilinear part (ls + es)(ly + ey) by polarization: the slope and the
  // tangent follow the same inputs, so their sign patterns are far from
  // independent and the range is much narrower than (|ls| + es)(|ly| + ey).
  // The slope has no own-row coefficients: those rows are the tangent's tail.
  const affine_detail::Bilinear bl = affine_detail::bilinear_part(
      s.a + 1, yS + 1, n, 0, syO, ss, syS + syO, s.e, ye, static_cast<std::size_t>(n + Do + 2));
  outS[0] += bl.mid;
  acc += std::fabs(outS[0]) + std::fabs(bl.mid);
  const double rem = std::fabs(sc) * ye + std::fabs(yc) * s.e + bl.rad;
  return up(rem + kU * acc);
}

// ---------------------------------------------------------------------------
// Second- and third-order forms. Rows 1..d are the input symbols (L), rows
// d+1..d+md their monomials (Q, affine_detail::monomial_index), in a third-order
// pass rows d+md+1..d+md+mc their cubic symbols (affine_detail::cubic_index),
// the rest fresh symbols; H is every row after L, and H' every row after Q. The
// products of the input parts are kept as monomials (L L) and, in a third-order
// pass, as cubic symbols (L Q, L L L) instead of going to a fresh symbol, so
// that the curvature of all neurons is carried with its sign and what remains
// for fresh symbols is of third order (fourth in a third-order pass, but for
// the products with fresh symbols).
struct Rows {
  Eigen::Index d = 0, md = 0, mc = 0;  // input symbols, monomials, cubic symbols (0: not kept)
  // |H'|: the rows after the monomials of a column of D rows.
  double after_monomials(const double* a, Eigen::Index D) const {
    const Eigen::Index from = 1 + d + md;
    return D > from ? abs_sum(a + from, D - from) : 0.0;
  }
  double monomials(const double* a, Eigen::Index D) const {
    return md > 0 ? abs_sum(a + 1 + d, std::min(md, D - 1 - d)) : 0.0;
  }
};

// out += a L_x Q_y as linear and cubic terms where the pass keeps cubic symbols;
// returns the magnitudes for the rounding term (0 where it does not).
double add_linear_times_monomials(const Rows& r, const double* x, const double* y, double a, double* out) {
  if (r.mc == 0) return 0.0;
  return affine_detail::add_linear_times_monomials(x + 1, y + 1 + r.d, r.d, a, out + 1, out + 1 + r.d + r.md);
}

// What a neuron's Taylor forms share, from its pre-activation x: the input
// part's and the rest's magnitudes l = |L| and h = |H|, the bound R of
// |delta| = |x - c|, x's range X = c +- R, and the library function (tanh or
// sigmoid: Fns::base) at the centre and over X. The value's and the slope's
// second- and third-order forms take it from one evaluation.
struct Expansion {
  double l = 0, h = 0, R = 0;
  Interval X, base_c, base_X;
  bool finite = false;  // X finite; the forms are not made otherwise
};
template <class Fns>
Expansion expansion(const Long& x, const Rows& rows) {
  Expansion ex;
  ex.l = abs_sum(x.a + 1, rows.d);
  ex.h = abs_sum(x.a + 1 + rows.d, x.D - 1 - rows.d);
  ex.R = up(ex.l + ex.h + x.e);
  ex.X = Interval::outward(x.a[0] - ex.R, x.a[0] + ex.R);
  ex.finite = std::isfinite(ex.X.lo()) && std::isfinite(ex.X.hi());
  if (ex.finite) {
    ex.base_c = Fns::base(Interval(x.a[0]));
    ex.base_X = Fns::base(ex.X);
  }
  return ex;
}

// g(x) for the activation Fns by its second-order Taylor expansion at the centre
// c: with delta = x - c = L + H + E (|delta| <= D),
//   g(x) = g(c) + g1(c) delta + g2(c) delta^2 / 2 + g3(xi) delta^3 / 6
// (gk the k-th derivative, xi in x's range), and
// delta^2 = L^2 + 2 L Q + 2 L (H' + E) + (H + E)^2: kept g(c) + g1(c) (L + H) +
// g2(c) (L^2 + 2 L Q) / 2 (L Q only in a third-order pass), the rest bounded.
// The cubic term is economized (Chebyshev): for |delta| <= D,
// delta^3 = (3/4) D^2 delta + f(delta) with |f| <= D^3 / 4 (f is D^3 T_3(delta / D)
// / 4), so for any number gamma
//   g3(xi) delta^3 / 6 = gamma D^2 / 8 delta + gamma f / 6 + (g3(xi) - gamma) delta^3 / 6,
// and with gamma the midpoint of g3's range over x's range the linear coefficient
// takes gamma D^2 / 8 and the rest is |gamma| D^3 / 24 + max |g3 - gamma| D^3 / 6
// (the midpoint minimizes it: the second term falls at 1/6 per unit of gamma
// where the first grows at 1/24), about a quarter of max |g3| D^3 / 6 where g3
// varies little over it. gamma = 0 (the plain
// Taylor rest) where that is smaller. Returns the remainder (inf where not
// finite); where it would not be below `beat`, writes nothing and returns inf.
template <class Fns>
double activation_second(const Long& x, const Rows& rows, const Expansion& ex, double* out,
                         double beat = std::numeric_limits<double>::infinity()) {
  if (!ex.finite) return std::numeric_limits<double>::infinity();
  const Eigen::Index d = rows.d;
  const double l = ex.l, q = ex.h, R = ex.R;
  const affine_detail::Derivatives F = Fns::from_base(Interval(x.a[0]), ex.base_c);
  const Interval F3 = Fns::g3_over_base(ex.base_X);
  const double R3 = R * R * R;
  const double g3 = std::max(std::fabs(F3.lo()), std::fabs(F3.hi()));
  double rest = g3 * R3 / 6;
  Interval K = F.g1;  // the linear coefficient
  {
    const double gamma3 = F3.mid();
    const Interval dev = F3 - Interval(gamma3);
    const double econ = std::fabs(gamma3) * R3 / 24 + std::max(std::fabs(dev.lo()), std::fabs(dev.hi())) * R3 / 6;
    if (std::isfinite(gamma3) && econ < rest) {
      rest = econ;
      K = F.g1 + Interval(gamma3) * sqr(Interval(R)) / Interval(8.0);
    }
  }
  const double a0 = F.g.mid(), a1 = K.mid(), a2 = 0.5 * F.g2.mid();
  const double r0 = std::max((F.g - Interval(a0)).hi(), (Interval(a0) - F.g).hi());
  const double r1 = std::max((K - Interval(a1)).hi(), (Interval(a1) - K).hi());
  const Interval H2 = Interval(0.5) * F.g2;
  const double r2 = std::max((H2 - Interval(a2)).hi(), (Interval(a2) - H2).hi());
  const double qe = q + x.e;
  // 2 L (H + E) less the kept 2 L Q.
  const double lq = rows.mc > 0 ? rows.monomials(x.a, x.D) : 0.0;
  const double cross = rows.mc > 0 ? 2 * l * (rows.after_monomials(x.a, x.D) + x.e) : 2 * l * qe;
  // (H + E)^2 lies in [0, qe^2]: a2 qe^2 / 2 joins the centre, and the rest is
  // |a2| qe^2 / 2 (and r2 qe^2 for a2's own radius).
  const double sq = a2 * (qe * qe) * 0.5;
  const double rem = r0 + r1 * (l + q) + (std::fabs(a1) + r1) * x.e + r2 * (l * l + 2 * l * lq) +
                     (std::fabs(a2) + r2) * cross + (0.5 * std::fabs(a2) + r2) * (qe * qe) + rest;
  if (!(rem < beat)) return std::numeric_limits<double>::infinity();  // (NaN: inf too)
  VMap(out, x.D) = a1 * CMap(x.a, x.D);
  double acc = product_magnitude(a1, l + q) + 2 * std::fabs(sq);  // sq's two roundings
  double centre = a0 + sq;
  acc += affine_detail::add_monomials(x.a + 1, x.a + 1, d, a2, out + 1 + d, centre);
  acc += add_linear_times_monomials(rows, x.a, x.a, 2 * a2, out);
  out[0] = centre;
  acc += std::fabs(centre) + abs_sum(out + 1, x.D - 1);
  // At most 16 roundings in each term of rem; the magnitudes' sums within gamma.
  return up(rem * (1 + gamma(static_cast<double>(x.D + 16))) + 2 * kU * acc);
}

// g(x) for the activation Fns by its third-order Taylor expansion at the centre,
// in a third-order pass: with delta = L + H + E as above,
//   g(x) = g(c) + g1(c) delta + g2(c) delta^2 / 2 + g3(c) delta^3 / 6 + g4(xi) delta^4 / 24,
// kept g(c) + g1(c) (L + H) + g2(c) (L^2 + 2 L Q) / 2 + g3(c) L^3 / 6, and bounded
// the rest: delta^2's 2 L (H' + E) + (H + E)^2, delta^3 - L^3 (at most
// (l + w)^3 - l^3 for |L| <= l, |H + E| <= w) and g4(xi) D^4 / 24, one-sided
// and economized (below). Each kept coefficient is an interval's midpoint, its radius times the
// term's bound in the remainder. Returns the remainder (inf where not finite or
// where Fns has no fourth derivative), and the magnitude of the kept cube in
// kept. A form whose remainder plus half its kept cube is not below `beat` is
// not written (inf returned): the caller would not take it.
template <class Fns>
double activation_third(const Long& x, const Rows& rows, const Expansion& ex, double* out, double* kept,
                        double beat = std::numeric_limits<double>::infinity()) {
  if (!affine_detail::FourthDerivative<Fns>::kHas || rows.mc == 0 || !ex.finite)
    return std::numeric_limits<double>::infinity();
  const Eigen::Index d = rows.d;
  const double l = ex.l, h = ex.h, R = ex.R;
  const affine_detail::Derivatives F = Fns::from_base(Interval(x.a[0]), ex.base_c);
  const Interval F4 = affine_detail::FourthDerivative<Fns>::over_base(ex.base_X);
  const Interval H3 = Fns::g3_at(F) / Interval(6.0);
  const double a0 = F.g.mid(), a1 = F.g1.mid(), a3 = H3.mid();
  auto radius = [](const Interval& I, double m) { return std::max((I - Interval(m)).hi(), (Interval(m) - I).hi()); };
  const double r0 = radius(F.g, a0), r1 = radius(F.g1, a1), r3 = radius(H3, a3);
  const double lq = rows.monomials(x.a, x.D), hp = rows.after_monomials(x.a, x.D);
  const double w = h + x.e, l3 = l * l * l, lw = l + w;
  *kept = std::fabs(a3) * l3;
  const double rest = r0 + r1 * (l + h) + (std::fabs(a1) + r1) * x.e +  // linear
                      r3 * l3 + (std::fabs(a3) + r3) * (lw * lw * lw - l3);  // cube
  // delta^2's rest: 2 L (H' + E), and (H + E)^2 in [0, w^2], whose midpoint
  // times the coefficient joins the centre.
  const double sq_kept = l * l + 2 * l * lq, sq_cross = 2 * l * (hp + x.e), w2 = w * w;
  // The fourth-order term g4(xi) delta^4 / 24, delta^4 in [0, R^4]: for any
  // number gamma, with delta^4 = R^2 delta^2 - R^4 / 8 + R^4 T_4(delta / R) / 8
  // (Chebyshev, |T_4| <= 1),
  //   g4(xi) delta^4 / 24 = gamma R^2 delta^2 / 24 - gamma R^4 / 192
  //                         + gamma R^4 T_4 / 192 + (g4(xi) - gamma) delta^4 / 24:
  // the first joins delta^2's coefficient g2 / 2, the second the centre, the
  // third is at most |gamma| R^4 / 192, and the last, a number of F4 - gamma
  // times one of [0, R^4], lies in [min(0, F4 - gamma), max(0, F4 - gamma)] R^4 / 24,
  // whose midpoint joins the centre. gamma = 0 keeps the plain Taylor rest, one-
  // sided; gamma = the end of F4 nearest 0 halves its width or better where g4
  // keeps its sign. The smaller remainder is taken.
  const Interval R2 = sqr(Interval(R)), R4 = sqr(R2);
  struct Fourth {
    Interval H2;         // delta^2's coefficient
    double a2, m4, rem;  // its midpoint, the centre's share (with a2 w^2 / 2), the remainder
  };
  auto fourth = [&](double g) {
    Fourth q;
    q.H2 = Interval(0.5) * F.g2 + Interval(g) * R2 / Interval(24.0);
    q.a2 = q.H2.mid();
    const Interval dev = F4 - Interval(g);
    const Interval C = Interval(std::min(0.0, dev.lo()), std::max(0.0, dev.hi())) * Interval(R4.hi()) / Interval(24.0) -
                       Interval(g) * R4 / Interval(192.0);
    const double r2 = radius(q.H2, q.a2), sq = q.a2 * w2 * 0.5;
    q.m4 = C.mid() + sq;
    q.rem = rest + r2 * sq_kept + (std::fabs(q.a2) + r2) * sq_cross + (0.5 * std::fabs(q.a2) + r2) * w2 +
            radius(C, C.mid()) + (Interval(std::fabs(g)) * Interval(R4.hi()) / Interval(192.0)).hi() +
            4 * kU * (std::fabs(C.mid()) + std::fabs(sq));  // sq's roundings and the sum's
    return q;
  };
  Fourth q = fourth(0.0);
  const double g4 = F4.lo() > 0 ? F4.lo() : F4.hi() < 0 ? F4.hi() : 0.0;
  if (g4 != 0) {
    const Fourth e = fourth(g4);
    if (e.rem < q.rem) q = e;
  }
  const double rem = q.rem, a2 = q.a2;
  if (!std::isfinite(rem) || !(rem + 0.5 * *kept < beat)) return std::numeric_limits<double>::infinity();
  VMap(out, x.D) = a1 * CMap(x.a, x.D);
  double acc = product_magnitude(a1, l + h) + std::fabs(q.m4);
  double centre = a0 + q.m4;
  acc += affine_detail::add_monomials(x.a + 1, x.a + 1, d, a2, out + 1 + d, centre);
  acc += add_linear_times_monomials(rows, x.a, x.a, 2 * a2, out);
  acc += affine_detail::add_linear_cubed(x.a + 1, d, a3, out + 1, out + 1 + d + rows.md);
  out[0] = centre;
  acc += std::fabs(centre) + abs_sum(out + 1, x.D - 1);
  // At most 16 roundings in each term of rem (the cube's difference: a bound of
  // 3 l^2 w + 3 l w^2 + w^3 computed as lw^3 - l^3, whose rounding is within
  // 16 u of lw^3); the magnitudes' sums within gamma.
  return up((rem + 16 * kU * (lw * lw * lw) * (std::fabs(a3) + r3)) * (1 + gamma(static_cast<double>(x.D + 16))) +
            2 * kU * acc);
}

// out = 1 - t^2 (tanh') or t - t^2 (sigmoid') from the value t, with L_t^2 as
// monomials (and 2 L_t Q_t as cubic symbols in a third-order pass):
// t^2 = c^2 + 2 c (L + H) + L^2 + 2 L Q + 2 L H' + H^2 + [2 (c + L + H) E + E^2],
// H^2 in [0, h^2] centred. Returns the remainder.
double slope_from_value_second(const Long& t, const Rows& rows, bool sigmoid_form, double* out) {
  const Eigen::Index d = rows.d;
  const Eigen::Index n = t.D - 1;
  const double c = t.a[0];
  const double l = abs_sum(t.a + 1, d), rq = abs_sum(t.a + 1 + d, n - d);
  const double g = gamma(static_cast<double>(n + 2));
  const double ru = (Interval(rq) / Interval(1.0 - g)).hi(), lu = (Interval(l) / Interval(1.0 - g)).hi();
  // The part of H that multiplies L in the rest: H' where 2 L Q is kept.
  const double rc = rows.mc > 0 ? (Interval(rows.after_monomials(t.a, t.D)) / Interval(1.0 - g)).hi() : ru;
  const double h = 0.5 * (ru * ru);
  const double quad = std::max(h, ((Interval(ru) * Interval(ru)) - Interval(h)).hi());
  double centre = -(c * c + h);
  double acc = c * c + h + std::fabs(centre);
  if (sigmoid_form) {
    VMap(out + 1, n) = CMap(t.a + 1, n) - (2.0 * c) * CMap(t.a + 1, n);
    acc += product_magnitude(2.0 * c, l + rq) + l + rq;
    centre += c;
  } else {
    VMap(out + 1, n) = (-2.0 * c) * CMap(t.a + 1, n);
    centre += 1.0;
  }
  acc += std::fabs(centre);
  acc += affine_detail::add_monomials(t.a + 1, t.a + 1, d, -1.0, out + 1 + d, centre);
  acc += add_linear_times_monomials(rows, t.a, t.a, -2.0, out);
  out[0] = centre;
  acc += std::fabs(out[0]) + abs_sum(out + 1, n);
  const double rem = quad + 2 * lu * rc + 2.0 * (std::fabs(c) + lu + ru) * t.e + t.e * t.e;
  return up(rem + (sigmoid_form ? t.e : 0.0) + 2 * kU * acc);
}

// split_product with L_s L_y as monomials (and L_s Q_y + Q_s L_y as cubic
// symbols in a third-order pass): the bilinear rest is
// L_s (H'_y + E_y) + (H'_s + E_s) L_y + (H_s + E_s)(H_y + E_y), the last product
// by polarization (H' = H where L Q is not kept). Returns the remainder; where
// it would not be below `beat` (the first-order product's), writes nothing and
// returns inf.
double split_product_second(const Long& s, const double* yS, const double* yO, Eigen::Index Do, double ye,
                            const Rows& rows, double* outS, double* outO, double beat) {
  const Eigen::Index d = rows.d;
  const double sc = s.a[0], yc = yS[0];
  const Eigen::Index n = s.D - 1;
  const double ls = abs_sum(s.a + 1, d), rs = abs_sum(s.a + 1 + d, n - d);
  const double ly = abs_sum(yS + 1, d), ryS = abs_sum(yS + 1 + d, n - d);
  const double syO = Do > 0 ? abs_sum(yO, Do) : 0.0;
  const affine_detail::Bilinear bl = affine_detail::bilinear_part(
      s.a + 1 + d, yS + 1 + d, n - d, 0, syO, rs, ryS + syO, s.e, ye, static_cast<std::size_t>(n + Do + 2));
  const double hs = rows.mc > 0 ? rows.after_monomials(s.a, s.D) : rs;
  const double hy = rows.mc > 0 ? rows.after_monomials(yS, s.D) : ryS;
  const double g = 1 + gamma(static_cast<double>(n + Do + 4));
  const double cross = ls * g * (hy + syO + ye) * g + (hs + s.e) * g * ly * g;
  const double rem = std::fabs(sc) * ye + std::fabs(yc) * s.e + bl.rad + cross;
  // The rounding term only adds: a form that cannot beat `beat` is not written.
  if (!(rem * (1 + 8 * kU) < beat)) return std::numeric_limits<double>::infinity();
  double centre = sc * yc;
  VMap(outS + 1, n) = sc * CMap(yS + 1, n) + yc * CMap(s.a + 1, n);
  double acc = std::fabs(centre) + product_magnitude(sc, ly + ryS) + product_magnitude(yc, ls + rs);
  if (Do > 0) {
    VMap(outO, Do) = sc * CMap(yO, Do);
    acc += product_magnitude(sc, syO);
  }
  acc += abs_sum(outS + 1, n);
  acc += affine_detail::add_monomials(s.a + 1, yS + 1, d, 1.0, outS + 1 + d, centre);
  acc += add_linear_times_monomials(rows, s.a, yS, 1.0, outS);
  acc += add_linear_times_monomials(rows, yS, s.a, 1.0, outS);
  centre += bl.mid;
  outS[0] = centre;
  acc += 2 * std::fabs(centre) + std::fabs(bl.mid) + abs_sum(outS + 1, n);
  return up(rem * (1 + 8 * kU) + 2 * kU * acc);
}

// The second-order form of the activation Fns into scratch, and in a
// third-order pass the third-order one; each replaces the form in out
// (remainder rem) where its remainder is smaller, the third-order one's counted
// with half the magnitude of the cube it keeps: the second-order form bounds
// the cube economized, in a quarter of it, and the kept cube's symbols cancel in
// part across neurons (half: on the trained PMSM and cart-pole models' boxes
// of 1/16 of the domain per axis, tighter than 0 or 1; only tightness depends
// on it).
template <class Fns>
void second_order_into(const Long& pre, const Rows& rows, const Expansion& ex, double* out, double* scratch,
                       double& rem) {
  const double e2 = activation_second<Fns>(pre, rows, ex, scratch, rem);
  if (e2 < rem) {
    std::copy(scratch, scratch + pre.D, out);
    rem = e2;
  }
  if (rows.mc == 0) return;
  double kept = 0;
  const double e3 = activation_third<Fns>(pre, rows, ex, scratch, &kept, rem);
  if (e3 + 0.5 * kept < rem) {
    std::copy(scratch, scratch + pre.D, out);
    rem = e3;
  }
}

// A short form from a long one: the first d symbols kept, the rest folded in.
Affine fold(const double* a, Eigen::Index D, int d, double e, double scale, double offset) {
  Affine x;
  x.c = a[0];
  for (int j = 0; j < d; ++j) x.a[j] = a[j + 1];
  double extra = 0;
  for (Eigen::Index j = d + 1; j < D; ++j) extra += std::fabs(a[j]);
  x.e = up(e + extra);
  x = scaled(x, scale);
  return offset != 0 ? x + Affine(offset) : x;
}

int active_symbols(const Affine& x) {
  for (int i = kAffineSymbols; i > 0; --i)
    if (x.a[i - 1] != 0) return i;
  return 0;
}

}  // namespace

namespace {
const BounderOptions kDefaultBounderOptions;
thread_local const BounderOptions* t_bounder_options = nullptr;
}  // namespace

ScopedBounderOptions::ScopedBounderOptions(const BounderOptions& o) : previous_(t_bounder_options) {
  t_bounder_options = &o;
}
ScopedBounderOptions::~ScopedBounderOptions() { t_bounder_options = previous_; }
const BounderOptions& ScopedBounderOptions::current() {
  return t_bounder_options ? *t_bounder_options : kDefaultBounderOptions;
}

const char* fresh_symbols_name(FreshSymbols f) {
  return f == FreshSymbols::kAll ? "all" : f == FreshSymbols::kValues ? "values" : "none";
}

namespace {

// The zonotope pass itself, on the inputs' short forms: leaves the outputs' long
// forms (before output scaling) in w.V (values) and w.T[q] (tangent q), with
// their row counts.
// A thread's workspaces, one per row layout (shared rows, own rows). The
// buffers' row counts fix where each column lies, and with it how Eigen's
// vectorized kernels group their sums: a workspace shared by networks of
// different sizes would round a network's pass differently depending on what
// the thread evaluated before, and the verifier's results would depend on the
// thread schedule and on earlier runs in the process. Kept for the last eight
// layouts (a model has two networks).
struct WorkspaceCache {
  std::vector<std::pair<std::pair<Eigen::Index, Eigen::Index>, std::unique_ptr<Workspace>>> entries;
  Workspace& get(Eigen::Index shared_rows, Eigen::Index own_rows) {
    const std::pair<Eigen::Index, Eigen::Index> key{shared_rows, own_rows};
    for (auto& [k, w] : entries)
      if (k == key) return *w;
    if (entries.size() >= 8) entries.erase(entries.begin());
    entries.emplace_back(key, std::make_unique<Workspace>());
    return *entries.back().second;
  }
};

struct PassShape {
  int d = 0;                        // input symbols in use (rows 1..d)
  Eigen::Index Md = 0, Mc = 0;      // their monomials (rows d+1..d+Md) and cubic symbols (the next Mc)
  Eigen::Index D0 = 1, Ds = 1, Do = 0;  // rows: input block, shared block end, own rows per tangent group
  Workspace* w = nullptr;           // the workspace holding the pass's forms
};

PassShape forward_pass(const Network& net, const Vec<Affine>& v, const Mat<Affine>& dv, WorkspaceCache& cache) {
  const BounderOptions& settings = ScopedBounderOptions::current();
  const FreshSymbols mode = settings.fresh_symbols;
  const Eigen::Index k0 = net.input_width(), p = dv.cols();
  int d = 0;
  for (Eigen::Index i = 0; i < v.size(); ++i) d = std::max(d, active_symbols(v[i]));
  for (Eigen::Index i = 0; i < dv.size(); ++i) d = std::max(d, active_symbols(dv(i)));
  // Second order: the inputs' monomials follow them (rows d+1..d+Md); third
  // order: their cubic symbols follow those (Mc rows), for at most
  // settings.third_order_inputs input symbols.
  const bool so = settings.second_order;
  const Eigen::Index Md = so ? affine_detail::monomial_count(d) : 0;
  const bool third = so && d > 0 && d <= settings.third_order_inputs && d <= affine_detail::kMaxCubicInputs;
  const Eigen::Index Mc = third ? affine_detail::cubic_count(d) : 0;
  const Eigen::Index D0 = 1 + d + Md + Mc;
  const Rows rows{d, Md, Mc};

  // Row capacities: shared rows (D0 and the activations' fresh symbols), own rows
  // of each tangent group (its products' fresh symbols).
  Eigen::Index Smax = D0, Omax = 0, kmax = k0;
  for (const Layer& layer : net.layers) {
    const Eigen::Index k = layer.weight.rows();
    kmax = std::max(kmax, k);
    if (layer.activation == Activation::kIdentity) continue;
    if (mode != FreshSymbols::kNone) Smax += k;
    if (mode == FreshSymbols::kAll) Omax += k;
  }
  Workspace& w = cache.get(Smax, Omax);
  const std::size_t P = static_cast<std::size_t>(p);
  w.T.resize(P);
  w.Tn.resize(P);
  w.dP.resize(P);
  for (Forms* f : {&w.V, &w.Vn, &w.P}) f->reserve(Smax, kmax);
  for (std::size_t q = 0; q < P; ++q)
    for (Split* f : {&w.T[q], &w.Tn[q], &w.dP[q]}) {
      f->S.reserve(Smax, kmax);
      f->O.reserve(std::max<Eigen::Index>(Omax, 1), kmax);
    }
  w.slope.resize(static_cast<std::size_t>(Smax));
  if (so) {
    w.alt2.resize(static_cast<std::size_t>(Smax));
    w.tmpS.resize(static_cast<std::size_t>(Smax));
  }

  // z_0 = (v - mean) / std and its tangents dv / std.
  auto put = [&](const Affine& a, Forms& f, Eigen::Index col) {
    f.C(0, col) = a.c;
    for (int j = 0; j < d; ++j) f.C(1 + j, col) = a.a[j];
    for (Eigen::Index j = 1 + d; j < D0; ++j) f.C(j, col) = 0.0;
    f.e[col] = a.e;
  };
  for (Eigen::Index i = 0; i < k0; ++i) {
    put(divided(v[i] - Affine(net.input_mean[i]), net.input_std[i]), w.V, i);
    for (Eigen::Index q = 0; q < p; ++q) put(divided(dv(i, q), net.input_std[i]), w.T[static_cast<std::size_t>(q)].S, i);
  }

  Eigen::Index Ds = D0, Do = 0;
  const Eigen::Index budget = std::max(0, settings.fresh_symbol_budget);
  std::vector<Forms*> shared_groups;
  std::vector<Eigen::VectorXd*> shared_rems;
  for (const Layer& layer : net.layers) {
    const Eigen::MatrixXd Wabs = layer.weight.cwiseAbs();
    const Eigen::Index k = layer.weight.rows();
    const bool nonlinear = layer.activation != Activation::kIdentity;
    const bool fresh_values = nonlinear && mode != FreshSymbols::kNone;
    const bool fresh_tangents = nonlinear && mode == FreshSymbols::kAll;
    const Eigen::Index Dsn = Ds + (fresh_values ? k : 0), Don = Do + (fresh_tangents ? k : 0);
    multiply(layer.weight, Wabs, w.V, Ds, Dsn, w.P);
    for (std::size_t q = 0; q < P; ++q) multiply_split(layer.weight, Wabs, w.T[q], Ds, Dsn, Do, Don, w.dP[q]);
    // Bias.
    for (Eigen::Index i = 0; i < k; ++i) {
      w.P.C(0, i) += layer.bias[i];
      w.P.e[i] = up(w.P.e[i] + kU * std::fabs(w.P.C(0, i)));
    }
    double* slope = w.slope.data();
    for (Eigen::Index i = 0; i < k; ++i) {
      const Long pre{w.P.C.col(i).data(), Dsn, w.P.e[i]};
      double* out = w.Vn.C.col(i).data();
      double& out_e = w.Vn.e[i];
      out_e = 0;
      double slope_e = 0;
      switch (layer.activation) {
        case Activation::kIdentity:
          std::copy(pre.a, pre.a + Dsn, out);
          out_e = pre.e;
          std::fill(slope, slope + Dsn, 0.0);
          slope[0] = 1.0;
          break;
        case Activation::kTanh:
        case Activation::kSigmoid: {
          const bool sg = layer.activation == Activation::kSigmoid;
          double rem = sg ? activation_long<affine_detail::SigmoidFns>(pre, out)
                          : activation_long<affine_detail::TanhFns>(pre, out);
          // tanh or sigmoid at the centre and over the range, for all four Taylor forms.
          Expansion ex;
          if (so) {
            ex = sg ? expansion<affine_detail::SigmoidFns>(pre, rows) : expansion<affine_detail::TanhFns>(pre, rows);
            if (sg) second_order_into<affine_detail::SigmoidFns>(pre, rows, ex, out, w.alt2.data(), rem);
            else second_order_into<affine_detail::TanhFns>(pre, rows, ex, out, w.alt2.data(), rem);
          }
          if (fresh_values) out[Ds + i] = rem; else out_e = rem;
          slope_e = slope_from_value(Long{out, Dsn, out_e}, sg, slope);
          if (so) {
            const double e2 = slope_from_value_second(Long{out, Dsn, out_e}, rows, sg, w.alt2.data());
            if (e2 < slope_e) {
              std::copy(w.alt2.data(), w.alt2.data() + Dsn, slope);
              slope_e = e2;
            }
          }
          if (so) {
            // The slope's own second-order form (its Taylor expansion in the
            // pre-activation), against the one from the value, which also
            // carries the value's fresh symbol (counted with it here).
            // In a third-order pass, the slope's own third-order form too.
            const double own = fresh_values ? std::fabs(slope[Ds + i]) : 0.0;
            bool from_value = true;
            const double e3 =
                sg ? activation_second<affine_detail::SigmoidSlopeFns>(pre, rows, ex, w.alt2.data(), slope_e + own)
                   : activation_second<affine_detail::TanhSlopeFns>(pre, rows, ex, w.alt2.data(), slope_e + own);
            if (e3 < slope_e + own) {
              std::copy(w.alt2.data(), w.alt2.data() + Dsn, slope);
              slope_e = e3;
              from_value = false;
            }
            if (Mc > 0) {
              double kept = 0;
              const double beat = slope_e + (from_value ? own : 0.0);
              const double e4 =
                  sg ? activation_third<affine_detail::SigmoidSlopeFns>(pre, rows, ex, w.alt2.data(), &kept, beat)
                     : activation_third<affine_detail::TanhSlopeFns>(pre, rows, ex, w.alt2.data(), &kept, beat);
              if (e4 + 0.5 * kept < beat) {
                std::copy(w.alt2.data(), w.alt2.data() + Dsn, slope);
                slope_e = e4;
              }
            }
          }
          {
            // The slope linearized directly over the pre-activation's range: a
            // smaller remainder where the centre is moderate (for tanh about 0.3 to
            // 1), where 1 - t^2 from the value form pays the value's radius squared.
            w.alt.resize(static_cast<std::size_t>(Smax));
            const double alt_e = sg ? activation_long<affine_detail::SigmoidSlopeFns>(pre, w.alt.data())
                                    : activation_long<affine_detail::TanhSlopeFns>(pre, w.alt.data());
            if (alt_e < slope_e) {
              std::copy(w.alt.data(), w.alt.data() + Dsn, slope);
              slope_e = alt_e;
            }
          }
          break;
        }
        case Activation::kSoftplus:
          if (layer.activation_param == 1.0) {
            double rem = activation_long<affine_detail::SoftplusFns>(pre, out);
            // sigmoid at the centre and over the range, for the value's and the slope's forms.
            const Expansion ex = so ? expansion<affine_detail::SoftplusFns>(pre, rows) : Expansion{};
            if (so) second_order_into<affine_detail::SoftplusFns>(pre, rows, ex, out, w.alt2.data(), rem);
            if (fresh_values) out[Ds + i] = rem; else out_e = rem;
            slope_e = activation_long<affine_detail::SigmoidFns>(pre, slope);
            if (so) second_order_into<affine_detail::SigmoidFns>(pre, rows, ex, slope, w.alt2.data(), slope_e);
            break;
          }
          [[fallthrough]];  // softplus with beta != 1: the generic bounds
        default: {
          // The 1.1 activations: first-order forms of the value and of the slope
          // (verify/activation_bounds.hpp; the Clarke hull at a kink).
          const double rem = generic_activation_long(pre, layer.activation, layer.activation_param, false, out);
          if (fresh_values) out[Ds + i] = rem; else out_e = rem;
          slope_e = generic_activation_long(pre, layer.activation, layer.activation_param, true, slope);
          break;
        }
      }
      const Long s{slope, Dsn, slope_e};
      for (std::size_t q = 0; q < P; ++q) {
        Split& src = w.dP[q];
        Split& dst = w.Tn[q];
        double* oS = dst.S.C.col(i).data();
        double* oO = dst.O.C.col(i).data();
        double rem = split_product(s, src.S.C.col(i).data(), src.O.C.col(i).data(), Don, src.S.e[i], oS, oO);
        if (so) {
          const double e2 = split_product_second(s, src.S.C.col(i).data(), src.O.C.col(i).data(), Don, src.S.e[i], rows,
                                                 w.tmpS.data(), oO, rem);
          if (e2 < rem) {
            std::copy(w.tmpS.data(), w.tmpS.data() + Dsn, oS);
            rem = e2;
          }
        }
        if (fresh_tangents) {
          oO[Do + i] = rem;
          dst.S.e[i] = 0;
        } else {
          dst.S.e[i] = rem;
        }
      }
    }
    std::swap(w.V, w.Vn);
    std::swap(w.T, w.Tn);
    // Order reduction: the shared rows over all groups at once, each group's own
    // rows on their own (no other group carries them).
    shared_groups.assign({&w.V});
    shared_rems.assign({&w.V.e});
    for (std::size_t q = 0; q < P; ++q) shared_groups.push_back(&w.T[q].S), shared_rems.push_back(&w.T[q].S.e);
    Ds = D0 + reduce_rows(w, shared_groups, shared_rems, D0, Dsn - D0, k, budget);
    Eigen::Index own = Don;
    for (std::size_t q = 0; q < P; ++q) own = reduce_rows(w, {&w.T[q].O}, {&w.T[q].S.e}, 0, Don, k, budget);
    Do = own;
  }
  PassShape shape;
  shape.d = d;
  shape.Md = Md;
  shape.Mc = Mc;
  shape.D0 = D0;
  shape.Ds = Ds;
  shape.Do = Do;
  shape.w = &w;
  return shape;
}

thread_local std::size_t t_next_long_symbol = 0;
thread_local LongMonomials t_long_monomials;

}  // namespace

void set_next_long_symbol(std::size_t next) { t_next_long_symbol = next; }
std::size_t next_long_symbol() { return t_next_long_symbol; }
void set_long_monomials(LongMonomials layout) { t_long_monomials = layout; }
const LongMonomials& long_monomials() { return t_long_monomials; }

template <>
void Network::forward<Affine>(const Vec<Affine>& v, const Mat<Affine>& dv, Vec<Affine>& y, Mat<Affine>& dy) const {
  if (graph) {
    // An ONNX graph: the generic scalar pass (each nonlinear error goes to the
    // remainder; no fresh symbols).
    graph->forward<Affine>(v, dv, y, dy);
    return;
  }
  thread_local WorkspaceCache cache;
  const PassShape sh = forward_pass(*this, v, dv, cache);
  const Workspace& w = *sh.w;
  const int d = sh.d;
  const Eigen::Index Ds = sh.Ds, Do = sh.Do, p = dv.cols();
  const Eigen::Index out = output_width();
  y.resize(out);
  dy.resize(out, p);
  for (Eigen::Index i = 0; i < out; ++i) {
    y[i] = fold(w.V.C.col(i).data(), Ds, d, w.V.e[i], output_scale[i], output_offset[i]);
    for (Eigen::Index q = 0; q < p; ++q) {
      const Split& t = w.T[static_cast<std::size_t>(q)];
      double own = 0;
      for (Eigen::Index j = 0; j < Do; ++j) own += std::fabs(t.O.C(j, i));
      dy(i, q) = fold(t.S.C.col(i).data(), Ds, d, up(t.S.e[i] + own), output_scale[i], 0.0);
    }
  }
}


template <>
void Network::forward<LongAffine>(const Vec<LongAffine>& v, const Mat<LongAffine>& dv, Vec<LongAffine>& y,
                                  Mat<LongAffine>& dy) const {
  // The inputs as short forms (their symbols beyond the short range, if any, are
  // folded into their remainders).
  // With a monomial layout the pass's input symbols must be the layout's (x, u)
  // symbols: inputs that carry other symbols (a closed loop's u = k(x) + v holds
  // the controller's fresh ones) have those folded into their remainders too.
  const int keep = t_long_monomials.nu > 0 ? std::min<int>(kAffineSymbols, static_cast<int>(t_long_monomials.nu))
                                           : kAffineSymbols;
  Vec<Affine> vs(v.size());
  Mat<Affine> dvs(dv.rows(), dv.cols());
  for (Eigen::Index i = 0; i < v.size(); ++i) vs[i] = fold_to_affine(v[i], keep);
  for (Eigen::Index i = 0; i < dv.size(); ++i) dvs(i) = fold_to_affine(dv(i), keep);
  if (graph) {
    // An ONNX graph: the short forms' pass, its results as long forms of the
    // same input symbols (the graph's nonlinear errors are in the remainders).
    Vec<Affine> ys;
    Mat<Affine> dys;
    graph->forward<Affine>(vs, dvs, ys, dys);
    y.resize(ys.size());
    dy.resize(dys.rows(), dys.cols());
    for (Eigen::Index i = 0; i < ys.size(); ++i) y[i] = LongAffine(ys[i]);
    for (Eigen::Index i = 0; i < dys.size(); ++i) dy(i) = LongAffine(dys(i));
    return;
  }
  thread_local WorkspaceCache cache;
  const PassShape sh = forward_pass(*this, vs, dvs, cache);
  const Workspace& w = *sh.w;
  const Eigen::Index p = dv.cols(), shared = sh.Ds - sh.D0;
  // The global symbol numbers: inputs 0..d-1, then this pass's shared fresh
  // symbols, then each tangent group's own.
  const std::size_t base = t_next_long_symbol;
  if (static_cast<std::size_t>(sh.d) > base)
    throw InternalError("Network::forward<LongAffine>: set_next_long_symbol below the input symbols");
  t_next_long_symbol = base + static_cast<std::size_t>(shared + p * sh.Do);
  // The pass's monomials (of its d input symbols) go to the global monomial
  // symbols (of the layout's nu); without a layout they are folded into the remainder.
  // The cubic symbols likewise, where the layout keeps them (else folded).
  const LongMonomials& ml = t_long_monomials;
  const Eigen::Index Md = sh.Md, Mc = sh.Mc;
  const Eigen::Index nu = static_cast<Eigen::Index>(ml.nu);
  const bool place = Md > 0 && ml.nu >= static_cast<std::size_t>(sh.d) &&
                     ml.base + static_cast<std::size_t>(ml.symbols()) <= base;
  if (Md > 0 && !place && ml.nu > 0)
    throw InternalError("Network::forward<LongAffine>: the monomial layout does not hold the pass's inputs");
  const bool place_cubic = place && Mc > 0 && ml.cubic;
  const std::size_t cubic_base = ml.base + static_cast<std::size_t>(affine_detail::monomial_count(nu));
  auto shared_part = [&](const double* col, std::size_t len, LongAffine& out) {
    out.c = col[0];
    out.a.assign(len, 0.0);
    for (int j = 0; j < sh.d; ++j) out.a[static_cast<std::size_t>(j)] = col[1 + j];
    for (Eigen::Index r = 0; r < shared; ++r) out.a[base + static_cast<std::size_t>(r)] = col[sh.D0 + r];
    double folded = 0;
    // The monomial rows exist only in a second-order pass (Md > 0); a
    // first-order pass has none, and its rows after the inputs are fresh
    // symbols (reading them as monomials read past short columns: found by
    // tests/fuzz/fuzz_cert on a certificate without settings.second_order).
    for (Eigen::Index k = 0; Md > 0 && k < sh.d; ++k)
      for (Eigen::Index l = k; l < sh.d; ++l) {
        const double v = col[1 + sh.d + affine_detail::monomial_index(k, l, sh.d)];
        if (place)
          out.a[ml.base + static_cast<std::size_t>(
                              affine_detail::monomial_index(k, l, static_cast<Eigen::Index>(ml.nu)))] = v;
        else
          folded += std::fabs(v);
      }
    for (Eigen::Index k = 0; Mc > 0 && k < sh.d; ++k)
      for (Eigen::Index l = k; l < sh.d; ++l)
        for (Eigen::Index m = l; m < sh.d; ++m) {
          const double v = col[1 + sh.d + Md + affine_detail::cubic_index(k, l, m, sh.d)];
          if (place_cubic)
            out.a[cubic_base + static_cast<std::size_t>(affine_detail::cubic_index(k, l, m, nu))] = v;
          else
            folded += std::fabs(v);
        }
    return folded;
  };
  const Eigen::Index out = output_width();
  y.resize(out);
  dy.resize(out, p);
  for (Eigen::Index i = 0; i < out; ++i) {
    LongAffine t;
    const double fv = shared_part(w.V.C.col(i).data(), base + static_cast<std::size_t>(shared), t);
    t.e = fv > 0 ? up(w.V.e[i] + fv) : w.V.e[i];
    t = scaled(t, output_scale[i]);
    y[i] = output_offset[i] != 0 ? t + LongAffine(output_offset[i]) : t;
    for (Eigen::Index q = 0; q < p; ++q) {
      const Split& g = w.T[static_cast<std::size_t>(q)];
      const std::size_t own = base + static_cast<std::size_t>(shared + q * sh.Do);
      LongAffine dt;
      const double ft = shared_part(g.S.C.col(i).data(), own + static_cast<std::size_t>(sh.Do), dt);
      for (Eigen::Index j = 0; j < sh.Do; ++j) dt.a[own + static_cast<std::size_t>(j)] = g.O.C(j, i);
      dt.e = ft > 0 ? up(g.S.e[i] + ft) : g.S.e[i];
      dy(i, q) = scaled(dt, output_scale[i]);
    }
  }
}

}  // namespace asnde
