#include "verify/affine_bounds.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <queue>
#include <vector>

#include "models/error.hpp"
#include "models/metric_impl.hpp"
#include "models/network_impl.hpp"
#include "models/residual_impl.hpp"
#include "verify/eigen_bounds.hpp"
#include "verify/long_affine.hpp"
#include "verify/residual_bounds.hpp"

namespace asnde {
namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

template void assemble_residual<Affine>(const Model&, const EvalOptions&, const Vec<Affine>&, const Vec<Affine>&,
                                        const Vec<Affine>&, ResidualParts<Affine>&);
template void assemble_residual<LongAffine>(const Model&, const EvalOptions&, const Vec<LongAffine>&,
                                            const Vec<LongAffine>&, const Vec<LongAffine>&, ResidualParts<LongAffine>&);

ResidualParts<Affine> affine_residual(const Model& model, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                                      EvalOptions options) {
  if (!affine_supported(model))
    throw InternalError("affine_residual: more coordinates than affine symbols (" + std::to_string(kAffineSymbols) +
                        ")");
  const int n = model.n, m = model.m;
  auto coordinate = [&](int k) { return lo[k] == hi[k] ? Affine(lo[k]) : Affine::symbol(lo[k], hi[k], k); };
  Vec<Affine> x(n), u(m), udot(m);
  for (int i = 0; i < n; ++i) x[i] = coordinate(i);
  for (int j = 0; j < m; ++j) u[j] = coordinate(n + j), udot[j] = coordinate(n + m + j);
  ResidualParts<Affine> parts;
  const ScopedBounderOptions scope(options.bounder);
  assemble_residual<Affine>(model, options, x, u, udot, parts);
  return parts;
}

namespace {

// The symbols any entry of the upper triangle uses.
std::vector<int> symbols_of(const Mat<Affine>& S) {
  std::vector<int> used;
  for (int k = 0; k < kAffineSymbols; ++k) {
    bool any = false;
    for (Eigen::Index i = 0; i < S.rows() && !any; ++i)
      for (Eigen::Index j = i; j < S.cols() && !any; ++j) any = S(i, j).a[k] != 0;
    if (any) used.push_back(k);
  }
  return used;
}

bool all_finite(const Mat<Affine>& S) {
  for (Eigen::Index i = 0; i < S.size(); ++i)
    if (!S(i).is_finite()) return false;
  return true;
}

Mat<LongAffine> long_forms(const Mat<Affine>& S) {
  Mat<LongAffine> L(S.rows(), S.cols());
  for (Eigen::Index i = 0; i < S.size(); ++i) L(i) = LongAffine(S(i));
  return L;
}

// An upper bound of max_a sum_b e_ab (a bound of ||D||_2 for |D| <= e, e symmetric).
double remainder_norm(const Mat<Affine>& S) {
  Interval worst(0.0);
  for (Eigen::Index i = 0; i < S.rows(); ++i) {
    Interval row(0.0);
    for (Eigen::Index j = 0; j < S.cols(); ++j) row += Interval(i <= j ? S(i, j).e : S(j, i).e);
    worst = Interval(std::max(worst.hi(), row.hi()));
  }
  return worst.hi();
}

// Calls f(V) for the linear part S_lin at every vertex of the used symbols, as a
// symmetric interval matrix (upper triangle mirrored). Without vertex enumeration
// (too many symbols) f is called once with the entries' full ranges and
// `with_remainder` set.
template <class F>
void for_each_vertex(const Mat<Affine>& S, F f) {
  const Eigen::Index n = S.rows();
  const std::vector<int> used = symbols_of(S);
  IMat V(n, n);
  if (static_cast<int>(used.size()) > kMaxVertexSymbols) {
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index j = i; j < n; ++j) V(i, j) = V(j, i) = S(i, j).range();
    f(V, true);
    return;
  }
  const std::size_t count = std::size_t{1} << used.size();
  for (std::size_t mask = 0; mask < count; ++mask) {
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index j = i; j < n; ++j) {
        const Affine& s = S(i, j);
        Interval t(s.c);
        for (std::size_t b = 0; b < used.size(); ++b) {
          const double c = s.a[used[b]];
          t += Interval((mask >> b) & 1 ? c : -c);
        }
        V(i, j) = V(j, i) = t;
      }
    f(V, false);
  }
}

}  // namespace

void affine_lambda_max_bounds(const Mat<Affine>& S, double& lower, double& upper) {
  const Eigen::Index n = S.rows();
  lower = -kInf;
  upper = kInf;
  if (n == 0 || !all_finite(S)) return;
  const double rho = remainder_norm(S);
  double worst = -kInf;
  bool ranged = false;
  for_each_vertex(S, [&](const IMat& V, bool with_remainder) {
    double lo = 0, hi = 0;
    lambda_max_bounds(V, lo, hi, false);  // the set is rotated below
    worst = std::max(worst, hi);
    ranged = with_remainder;
  });
  upper = ranged ? worst : (Interval(worst) + Interval(rho)).hi();
  if (n > 2) upper = std::min(upper, lambda_max_upper_rotated(QuadForms(long_forms(S))));

  // Lower: the Rayleigh quotient at the centre matrix's top eigenvector w.
  Eigen::MatrixXd C(n, n);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i; j < n; ++j) C(i, j) = C(j, i) = S(i, j).c;
  const Eigen::VectorXd w = top_eigenvector(C);
  Interval q0(0.0), rem(0.0), den(0.0);
  Interval q[kAffineSymbols];
  for (Eigen::Index i = 0; i < n; ++i) {
    den += Interval(w[i]) * Interval(w[i]);
    for (Eigen::Index j = 0; j < n; ++j) {
      const Affine& s = i <= j ? S(i, j) : S(j, i);
      const Interval ww = Interval(w[i]) * Interval(w[j]);
      q0 += ww * Interval(s.c);
      for (int k = 0; k < kAffineSymbols; ++k)
        if (s.a[k] != 0) q[k] += ww * Interval(s.a[k]);
      rem += abs(ww) * Interval(s.e);
    }
  }
  Interval num = q0 - rem;
  for (int k = 0; k < kAffineSymbols; ++k) num -= abs(q[k]);
  lower = (Interval(num.lo()) / den).lo();
}

double affine_lambda_min_lower(const Mat<Affine>& S) {
  const Eigen::Index n = S.rows();
  if (n == 0 || !all_finite(S)) return -kInf;
  const double rho = remainder_norm(S);
  double least = kInf;
  bool ranged = false;
  for_each_vertex(S, [&](const IMat& V, bool with_remainder) {
    IMat negV(n, n);
    for (Eigen::Index i = 0; i < V.size(); ++i) negV(i) = -V(i);
    double lo = 0, hi = 0;
    lambda_max_bounds(negV, lo, hi, false);
    least = std::min(least, -hi);
    ranged = with_remainder;
  });
  const double lower = ranged ? least : (Interval(least) - Interval(rho)).lo();
  if (n <= 2) return lower;
  Mat<LongAffine> N = long_forms(S);
  for (Eigen::Index i = 0; i < N.size(); ++i) N(i) = -N(i);
  return std::max(lower, -lambda_max_upper_rotated(QuadForms(N)));
}

BoxBounds affine_box_bounds(const Model& model, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                            EvalOptions options) {
  return affine_box_bounds_from(model, affine_residual(model, lo, hi, options));
}

BoxBounds affine_box_bounds_from(const Model& model, const ResidualParts<Affine>& p) {
  BoxBounds b;
  affine_lambda_max_bounds(p.S, b.r_lower, b.r_upper);
  b.metric_eig_min_lower = affine_lambda_min_lower(p.M);
  double lo_unused = 0, hi_m = kInf;
  affine_lambda_max_bounds(p.M, lo_unused, hi_m);
  b.metric_eig_max_upper = hi_m;
  if (model.m > 0) {
    const Mat<Affine> BtMB = p.B.transpose() * p.M * p.B;
    double l = 0, h = kInf;
    affine_lambda_max_bounds(BtMB, l, h);
    b.b_u_upper = sqrt_up(h);
  } else {
    b.b_u_upper = 0;
  }
  if (model.E.cols() > 0) {
    const Mat<Affine> E = model.E.cast<Affine>();
    const Mat<Affine> EtME = E.transpose() * p.M * E;
    double l = 0, h = kInf;
    affine_lambda_max_bounds(EtME, l, h);
    b.b_w_upper = sqrt_up(h);
  } else {
    b.b_w_upper = 0;
  }
  return b;
}


// ---------------------------------------------------------------------------
// Long forms: the residual with the networks' fresh symbols carried through.

ResidualParts<LongAffine> long_affine_residual(const Model& model, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                                               EvalOptions options) {
  if (!affine_supported(model))
    throw InternalError("long_affine_residual: more coordinates than affine symbols (" +
                        std::to_string(kAffineSymbols) + ")");
  const int n = model.n, m = model.m;
  auto coordinate = [&](int k) {
    return lo[k] == hi[k] ? LongAffine(lo[k]) : LongAffine(Affine::symbol(lo[k], hi[k], k));
  };
  Vec<LongAffine> x(n), u(m), udot(m);
  for (int i = 0; i < n; ++i) x[i] = coordinate(i);
  for (int j = 0; j < m; ++j) u[j] = coordinate(n + j), udot[j] = coordinate(n + m + j);
  // Symbols: x, u, udot; the monomials of (x, u) (second order); the networks' fresh ones.
  const std::size_t nu = static_cast<std::size_t>(n + m), base = static_cast<std::size_t>(n + 2 * m);
  const std::size_t monomials =
      options.bounder.second_order ? static_cast<std::size_t>(affine_detail::monomial_count(n + m)) : 0;
  set_long_monomials(monomials > 0 ? LongMonomials{base, nu} : LongMonomials{});
  set_next_long_symbol(base + monomials);
  ResidualParts<LongAffine> parts;
  const ScopedBounderOptions scope(options.bounder);
  assemble_residual<LongAffine>(model, options, x, u, udot, parts);
  return parts;
}

namespace {

using affine_detail::kU;
using affine_detail::up;



Mat<LongAffine> negated(const Mat<LongAffine>& S) {
  Mat<LongAffine> N(S.rows(), S.cols());
  for (Eigen::Index i = 0; i < S.size(); ++i) N(i) = -S(i);
  return N;
}

Mat<Affine> folded(const Mat<LongAffine>& S, int d) {
  Mat<Affine> F(S.rows(), S.cols());
  for (Eigen::Index i = 0; i < S.size(); ++i) F(i) = fold_to_affine(S(i), d);
  return F;
}

}  // namespace

namespace {
// The upper bound of lambda_max over the set of S, whose quadratic-form layout Q is.
// With a finite stop_above the bound is only refined while it could still come
// out at or below stop_above (for n = 2).
double long_lambda_max_upper(const Mat<LongAffine>& S, const QuadForms& Q, int short_symbols,
                             double stop_above = kInf) {
  if (!Q.finite) return kInf;
  if (S.rows() == 1) return S(0, 0).range().hi();
  if (S.rows() == 2) return lambda_max_upper_2(Q, stop_above);
  // n > 2: the centre's eigenbasis (the folded forms' vertices, Gershgorin's
  // bound at each, only where it fails).
  const double rotated = lambda_max_upper_rotated(Q);
  if (rotated < kInf) return rotated;
  double lo_unused = 0, upper = kInf;
  affine_lambda_max_bounds(folded(S, short_symbols), lo_unused, upper);
  return upper;
}
}  // namespace

void long_lambda_max_bounds(const Mat<LongAffine>& S, int short_symbols, double& lower, double& upper) {
  lower = -kInf;
  upper = kInf;
  if (S.rows() == 0) return;
  const QuadForms Q(S);
  if (!Q.finite) return;
  lower = lambda_max_lower_long(Q);
  upper = long_lambda_max_upper(S, Q, short_symbols);
}

double long_lambda_min_lower(const Mat<LongAffine>& S, int short_symbols) {
  const Eigen::Index n = S.rows();
  if (n == 0) return -kInf;
  if (n > 2) {
    const Mat<LongAffine> N = negated(S);
    return std::max(affine_lambda_min_lower(folded(S, short_symbols)), -lambda_max_upper_rotated(QuadForms(N)));
  }
  double lo_unused = 0, hi = kInf;
  long_lambda_max_bounds(negated(S), short_symbols, lo_unused, hi);
  return -hi;
}

namespace {
// The metric's and the gains' bounds (everything but r) from the long forms.
void long_metric_bounds(const Model& model, const ResidualParts<LongAffine>& p, BoxBounds& b) {
  const int d = model.n + 2 * model.m;
  b.metric_eig_min_lower = long_lambda_min_lower(p.M, d);
  double lo_unused = 0, hi_m = kInf;
  long_lambda_max_bounds(p.M, d, lo_unused, hi_m);
  b.metric_eig_max_upper = hi_m;
  if (model.m > 0) {
    const Mat<LongAffine> BtMB = p.B.transpose() * p.M * p.B;
    double l = 0, h = kInf;
    long_lambda_max_bounds(BtMB, d, l, h);
    b.b_u_upper = sqrt_up(h);
  } else {
    b.b_u_upper = 0;
  }
  if (model.E.cols() > 0) {
    const Mat<LongAffine> E = model.E.cast<LongAffine>();
    const Mat<LongAffine> EtME = E.transpose() * p.M * E;
    double l = 0, h = kInf;
    long_lambda_max_bounds(EtME, d, l, h);
    b.b_w_upper = sqrt_up(h);
  } else {
    b.b_w_upper = 0;
  }
}
}  // namespace

BoxBounds long_affine_box_bounds_from(const Model& model, const ResidualParts<LongAffine>& p) {
  BoxBounds b;
  long_lambda_max_bounds(p.S, model.n + 2 * model.m, b.r_lower, b.r_upper);
  long_metric_bounds(model, p, b);
  return b;
}

namespace {

// S is affine in udot: S(x, u, udot) = S_0(x, u) + sum_j udot_j dM/du_j(x, u). With
// (x, u) fixed, lambda_max(S) is convex in udot and largest at a vertex of the
// udot box, so the upper bound over the box is the largest over the 2^m vertices
// of the (x, u) bound with udot fixed there; and for a fixed w, w^T S w is affine
// in udot, so the Rayleigh lower bound at w over the box is the least over the
// vertices. The networks are evaluated once; only S changes per vertex. Against
// carrying udot as a symbol, the products of udot with dM/du's own radius (linear
// in the (x, u) width, times the whole udot range) no longer go to remainders.
//
// The same parts bound any udot sub-box of the box; the upper bound at a udot
// point is kept, so sub-boxes that share vertices pay for each vertex once.
class UdotVertexBounder {
 public:
  // With a finite stop_above, an upper bound is refined only while it could still
  // come out at or below stop_above.
  UdotVertexBounder(const ResidualParts<LongAffine>& p, int n, int m, double stop_above = kInf)
      : p_(p), n_(n), m_(m), stop_above_(stop_above) {}

  // r_lower and r_upper over the (x, u) box times the udot box [ulo, uhi].
  void bounds(const std::vector<double>& ulo, const std::vector<double>& uhi, double& lower, double& upper) {
    lower = this->lower(ulo, uhi);
    upper = this->upper(ulo, uhi);
  }

  // The upper bound: the largest over the udot box's vertices.
  double upper(const std::vector<double>& ulo, const std::vector<double>& uhi) {
    double upper = -kInf;
    for_each_vertex(ulo, uhi, [&](const std::vector<double>& v) {
      Vertex& x = vertex(v);
      if (!x.has_upper) x.upper = long_lambda_max_upper(x.S, x.Q, n_ + 2 * m_, stop_above_), x.has_upper = true;
      upper = std::max(upper, x.upper);
      if (!(x.upper < kInf)) upper = kInf;  // also NaN
    });
    return upper;
  }

  // The lower bound: the Rayleigh quotient at one direction for every vertex, the
  // top eigenvector at the udot box's centre.
  double lower(const std::vector<double>& ulo, const std::vector<double>& uhi) {
    const Eigen::VectorXd w = direction(ulo, uhi);
    double lower = kInf;
    for_each_vertex(ulo, uhi, [&](const std::vector<double>& v) {
      const QuadForms& Q = vertex(v).Q;
      double l = -kInf, h_unused = kInf;
      if (Q.finite) Q.rayleigh(w.data(), l, h_unused);
      lower = std::min(lower, l);
    });
    return std::isnan(lower) ? -kInf : lower;
  }

  // The direction of the Rayleigh lower bounds over the udot box [ulo, uhi]: the
  // top eigenvector of the centre matrix at the udot box's centre.
  Eigen::VectorXd direction(const std::vector<double>& ulo, const std::vector<double>& uhi) const {
    Eigen::MatrixXd C = Eigen::MatrixXd::Zero(n_, n_);
    for (Eigen::Index i = 0; i < n_; ++i)
      for (Eigen::Index j = 0; j < n_; ++j) {
        double c = p_.S(i, j).c;
        for (int k = 0; k < m_; ++k) {
          const std::size_t q = static_cast<std::size_t>(k);
          c += p_.dM_du[q](i, j).c * 0.5 * (ulo[q] + uhi[q]);
        }
        C(i, j) = c;
      }
    return top_eigenvector(0.5 * (C + C.transpose()));
  }

  // S at the udot point v.
  Mat<LongAffine> at(const std::vector<double>& v) const {
    Mat<LongAffine> S = p_.S;
    for (int j = 0; j < m_; ++j)
      for (Eigen::Index i = 0; i < S.size(); ++i)
        S(i) += scaled(p_.dM_du[static_cast<std::size_t>(j)](i), v[static_cast<std::size_t>(j)]);
    return S;
  }

 private:
  // Calls visit at each vertex of [ulo, uhi] (a coordinate with ulo = uhi has one).
  template <class Visit>
  void for_each_vertex(const std::vector<double>& ulo, const std::vector<double>& uhi, Visit visit) const {
    const std::size_t count = std::size_t{1} << m_;
    std::vector<double> v(static_cast<std::size_t>(m_));
    for (std::size_t mask = 0; mask < count; ++mask) {
      bool repeat = false;
      for (int j = 0; j < m_; ++j) {
        const std::size_t k = static_cast<std::size_t>(j);
        const bool top = (mask >> j) & 1;
        repeat = repeat || (top && ulo[k] == uhi[k]);
        v[k] = top ? uhi[k] : ulo[k];
      }
      if (!repeat) visit(v);
    }
  }

  // The quadratic-form layouts and S at the vertices of [ulo, uhi] (for cuts).
 public:
  std::vector<std::pair<const Mat<LongAffine>*, QuadForms*>> layouts(const std::vector<double>& ulo,
                                                                     const std::vector<double>& uhi) {
    std::vector<std::pair<const Mat<LongAffine>*, QuadForms*>> out;
    for_each_vertex(ulo, uhi, [&](const std::vector<double>& v) {
      Vertex& x = vertex(v);
      out.emplace_back(&x.S, &x.Q);
    });
    return out;
  }

 private:
  // S at a udot point, its quadratic-form layout and (once asked) its upper bound.
  struct Vertex {
    explicit Vertex(Mat<LongAffine> s) : S(std::move(s)), Q(S) {}
    Mat<LongAffine> S;
    QuadForms Q;
    double upper = kInf;
    bool has_upper = false;
  };
  Vertex& vertex(const std::vector<double>& v) {
    auto hit = vertices_.find(v);
    if (hit == vertices_.end()) hit = vertices_.emplace(v, Vertex(at(v))).first;
    return hit->second;
  }

  const ResidualParts<LongAffine>& p_;
  int n_, m_;
  double stop_above_;
  std::map<std::vector<double>, Vertex> vertices_;
};

bool undecided(double lower, double upper) { return !(upper <= 0) && !(lower > 0); }


// The udot pieces of an undecided box along udot coordinate `axis`, the others
// kept at their whole range. The upper bound at a fixed udot_axis = t, U(t) (the
// largest over the other coordinates' vertices), is convex in t up to the
// direction search's tolerance (a maximum of sums of |affine in t|), so the
// certified set is an interval: U is evaluated at the kGrid + 1 points
// l + i (h - l) / kGrid, and from the longest run with U <= 0 each end is bisected
// kBisections times towards the nearest point with U > 0. Certified at both ends
// is certified between (S is affine in udot). Then each remaining end piece is
// tested for the violated verdict, whole, then its outer half, then its outer
// quarter (the Rayleigh bound is cheap). Convexity only guides the search: every
// piece's bounds are the piece's own, as bounding it as a box gives them. Pieces
// are never narrower than min_width. Empty when no piece is decided (requiring
// an eighth or a quarter of the range decided decides less).
std::vector<UdotPiece> udot_pieces(UdotVertexBounder& V, const std::vector<double>& ulo,
                                   const std::vector<double>& uhi, int axis, double min_width,
                                   const BoxBounds& box) {
  // On the trained Duffing AS-NDE tube at 30000 boxes, decided: grid 4 with 3
  // bisections 81.3%, 4 with 2 80.8%, 8 with 2 81.3%, 2 with 5 81.6%, 2 with 6
  // 81.8% (fixed bisection to 1/8 of the range: 79.9%; 1/32: 81.8% at 1.8x the time).
  constexpr int kGrid = 2, kBisections = 5;
  const std::size_t a = static_cast<std::size_t>(axis);
  const double l = ulo[a], h = uhi[a];
  auto with = [&](double t0, double t1, std::vector<double>& lo, std::vector<double>& hi) {
    lo = ulo;
    hi = uhi;
    lo[a] = t0;
    hi[a] = t1;
  };
  auto U = [&](double t) {
    std::vector<double> lo, hi;
    with(t, t, lo, hi);
    return V.upper(lo, hi);
  };
  auto lower = [&](double t0, double t1) {
    std::vector<double> lo, hi;
    with(t0, t1, lo, hi);
    return V.lower(lo, hi);
  };
  auto piece = [&](double t0, double t1, double r_lower, double r_upper) {
    UdotPiece p{axis, t0, t1, box};
    p.bounds.r_lower = std::max(r_lower, box.r_lower);
    p.bounds.r_upper = std::min(r_upper, box.r_upper);
    return p;
  };
  std::vector<UdotPiece> pieces;
  if (!((h - l) / kGrid > min_width)) return pieces;
  std::vector<double> t(kGrid + 1), u(kGrid + 1);
  for (int i = 0; i <= kGrid; ++i) {
    t[static_cast<std::size_t>(i)] = i == kGrid ? h : l + (h - l) * i / kGrid;
    u[static_cast<std::size_t>(i)] = U(t[static_cast<std::size_t>(i)]);
  }
  int best = -1, best_len = 0;
  for (int i = 0; i <= kGrid;) {
    int j = i;
    while (j <= kGrid && u[static_cast<std::size_t>(j)] <= 0) ++j;
    if (j - i > best_len) best = i, best_len = j - i;
    i = j + 1;
  }
  // Bisects between a point `bad` with U > 0 and `good` with U <= 0; returns the
  // good end.
  auto approach = [&](double bad, double good) {
    for (int k = 0; k < kBisections && std::fabs(good - bad) > 2 * min_width; ++k) {
      const double mid = 0.5 * (bad + good);
      (U(mid) <= 0 ? good : bad) = mid;
    }
    return good;
  };
  double c0 = h, c1 = h;  // the certified piece [c0, c1], if any
  if (best >= 0) {
    const std::size_t i0 = static_cast<std::size_t>(best), i1 = static_cast<std::size_t>(best + best_len - 1);
    c0 = i0 == 0 ? l : approach(t[i0 - 1], t[i0]);
    c1 = i1 == kGrid ? h : approach(t[i1 + 1], t[i1]);
    if (!(c1 > c0)) c0 = c1 = h;  // a single point: no piece
  }
  // An end piece [t0, t1] whose outer end (towards the box's udot bound) is t0
  // when outer_is_lo, else t1: violated whole, or on its outer half or quarter;
  // the rest undecided.
  auto end_piece = [&](double t0, double t1, bool outer_is_lo, std::vector<UdotPiece>& out) {
    if (!(t1 > t0)) return;
    for (double frac : {1.0, 0.5, 0.25}) {
      const double cut = outer_is_lo ? (frac == 1.0 ? t1 : t0 + (t1 - t0) * frac)
                                     : (frac == 1.0 ? t0 : t1 - (t1 - t0) * frac);
      if (frac < 1.0 && !((t1 - t0) * frac > min_width)) break;
      const double v0 = outer_is_lo ? t0 : cut, v1 = outer_is_lo ? cut : t1;
      const double lw = lower(v0, v1);
      if (lw > 0) {
        const double rest_u = box.r_upper;
        if (outer_is_lo) {
          out.push_back(piece(v0, v1, lw, rest_u));
          if (v1 < t1) out.push_back(piece(v1, t1, lower(v1, t1), rest_u));
        } else {
          if (v0 > t0) out.push_back(piece(t0, v0, lower(t0, v0), rest_u));
          out.push_back(piece(v0, v1, lw, rest_u));
        }
        return;
      }
    }
    out.push_back(piece(t0, t1, lower(t0, t1), box.r_upper));
  };
  if (c1 > c0) {
    end_piece(l, c0, true, pieces);
    std::vector<double> lo, hi;
    with(c0, c1, lo, hi);
    double pl = 0, pu = 0;
    V.bounds(lo, hi, pl, pu);  // the vertices c0, c1 are known: U <= 0 there
    pieces.push_back(piece(c0, c1, pl, pu));
    end_piece(c1, h, false, pieces);
  } else {
    // No certified piece: the ends may be violated.
    std::vector<UdotPiece> left, right;
    end_piece(l, 0.5 * (l + h), true, left);
    end_piece(0.5 * (l + h), h, false, right);
    for (const std::vector<UdotPiece>* side : {&left, &right})
      for (const UdotPiece& p : *side) {
        // Adjacent undecided pieces are one piece (one box to split, not two).
        if (!pieces.empty() && undecided(p.bounds.r_lower, p.bounds.r_upper) &&
            undecided(pieces.back().bounds.r_lower, pieces.back().bounds.r_upper)) {
          pieces.back() = piece(pieces.back().lo, p.hi, lower(pieces.back().lo, p.hi), box.r_upper);
          continue;
        }
        pieces.push_back(p);
      }
  }
  bool any_decided = false;
  for (const UdotPiece& p : pieces) any_decided = any_decided || !undecided(p.bounds.r_lower, p.bounds.r_upper);
  if (!any_decided) pieces.clear();
  return pieces;
}

}  // namespace

namespace {

bool udot_at_vertices(const Model& model, const EvalOptions& options) {
  return model.m > 0 && model.m <= kMaxUdotVertexInputs && !options.drop_dMdu_udot && model.metric.is_network();
}

// The splitter's score with udot at the vertices and second-order forms: per
// (x, u) coordinate k, how much halving it shrinks the nonlinear part of S (the
// part that no cut or bound over the box can get past), and 0 for udot.
// Halving k (eps_k = +-1/2 + eta_k / 2) takes 3/4 of a monomial eps_k^2's
// coefficient and half of each eps_k eps_l's into the kids' linear parts; the
// rest of the nonlinear part (fresh symbols, remainders) is shared by relative
// width. The linear part does not count: halving along it moves a kid's centre
// by what it takes off its radius, so the worse kid's bound stays where it was,
// and a box the surface r = 0 crosses keeps its slab of undecided volume, whose
// thickness the nonlinear part sets. udot does not count either: S is affine in
// udot and bounded exactly at its vertices (joint cuts carry it as a symbol).
// On the trained Duffing box at 90 s (2 threads), 1.07% left undecided against
// 1.85% with width x sensitivity (udot's weight 1/4: 1.50%, 1/8: 1.10%). Empty
// when the nonlinear part is 0 or not finite (the caller's fallback).
Eigen::VectorXd curvature_split_score(const Mat<LongAffine>& S, const LongMonomials& ml, double rem,
                                      const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, int n, int m) {
  const int nu = n + m, d = n + 2 * m;
  Eigen::VectorXd t = Eigen::VectorXd::Zero(d);
  double mono = 0;
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i; j < n; ++j)
      for (int k = 0; k < nu; ++k)
        for (int l = k; l < nu; ++l) {
          const std::size_t q = ml.base + static_cast<std::size_t>(affine_detail::monomial_index(k, l, nu));
          const double c = std::fabs(S(i, j).coef(q));
          mono += c;
          if (k == l) {
            t[k] += 0.75 * c;
          } else {
            t[k] += 0.5 * c;
            t[l] += 0.5 * c;
          }
        }
  double wsum = 0;
  for (int k = 0; k < nu; ++k) wsum += hi[k] - lo[k];
  const double rest = std::max(0.0, rem - mono);  // rem holds the monomials' magnitudes too
  if (wsum > 0)
    for (int k = 0; k < nu; ++k) t[k] += rest * (hi[k] - lo[k]) / wsum;
  const double total = t.sum();
  return std::isfinite(total) && total > 0 ? t : Eigen::VectorXd();
}

// r's bounds over the box [lo, hi] from forms p that hold on it (S, and with
// udot at the vertices S without its dM/du udot term and dM/du), into b; the
// splitter's score and the udot pieces if asked.
// With decide_only the upper bound is refined only while it could still certify,
// and not computed when the lower bound proves a violation (b's r_upper is kept).
void r_bounds(const Model& model, const ResidualParts<LongAffine>& p, bool vertices, const Eigen::VectorXd& lo,
              const Eigen::VectorXd& hi, BoxBounds& b, Eigen::VectorXd* split_score, const UdotPieceRequest& pieces,
              bool decide_only = false, Eigen::VectorXd* linear = nullptr, double* nonlinear = nullptr,
              const LongMonomials* monomials = nullptr) {
  const int n = model.n, m = model.m, d = n + 2 * m;
  std::optional<UdotVertexBounder> V;
  std::vector<double> ulo, uhi;
  if (vertices) {
    V.emplace(p, n, m, decide_only ? 0.0 : kInf);
    for (int j = 0; j < m; ++j) ulo.push_back(lo[n + m + j]), uhi.push_back(hi[n + m + j]);
    if (decide_only) {
      b.r_lower = V->lower(ulo, uhi);
      if (!(b.r_lower > 0)) b.r_upper = V->upper(ulo, uhi);
    } else {
      V->bounds(ulo, uhi, b.r_lower, b.r_upper);
    }
  } else {
    long_lambda_max_bounds(p.S, d, b.r_lower, b.r_upper);
  }
  // width x sensitivity: |coefficient| of each input symbol in S, plus the
  // nonlinear part (remainder and fresh symbols) shared among the (x, u)
  // coordinates by relative width (it shrinks when they are split, not when udot
  // is); for udot_j, |dM/du_j| times its half-width.
  Eigen::VectorXd s = Eigen::VectorXd::Zero(d);
  double rem = 0;
  if (split_score) split_score->resize(0);
  if (split_score || linear || (pieces.out && vertices)) {
    const Mat<LongAffine> S = vertices ? V->at(ulo) : p.S;
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index j = i; j < n; ++j) {
        for (int k = 0; k < n + m; ++k) s[k] += std::fabs(S(i, j).coef(static_cast<std::size_t>(k)));
        if (!vertices)
          for (int k = n + m; k < d; ++k) s[k] += std::fabs(S(i, j).coef(static_cast<std::size_t>(k)));
        rem += S(i, j).e + S(i, j).linear_radius_from(static_cast<std::size_t>(d));
        if (vertices)
          for (int k = 0; k < m; ++k) {
            const LongAffine& D = p.dM_du[static_cast<std::size_t>(k)](i, j);
            s[n + m + k] += (std::fabs(D.c) + D.linear_radius() + D.e) * 0.5 * (hi[n + m + k] - lo[n + m + k]);
          }
      }
    if (split_score && vertices && monomials && monomials->nu == static_cast<std::size_t>(n + m))
      *split_score = curvature_split_score(S, *monomials, rem, lo, hi, n, m);
  }
  if (linear) *linear = s, *nonlinear = rem;
  if (split_score && split_score->size() == 0) *split_score = finish_split_score(s, rem, lo, hi, n + m);
  if (pieces.out) {
    pieces.out->clear();
    if (vertices && undecided(b.r_lower, b.r_upper)) {
      int axis = 0;  // the udot coordinate S is most sensitive to
      for (int k = 1; k < m; ++k)
        if (s[n + m + k] > s[n + m + axis]) axis = k;
      const double w = pieces.min_width.size() == d ? pieces.min_width[n + m + axis] : 0.0;
      *pieces.out = udot_pieces(*V, ulo, uhi, axis, w, b);
    }
  }
}

}  // namespace

LongAffine restricted(const LongAffine& x, const std::vector<double>& mid, const std::vector<double>& half,
                      const LongMonomials& monomials) {
  LongAffine r = x;
  // Each product and sum errs by at most u times its computed magnitude (plus
  // underflow, which up() covers); a coefficient's error multiplies |eta_k| <= 1.
  double acc = 0;
  bool changed = false;
  const std::size_t d = std::min(mid.size(), x.a.size());
  for (std::size_t k = 0; k < d; ++k) {
    if (x.a[k] == 0 || (mid[k] == 0 && half[k] == 1)) continue;
    const double t = x.a[k] * mid[k];
    r.c += t;
    r.a[k] = x.a[k] * half[k];
    acc += std::fabs(t) + std::fabs(r.c) + std::fabs(r.a[k]);
    changed = true;
  }
  // The monomials of eps_k = m_k + h_k eta_k, exactly in the eta_k and their own
  // monomials (zeta_kl = eta_k eta_l, zeta_kk = 2 eta_k^2 - 1):
  //   eps_k eps_l = m_k m_l + m_k h_l eta_l + m_l h_k eta_k + h_k h_l zeta_kl,
  //   2 eps_k^2 - 1 = 2 m_k^2 - 1 + h_k^2 + 4 m_k h_k eta_k + h_k^2 zeta_kk.
  const std::size_t nu = std::min(monomials.nu, d);
  if (nu == monomials.nu && nu > 0) {
    const Eigen::Index nn = static_cast<Eigen::Index>(nu);
    for (std::size_t k = 0; k < nu; ++k)
      for (std::size_t l = k; l < nu; ++l) {
        const std::size_t i = monomials.base + static_cast<std::size_t>(affine_detail::monomial_index(
                                                   static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(l), nn));
        if (i >= x.a.size() || x.a[i] == 0) continue;
        const double a = x.a[i], mk = mid[k], hk = half[k], ml = mid[l], hl = half[l];
        if (mk == 0 && hk == 1 && ml == 0 && hl == 1) continue;
        double c0, ck, cl, cm;
        if (k == l) {
          c0 = a * ((2 * (mk * mk) - 1) + hk * hk);
          ck = a * (4 * (mk * hk));
          cl = 0;
          cm = a * (hk * hk);
        } else {
          c0 = a * (mk * ml);
          ck = a * (ml * hk);
          cl = a * (mk * hl);
          cm = a * (hk * hl);
        }
        r.c += c0;
        r.a[k] += ck;
        r.a[l] += cl;
        r.a[i] = cm;
        // Up to five roundings in each term, each within u of its magnitude.
        const double mag0 = std::fabs(a) * (k == l ? 2 * (mk * mk) + 1 + hk * hk : std::fabs(mk * ml));
        acc += 6 * mag0 + 6 * (std::fabs(ck) + std::fabs(cl) + std::fabs(cm)) +
               std::fabs(r.c) + std::fabs(r.a[k]) + std::fabs(r.a[l]) + std::fabs(r.a[i]);
        changed = true;
      }
  }
  if (changed) r.e = up(x.e + kU * acc);
  return r;
}

LongBoxForms::LongBoxForms(const Model& model, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                           EvalOptions options)
    : model_(model), lo_(lo), hi_(hi), vertices_(udot_at_vertices(model, options)) {
  EvalOptions without = options;
  if (vertices_) without.drop_dMdu_udot = true;
  p_ = long_affine_residual(model, lo, hi, without);
  monomials_ = long_monomials();
}

BoxBounds LongBoxForms::bounds(Eigen::VectorXd* split_score, UdotPieceRequest pieces) const {
  BoxBounds b;
  long_metric_bounds(model_, p_, b);
  r_bounds(model_, p_, vertices_, lo_, hi_, b, split_score, pieces, false, nullptr, nullptr, &monomials_);
  return b;
}

BoxBounds LongBoxForms::sub_box_bounds(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                                       const BoxBounds& inherited, Eigen::VectorXd* linear, double* nonlinear,
                                       UdotPieceRequest pieces) const {
  const int n = model_.n, m = model_.m, d = n + 2 * m;
  // Symbol k is x_k = c_k + r_k eps_k with [c_k - r_k, c_k + r_k] containing
  // [lo_k, hi_k] of the box (Affine::symbol); the sub-box's [l_k, h_k] lies in
  // c_k + r_k [alpha, beta] for alpha <= (l_k - c_k) / r_k and beta >= (h_k - c_k) / r_k
  // (outward, clamped to [-1, 1]), and [alpha, beta] in [mid - half, mid + half].
  std::vector<double> mid(static_cast<std::size_t>(d), 0.0), half(static_cast<std::size_t>(d), 1.0);
  for (int k = 0; k < d; ++k) {
    if (!(lo_[k] <= lo[k] && hi[k] <= hi_[k]))
      throw InternalError("LongBoxForms::sub_box_bounds: the sub-box is not inside the box");
    if (lo[k] == lo_[k] && hi[k] == hi_[k]) continue;
    const Affine s = Affine::symbol(lo_[k], hi_[k], k);
    const double r = s.a[k];
    if (!(r > 0)) continue;  // a point: no symbol
    const double alpha = std::max(-1.0, ((Interval(lo[k]) - Interval(s.c)) / Interval(r)).lo());
    const double beta = std::min(1.0, ((Interval(hi[k]) - Interval(s.c)) / Interval(r)).hi());
    const std::size_t q = static_cast<std::size_t>(k);
    mid[q] = 0.5 * alpha + 0.5 * beta;
    half[q] = std::max((Interval(beta) - Interval(mid[q])).hi(), (Interval(mid[q]) - Interval(alpha)).hi());
  }
  ResidualParts<LongAffine> sub;
  sub.S = p_.S;
  for (Eigen::Index i = 0; i < sub.S.size(); ++i) sub.S(i) = restricted(p_.S(i), mid, half, monomials_);
  if (vertices_) {
    sub.dM_du = p_.dM_du;
    for (Mat<LongAffine>& D : sub.dM_du)
      for (Eigen::Index i = 0; i < D.size(); ++i) D(i) = restricted(D(i), mid, half, monomials_);
  }
  BoxBounds b = inherited;
  r_bounds(model_, sub, vertices_, lo, hi, b, nullptr, pieces, true, linear, nonlinear);
  return b;
}


// ---------------------------------------------------------------------------
// Cuts: a half-space of the box's (x, u) symbols on which the forms decide.

double halfspace_fraction(const std::vector<double>& a_in, double b) {
  // a . y <= b over y in [0, 1]^d. A negative a_k: y_k -> 1 - y_k. A coefficient
  // below 1e-3 of the largest is taken at its worst (b -= |a_k|), which only
  // shrinks the set, and keeps the formula's cancellation small.
  std::vector<double> a;
  double amax = 0;
  for (double v : a_in) amax = std::max(amax, std::fabs(v));
  for (double v : a_in) {
    if (v < 0) b -= v;
    const double m = std::fabs(v);
    if (m == 0) continue;
    if (m < 1e-3 * amax) b -= m;
    else a.push_back(m);
  }
  const std::size_t d = a.size();
  if (!std::isfinite(b)) return b > 0 ? 1.0 : 0.0;
  if (d == 0) return b >= 0 ? 1.0 : 0.0;
  double total = 0;
  for (double v : a) total += v;
  if (b <= 0) return 0.0;
  if (b >= total) return 1.0;
  // vol = sum over subsets J of (-1)^|J| max(0, b - sum_J a)^d / (d! prod a).
  double sum = 0, denom = 1;
  for (std::size_t k = 0; k < d; ++k) denom *= static_cast<double>(k + 1) * a[k];
  for (std::size_t mask = 0; mask < (std::size_t{1} << d); ++mask) {
    double t = b;
    int bits = 0;
    for (std::size_t k = 0; k < d; ++k)
      if ((mask >> k) & 1) t -= a[k], ++bits;
    if (t > 0) sum += (bits % 2 ? -1.0 : 1.0) * std::pow(t, static_cast<double>(d));
  }
  return std::clamp(sum / denom * (1 - 1e-9), 0.0, 1.0);
}

namespace {

// The layouts (one per udot vertex, or S's alone) a cut is bounded over, and
// the Rayleigh direction w.
struct CutLayouts {
  std::vector<std::pair<const Mat<LongAffine>*, QuadForms*>> at;
  Eigen::VectorXd w;
  int hdim = 0;  ///< the cut's normal is over the first hdim symbols
};

// eta_j D for the udot symbol eta_j (index `symbol`), udot_j = c + r eta_j:
// (r D.c) eta_j, and the products eta_j eps_k, each in [-1, 1], as symbols of
// their own from `products` on (products + k for D's symbol k), with
// coefficients r a_k; r eta_j [-e, e] in the remainder. Every entry's eta_j eps_k
// is the same symbol, so they keep their signs across the entries.
LongAffine times_udot_symbol(const LongAffine& D, std::size_t symbol, double r, std::size_t products) {
  using affine_detail::kU;
  using affine_detail::up;
  LongAffine t;
  t.a.assign(products + D.a.size(), 0.0);
  t.a[symbol] = r * D.c;
  double acc = std::fabs(t.a[symbol]);
  for (std::size_t k = 0; k < D.a.size(); ++k) {
    t.a[products + k] = r * D.a[k];
    acc += std::fabs(t.a[products + k]);
  }
  // Each coefficient within u of its magnitude; r e rounded up.
  t.e = up(up(r * D.e) * (1 + 4 * kU) + kU * acc);
  return t;
}

// Calls f(L) with the layouts of the forms p over the box [lo, hi].
template <class F>
void with_cut_layouts(const Model& model, const ResidualParts<LongAffine>& p, bool vertices,
                      const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, bool joint, F f) {
  const int n = model.n, m = model.m;
  CutLayouts L;
  L.hdim = n + m;
  if (vertices && joint) {
    // S = S0 + sum_j udot_j D_j with udot_j = c_j + r_j eta_j over the box's udot
    // range (Affine::symbol's centre and radius, as cut_shares maps a kid), so
    // the cut is a plane in the (x, u, udot) symbols.
    Mat<LongAffine> S = p.S;
    // The products eta_j eps_k from K (j + 1) on, K beyond every form's symbols.
    std::size_t K = 0;
    for (Eigen::Index i = 0; i < S.size(); ++i) K = std::max(K, S(i).a.size());
    for (const Mat<LongAffine>& D : p.dM_du)
      for (Eigen::Index i = 0; i < D.size(); ++i) K = std::max(K, D(i).a.size());
    for (int j = 0; j < m; ++j) {
      const std::size_t products = K * static_cast<std::size_t>(j + 1);
      const int k = n + m + j;
      const Affine sym = Affine::symbol(lo[k], hi[k], k);
      const double r = sym.a[k];
      for (Eigen::Index i = 0; i < S.size(); ++i) {
        const LongAffine& D = p.dM_du[static_cast<std::size_t>(j)](i);
        S(i) += scaled(D, sym.c);
        if (r > 0) S(i) += times_udot_symbol(D, static_cast<std::size_t>(k), r, products);
      }
    }
    QuadForms Q(S);
    L.at = {{&S, &Q}};
    L.w = Q.centre_direction();
    L.hdim = n + 2 * m;
    f(L);
    return;
  }
  if (vertices) {
    UdotVertexBounder V(p, n, m);
    std::vector<double> ulo, uhi;
    for (int j = 0; j < m; ++j) ulo.push_back(lo[n + m + j]), uhi.push_back(hi[n + m + j]);
    L.at = V.layouts(ulo, uhi);
    L.w = V.direction(ulo, uhi);
    f(L);
  } else {
    QuadForms Q(p.S);
    L.at = {{&p.S, &Q}};
    L.w = Q.centre_direction();
    f(L);
  }
}

// Upper bound of lambda_max over the part h . eps <= tau of the set, for every
// layout (n = 2); refined only while it could still come out <= 0 (once it
// cannot, the value so far, > 0; inf if not a number).
double cut_upper(CutLayouts& L, const std::vector<double>& h, double tau) {
  double u = -kInf;
  for (auto& [S, Q] : L.at) {
    Q->cut_h = h;
    Q->cut_tau = tau;
    const double v = lambda_max_upper_2(*Q, 0.0);
    Q->cut_h.clear();
    if (std::isnan(v)) return kInf;
    u = std::max(u, v);
    if (!(u <= 0)) return u;
  }
  return u;
}

// Lower bound of lambda_max over the part h . eps >= tau: the Rayleigh quotient
// at w, at its least over that part, for every layout (once it is <= 0, the
// value so far; -inf if not a number).
double cut_lower(CutLayouts& L, const std::vector<double>& h, double tau) {
  std::vector<double> nh(h.size());
  for (std::size_t k = 0; k < h.size(); ++k) nh[k] = -h[k];
  double l = kInf;
  for (auto& [S, Q] : L.at) {
    Q->cut_h = nh;
    Q->cut_tau = -tau;  // -h . eps <= -tau
    double lw = -kInf, hw = kInf;
    if (Q->finite) Q->rayleigh(L.w.data(), lw, hw);
    Q->cut_h.clear();
    if (std::isnan(lw)) return -kInf;
    l = std::min(l, lw);
    if (!(l > 0)) return l;
  }
  return l;
}

bool all_finite(const CutLayouts& L) {
  for (const auto& [S, Q] : L.at)
    if (!Q->finite) return false;
  return !L.at.empty();
}

// The cut over the layouts L of the box [lo, hi] (n = 2: the direction search
// takes the half-space). With udot at the vertices the parts hold for every udot
// of the box's range, since each vertex's layout is bounded over the part.
FormsCut make_cut(const Model& model, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, CutLayouts& L,
                  double r_upper, double r_lower) {
  FormsCut cut;
  const int n = model.n;
  if (n != 2 || !all_finite(L)) return cut;
  // The normal: the Rayleigh quotient's coefficients of the (x, u) symbols at w,
  // summed over the layouts (the direction in which r grows).
  std::vector<double> h(static_cast<std::size_t>(L.hdim), 0.0);
  for (auto& [S, Q] : L.at)
    for (int k = 0; k < L.hdim; ++k) {
      double t = 0;
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) t += L.w[i] * L.w[j] * (*S)(i, j).coef(static_cast<std::size_t>(k));
      h[static_cast<std::size_t>(k)] += t;
    }
  double h1 = 0;
  for (double v : h) h1 += std::fabs(v);
  if (!(h1 > 0) || !std::isfinite(h1)) return cut;
  // Scaled by a power of 2 (exact) so that h . eps ranges over [-hs, hs] on the
  // cube with hs in [1, 2).
  const double scale = std::ldexp(1.0, -std::ilogb(h1));
  for (double& v : h) v *= scale;
  const double hs = h1 * scale;
  cut.h = h;
  cut.forms_lo = lo;
  cut.forms_hi = hi;
  // Each threshold from six trials, from a quarter of the range (a smaller
  // corner is not worth the bounds). With joint cuts (one layout instead of a
  // sliced cut's eight), on the trained Duffing box at 30000 boxes: 2.901% left
  // undecided with four, 2.743% with six, 2.657% with ten (8% more time). With
  // sliced cuts four were best at 60 s: six gave 6.85% of the trained Duffing
  // tube undecided and three 6.96%, against 6.77% with four (7.37% without
  // cuts). g is the upper bound over the part (proving tau where <= 0) or minus
  // the lower bound (proving it where < 0); each trial is where the line through the
  // last proven and the last failed trial's values of g crosses 0 (false
  // position; the box's own bound is the value at its far end, if known),
  // kept inside the middle 80% of the bracket, else its midpoint. g's values
  // only steer the search: a threshold is always one that was proven. Against
  // bisection, on the same tube at 20000 boxes (so at the same cost): 16.37%
  // undecided against 16.47%; on the demo 5.149% against 5.176%.
  constexpr int kSteps = 6;
  auto search = [&](double good, double bad, double fb, auto g, auto proves) {
    const double g0 = g(good);
    if (!proves(g0)) return std::numeric_limits<double>::quiet_NaN();
    double fg = g0;
    for (int it = 0; it < kSteps; ++it) {
      double t = 0.5 * (good + bad);
      if (std::isfinite(fb) && fb > 0 && std::isfinite(fg)) {
        const double f = std::clamp(-fg / (fb - fg), 0.1, 0.9);
        t = good + f * (bad - good);
      }
      const double v = g(t);
      if (proves(v)) good = t, fg = v;
      else bad = t, fb = v;
    }
    return good;
  };
  const double cb = search(
      -0.75 * hs, hs, r_upper, [&](double tau) { return cut_upper(L, h, tau); }, [](double v) { return v <= 0; });
  if (!std::isnan(cb)) cut.certified_below = cb;
  const double va = search(
      0.75 * hs, -hs, -r_lower, [&](double tau) { return -cut_lower(L, h, tau); }, [](double v) { return v < 0; });
  if (!std::isnan(va)) cut.violated_above = va;
  return cut;
}

}  // namespace

FormsCut LongBoxForms::cut(double r_upper, double r_lower, bool joint) const {
  FormsCut out;
  with_cut_layouts(model_, p_, vertices_, lo_, hi_, joint,
                   [&](CutLayouts& L) { out = make_cut(model_, lo_, hi_, L, r_upper, r_lower); });
  return out;
}

FormsCut LongBoxForms::piece_cut(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, double r_upper,
                                 double r_lower, bool joint) const {
  const int nu = model_.n + model_.m;
  if (!vertices_ || lo.size() != lo_.size() || hi.size() != hi_.size()) return {};
  for (Eigen::Index k = 0; k < lo.size(); ++k) {
    const bool same = k < nu ? lo[k] == lo_[k] && hi[k] == hi_[k] : lo_[k] <= lo[k] && hi[k] <= hi_[k];
    if (!same) return {};
  }
  FormsCut out;
  with_cut_layouts(model_, p_, vertices_, lo, hi, joint, [&](CutLayouts& L) { out = make_cut(model_, lo, hi, L, r_upper, r_lower); });
  return out;
}

CutSlices LongBoxForms::slice_cuts(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, int slices,
                                   const Eigen::VectorXd& domain_width, double r_upper, double r_lower) const {
  const int nu = model_.n + model_.m;
  CutSlices out;
  Eigen::Index axis = -1;
  double widest = 0;
  for (Eigen::Index k = nu; vertices_ && k < lo.size(); ++k) {
    const double w = k < domain_width.size() && domain_width[k] > 0 ? (hi[k] - lo[k]) / domain_width[k] : 0.0;
    if (w > widest) widest = w, axis = k;
  }
  if (axis < 0 || slices <= 1) {
    const bool joint = slices == 0 && vertices_;
    FormsCut c = lo == lo_ && hi == hi_ ? cut(r_upper, r_lower, joint) : piece_cut(lo, hi, r_upper, r_lower, joint);
    if (c.any()) out.push_back(std::move(c));
    return out;
  }
  Eigen::VectorXd slo = lo, shi = hi;
  for (int q = 0; q < slices; ++q) {
    slo[axis] = q == 0 ? lo[axis] : shi[axis];
    shi[axis] = q + 1 == slices ? hi[axis] : lo[axis] + (hi[axis] - lo[axis]) * (q + 1) / slices;
    FormsCut c = piece_cut(slo, shi, r_upper, r_lower);
    if (c.any()) out.push_back(std::move(c));
  }
  return out;
}

bool LongBoxForms::confirms(const FormsCut& c) const {
  const int nu = model_.n + model_.m;
  const int d = static_cast<int>(c.h.size());
  if ((d != nu && d != nu + model_.m) || model_.n != 2) return false;
  bool ok = false;
  with_cut_layouts(model_, p_, vertices_, lo_, hi_, d > nu, [&](CutLayouts& L) {
    ok = all_finite(L) && L.hdim == d;
    if (ok && c.certified_below > -kInf) ok = cut_upper(L, c.h, c.certified_below) <= 0;
    if (ok && c.violated_above < kInf) ok = cut_lower(L, c.h, c.violated_above) > 0;
  });
  return ok;
}

void cut_shares(const FormsCut& c, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, double& certified,
                double& violated) {
  certified = violated = 0;
  const std::size_t d = c.h.size();
  if (d == 0) return;
  // The box's (x, u) ranges in the forms box's symbols, eps_k = (z_k - c_k) / r_k,
  // and h . eps over it as a . y + h . alpha, y in [0, 1]^d.
  std::vector<double> a(d, 0.0);
  double base = 0;
  for (std::size_t k = 0; k < d; ++k) {
    const int q = static_cast<int>(k);
    const Affine s = Affine::symbol(c.forms_lo[q], c.forms_hi[q], q);
    const double r = s.a[k];
    if (!(r > 0) || c.h[k] == 0) continue;
    const double alpha = (lo[q] - s.c) / r, beta = (hi[q] - s.c) / r;
    base += c.h[k] * alpha;
    a[k] = c.h[k] * (beta - alpha);
  }
  // A margin of 1e-9 of h's range against the rounding of these figures.
  double hs = 0;
  for (double v : c.h) hs += std::fabs(v);
  const double margin = 1e-9 * hs;
  if (c.certified_below > -kInf) certified = halfspace_fraction(a, c.certified_below - base - margin);
  if (c.violated_above < kInf) {
    std::vector<double> na(d);
    for (std::size_t k = 0; k < d; ++k) na[k] = -a[k];
    violated = halfspace_fraction(na, -(c.violated_above - base + margin));
  }
}

double udot_overlap(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, const Eigen::VectorXd& flo,
                    const Eigen::VectorXd& fhi, Eigen::Index first) {
  double share = 1;
  for (Eigen::Index k = first; k < lo.size(); ++k) {
    const double w = hi[k] - lo[k];
    if (!(w > 0)) {
      if (!(flo[k] <= lo[k] && hi[k] <= fhi[k])) return 0;
      continue;
    }
    const double o = std::min(hi[k], fhi[k]) - std::max(lo[k], flo[k]);
    if (!(o > 0)) return 0;
    share *= std::min(1.0, o / w);
  }
  // Each quotient and product within a few ulps: 1e-12 covers them.
  return share * (1 - 1e-12);
}

void cut_shares(const CutSlices& cuts, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, double& certified,
                double& violated) {
  certified = violated = 0;
  for (const FormsCut& c : cuts) {
    if (c.h.empty()) continue;
    const double o = udot_overlap(lo, hi, c.forms_lo, c.forms_hi, static_cast<Eigen::Index>(c.h.size()));
    if (!(o > 0)) continue;
    double cs = 0, vs = 0;
    cut_shares(c, lo, hi, cs, vs);
    certified += o * cs;
    violated += o * std::min(vs, 1 - cs);
  }
  certified = std::min(certified, 1.0);
  violated = std::min(violated, 1 - certified);
}

BoxBounds long_affine_box_bounds(const Model& model, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi,
                                 EvalOptions options, Eigen::VectorXd* split_score, UdotPieceRequest pieces) {
  return LongBoxForms(model, lo, hi, options).bounds(split_score, pieces);
}

Eigen::VectorXd finish_split_score(Eigen::VectorXd s, double rem, const Eigen::VectorXd& lo,
                                   const Eigen::VectorXd& hi, Eigen::Index nu) {
  double wsum = 0;
  for (Eigen::Index k = 0; k < nu; ++k) wsum += hi[k] - lo[k];
  if (wsum > 0)
    for (Eigen::Index k = 0; k < nu; ++k) s[k] += rem * (hi[k] - lo[k]) / wsum;
  return std::isfinite(s.sum()) ? s : Eigen::VectorXd();
}

}  // namespace asnde
