#pragma once
// The affine bounder's pieces shared by its files (verify/affine_bounds.cpp: the
// residual on forms and the eigenvalue bounds of its matrices;
// verify/udot_vertices.cpp: udot at the vertices and the udot pieces;
// verify/box_forms.cpp: LongBoxForms and the splitter's scores; verify/cuts.cpp:
// the cuts). Not part of the verifier's interface.
#include <Eigen/Dense>

#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <vector>

#include "models/checkpoint.hpp"
#include "models/residual.hpp"
#include "verify/affine_bounds.hpp"
#include "verify/eigen_bounds.hpp"
#include "verify/long_affine.hpp"

namespace asnde {

/// The upper bound of lambda_max over the set of S, whose quadratic-form layout Q
/// is: for n = 2 the direction search (refined only while it could still come out
/// at or below a finite stop_above), for n > 2 the centre's eigenbasis, then the
/// input symbols' vertices (lambda_max_upper_vertices) only while that could
/// still come out at or below vertex_stop_above (+inf: always, -inf: never; the
/// folded forms' vertices where the eigenbasis fails).
double long_lambda_max_upper(const Mat<LongAffine>& S, const QuadForms& Q, int short_symbols,
                             double stop_above = std::numeric_limits<double>::infinity(),
                             double vertex_stop_above = -std::numeric_limits<double>::infinity());
/// The same, with S made by S_of() only where it is needed (n = 1, and n > 2
/// where the eigenbasis bound fails).
double long_lambda_max_upper(const std::function<const Mat<LongAffine>&()>& S_of, const QuadForms& Q,
                             int short_symbols, double stop_above = std::numeric_limits<double>::infinity(),
                             double vertex_stop_above = -std::numeric_limits<double>::infinity());
/// The metric's and the gains' bounds (everything but r) from the long forms.
void long_metric_bounds(const Model& model, const ResidualParts<LongAffine>& p, BoxBounds& b);

/// Neither bound decides: not r_upper <= 0 and not r_lower > 0 (NaN undecided).
inline bool undecided(double lower, double upper) { return !(upper <= 0) && !(lower > 0); }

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
  // come out at or below stop_above; the n > 2 vertex bound only while it could
  // come out at or below vertex_stop_above (long_lambda_max_upper).
  UdotVertexBounder(const ResidualParts<LongAffine>& p, int n, int m,
                    double stop_above = std::numeric_limits<double>::infinity(),
                    double vertex_stop_above = -std::numeric_limits<double>::infinity())
      : p_(p), n_(n), m_(m), stop_above_(stop_above), vertex_stop_above_(vertex_stop_above) {}

  // r_lower and r_upper over the (x, u) box times the udot box [ulo, uhi].
  void bounds(const std::vector<double>& ulo, const std::vector<double>& uhi, double& lower, double& upper) {
    lower = this->lower(ulo, uhi);
    upper = this->upper(ulo, uhi);
  }

  // The upper bound: the largest over the udot box's vertices.
  double upper(const std::vector<double>& ulo, const std::vector<double>& uhi) {
    double upper = -std::numeric_limits<double>::infinity();
    for_each_vertex(ulo, uhi, [&](const std::vector<double>& v) {
      Vertex& x = vertex(v);
      if (!x.has_upper) {
        auto S_of = [&]() -> const Mat<LongAffine>& {
          if (!x.S) x.S = at(v);
          return *x.S;
        };
        x.upper = long_lambda_max_upper(S_of, x.Q, n_ + 2 * m_, stop_above_, vertex_stop_above_);
        x.has_upper = true;
      }
      upper = std::max(upper, x.upper);
      if (!(x.upper < std::numeric_limits<double>::infinity())) upper = std::numeric_limits<double>::infinity();  // also NaN
    });
    return upper;
  }

  // The lower bound: the Rayleigh quotient at one direction for every vertex, the
  // top eigenvector at the udot box's centre.
  double lower(const std::vector<double>& ulo, const std::vector<double>& uhi) {
    const Eigen::VectorXd w = direction(ulo, uhi);
    double lower = std::numeric_limits<double>::infinity();
    for_each_vertex(ulo, uhi, [&](const std::vector<double>& v) {
      const QuadForms& Q = vertex(v).Q;
      double l = -std::numeric_limits<double>::infinity(), h_unused = std::numeric_limits<double>::infinity();
      if (Q.finite) Q.rayleigh(w.data(), l, h_unused);
      lower = std::min(lower, l);
    });
    return std::isnan(lower) ? -std::numeric_limits<double>::infinity() : lower;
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
          c += p_.udot_sign * p_.dM_du[q](i, j).c * 0.5 * (ulo[q] + uhi[q]);
        }
        C(i, j) = c;
      }
    return top_eigenvector(0.5 * (C + C.transpose()));
  }

  // S at the udot point v.
  Mat<LongAffine> at(const std::vector<double>& v) const {
    Mat<LongAffine> S = p_.S;
    LongAffine term;
    for (int j = 0; j < m_; ++j)
      for (Eigen::Index i = 0; i < S.size(); ++i) {
        scale_into(term, p_.dM_du[static_cast<std::size_t>(j)](i), p_.udot_sign * v[static_cast<std::size_t>(j)]);
        S(i) += term;
      }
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
      if (!x.S) x.S = at(v);
      out.emplace_back(&*x.S, &x.Q);
    });
    return out;
  }

 private:
  // At a udot point: S's quadratic-form layout, S itself once the cuts ask for
  // it, and (once asked) the upper bound.
  struct Vertex {
    QuadForms Q;
    std::optional<Mat<LongAffine>> S;
    double upper = std::numeric_limits<double>::infinity();
    bool has_upper = false;
  };
  Vertex& vertex(const std::vector<double>& v) {
    auto hit = vertices_.find(v);
    if (hit == vertices_.end()) {
      std::vector<double> scale(static_cast<std::size_t>(m_));
      for (int j = 0; j < m_; ++j) scale[static_cast<std::size_t>(j)] = p_.udot_sign * v[static_cast<std::size_t>(j)];
      hit = vertices_.emplace(v, Vertex{QuadForms(p_.S, p_.dM_du, scale.data()), std::nullopt}).first;
    }
    return hit->second;
  }

  const ResidualParts<LongAffine>& p_;
  int n_, m_;
  double stop_above_, vertex_stop_above_;
  std::map<std::vector<double>, Vertex> vertices_;
};

/// The udot pieces of an undecided box along udot coordinate `axis`
/// (verify/udot_vertices.cpp).
std::vector<UdotPiece> udot_pieces(UdotVertexBounder& V, const std::vector<double>& ulo,
                                   const std::vector<double>& uhi, int axis, double min_width,
                                   const BoxBounds& box);

}  // namespace asnde
