// The eigenvalue bounds for n > 2 (verify/eigen_bounds.hpp): containment at
// sampled members of the set against long-double eigenvalues at zero tolerance,
// tightness where the answer is known, and the rounding terms each shown needed.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>

#include "models/residual.hpp"
#include "tests/bound_checks.hpp"
#include "tests/random_model.hpp"
#include "verify/affine_bounds.hpp"
#include "verify/affine_bounds_detail.hpp"
#include "verify/eigen_bounds.hpp"
#include "verify/residual_bounds.hpp"

namespace asnde {
namespace {

using LMat = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;

long double top_eig(const LMat& X) {
  return Eigen::SelfAdjointEigenSolver<LMat>(X).eigenvalues()[X.rows() - 1];
}

// A random set: centre with a spread spectrum, K symbols, remainders.
Mat<LongAffine> random_set(std::mt19937_64& rng, int n, int K, double coef_scale, double rem_scale) {
  std::normal_distribution<double> g(0, 1);
  Mat<LongAffine> S(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = i; j < n; ++j) {
      LongAffine x(g(rng) + (i == j ? -2.0 * i : 0.0));
      x.a.resize(static_cast<std::size_t>(K));
      for (double& v : x.a) v = coef_scale * g(rng);
      x.e = rem_scale * std::fabs(g(rng));
      S(i, j) = S(j, i) = x;
    }
  return S;
}

// A member of the set: eps at a random vertex (lambda_max is convex: the largest
// values are at vertices) or inside, D at random signs of e.
LMat member(std::mt19937_64& rng, const Mat<LongAffine>& S, bool vertex) {
  std::uniform_real_distribution<double> w(-1, 1);
  const int n = static_cast<int>(S.rows());
  const std::size_t K = S(0, 0).a.size();
  std::vector<long double> eps(K);
  for (auto& e : eps) e = vertex ? (w(rng) < 0 ? -1.0L : 1.0L) : static_cast<long double>(w(rng));
  LMat X(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = i; j < n; ++j) {
      const LongAffine& s = S(i, j);
      long double v = s.c;
      for (std::size_t k = 0; k < K; ++k) v += static_cast<long double>(s.a[k]) * eps[k];
      v += (vertex ? (w(rng) < 0 ? -1.0L : 1.0L) : static_cast<long double>(w(rng))) * s.e;
      X(i, j) = X(j, i) = v;
    }
  return X;
}

TEST(EigenBounds, RotatedBoundHoldsAtSampledMembersForEveryN) {
  std::mt19937_64 rng(11);
  for (int n : {3, 4, 5, 6, 8, 10, 12}) {
    for (int t = 0; t < 12; ++t) {
      const int K = 1 + t % 9;
      const double scale = t % 3 == 0 ? 1e-3 : t % 3 == 1 ? 0.05 : 0.5;
      const Mat<LongAffine> S = random_set(rng, n, K, scale, t % 4 == 0 ? 0.0 : 0.2 * scale);
      const QuadForms F(S);
      const double upper = lambda_max_upper_rotated(F);
      const double lower = lambda_max_lower_long(F);
      double l2 = 0, u2 = 0;
      long_lambda_max_bounds(S, 0, l2, u2);
      ASSERT_TRUE(std::isfinite(upper)) << n << " " << t;
      long double worst = -1e300L, least = 1e300L;
      for (int s = 0; s < 400; ++s) {
        const long double lm = top_eig(member(rng, S, s % 2 == 0));
        worst = std::max(worst, lm);
        least = std::min(least, lm);
      }
      EXPECT_GE(static_cast<long double>(upper), worst) << "n " << n << " t " << t;
      EXPECT_GE(static_cast<long double>(u2), worst) << "n " << n << " t " << t;
      EXPECT_LE(static_cast<long double>(lower), least) << "n " << n << " t " << t;
      EXPECT_LE(static_cast<long double>(l2), least) << "n " << n << " t " << t;
      EXPECT_LE(u2, upper);  // long_lambda_max_bounds takes the tightest
    }
  }
}

TEST(EigenBounds, AllPairsAtOnceHoldAtSampledMembersAndAgreeWithEachPair) {
  // rotated_bounds takes every pair's symbols' part from one matrix product; its
  // G must hold a^T X b at members of the set (long double, zero tolerance) and
  // agree with bilinear_range pair by pair up to the products' rounding. K runs
  // past the product's blocking (hundreds of symbols).
  std::mt19937_64 rng(41);
  for (int n : {3, 6, 10})
    for (int K : {1, 37, 700}) {
      const double scale = K > 100 ? 0.002 : 0.05;
      const Mat<LongAffine> S = random_set(rng, n, K, scale, 0.1 * scale);
      const QuadForms F(S);
      Eigen::MatrixXd C(n, n);
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) C(i, j) = S(i, j).c;
      const Eigen::MatrixXd V = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(C).eigenvectors();
      const Eigen::MatrixXd G = F.rotated_bounds(V);
      for (int a = 0; a < n; ++a)
        for (int b = a; b < n; ++b) {
          double lo = 0, hi = 0;
          F.bilinear_range(V.col(a).data(), V.col(b).data(), lo, hi);
          const double g = a == b ? hi : std::max(std::fabs(lo), std::fabs(hi));
          EXPECT_NEAR(G(a, b), g, 1e-12 * (std::fabs(g) + F.spread)) << n << " " << K << " " << a << " " << b;
          EXPECT_EQ(G(a, b), G(b, a));
        }
      for (int s = 0; s < 200; ++s) {
        const LMat X = member(rng, S, s % 2 == 0);
        const LMat Vl = V.cast<long double>();
        const LMat T = Vl.transpose() * X * Vl;
        for (int a = 0; a < n; ++a)
          for (int b = a; b < n; ++b) {
            if (a == b) {
              ASSERT_LE(T(a, a), static_cast<long double>(G(a, a))) << n << " " << K << " " << a;
            } else {
              ASSERT_LE(std::fabs(T(a, b)), static_cast<long double>(G(a, b))) << n << " " << K << " " << a << b;
            }
          }
      }
    }
}

TEST(EigenBounds, AllPairsAtOnceNeedTheirProductsRoundingTerm) {
  // v = (1, 1): alpha = (1, 2, 1) over the entries (0,0), (0,1), (1,1), and
  // t_k = c_0k + 2 c_1k + c_2k. Each symbol's coefficients are such that the
  // exact t_k is 1 but a double sum loses it to absorption: (1e16, 0.5, -1e16)
  // unless its outer terms are added first, (1e16, -0.5e16, 1) unless its first
  // two are; half the symbols of each kind, so that whatever order the matrix
  // product sums in, at least a quarter of the t_k come out 0. At eps = 1 the
  // quadratic form is the number of symbols; the computed sum of |t_k| (the
  // bound without its rounding term) is below that, and G must hold it.
  const int K = 64;
  Mat<LongAffine> S(2, 2);
  for (int p = 0; p < 3; ++p) {
    LongAffine x(0.0);
    x.a.assign(K, 0.0);
    for (int k = 0; k < K; ++k) {
      const double A[3] = {1e16, 0.5, -1e16}, B[3] = {1e16, -0.5e16, 1.0};
      x.a[static_cast<std::size_t>(k)] = (k % 2 == 0 ? A : B)[p];
    }
    S(p == 2 ? 1 : 0, p == 0 ? 0 : 1) = x;
  }
  S(1, 0) = S(0, 1);
  const QuadForms F(S);
  Eigen::Matrix2d V;
  V << 1, 1, 1, -1;
  const Eigen::MatrixXd G = F.rotated_bounds(V);
  // The value at eps = 1 (long double: exact here) and the computed |t_k|'s sum
  // from the same product.
  LMat X(2, 2);
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) {
      long double v = 0;
      for (double a : S(std::min(i, j), std::max(i, j)).a) v += a;
      X(i, j) = v;
    }
  const long double value = X(0, 0) + 2 * X(0, 1) + X(1, 1);
  ASSERT_EQ(value, static_cast<long double>(K));
  Eigen::MatrixXd A(3, 3);
  A << 1, 1, 1, 2, 0, -2, 1, -1, 1;  // the pairs (0,0), (0,1), (1,1) of V's columns
  const Eigen::MatrixXd T = F.coef * A;
  long double naive = 0;
  for (int k = 0; k < K; ++k) naive += std::fabs(static_cast<long double>(T(k, 0)));
  EXPECT_LE(naive, 0.75L * value);
  EXPECT_GE(static_cast<long double>(G(0, 0)), value);
}

TEST(EigenBounds, ConstantMatrixGivesItsTopEigenvalueToRounding) {
  std::mt19937_64 rng(12);
  for (int n = 3; n <= 12; ++n) {
    const Mat<LongAffine> S = random_set(rng, n, 0, 0, 0);
    LMat X(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) X(i, j) = S(std::min(i, j), std::max(i, j)).c;
    const long double lm = top_eig(X);
    const double upper = lambda_max_upper_rotated(QuadForms(S));
    EXPECT_GE(static_cast<long double>(upper), lm) << n;
    // Gershgorin's bound is off by the off-diagonal row sums (order 1 here).
    EXPECT_LT(static_cast<long double>(upper) - lm, 1e-13L * (1 + std::fabs(static_cast<double>(lm)))) << n;
  }
}

TEST(EigenBounds, SmallPerturbationCostsFirstOrderOnlyOnTheTopDirection) {
  // X = diag(-1, -2, ..., -n) + eps_0 D with D all ones of size h: lambda_max is
  // -1 + h + O(h^2) (the top diagonal entry moves by h, the coupling is second
  // order); Gershgorin's rows would give -1 + n h.
  for (int n : {3, 6, 10}) {
    const double h = 1e-3;
    Mat<LongAffine> S(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        LongAffine x(i == j ? -1.0 - i : 0.0);
        x.a = {h};
        S(i, j) = x;
      }
    const double upper = lambda_max_upper_rotated(QuadForms(S));
    EXPECT_GE(upper, -1 + h);  // eps_0 = 1: the top entry is -1 + h
    EXPECT_LT(upper, -1 + h + 2 * n * h * h) << n;
  }
}

TEST(EigenBounds, OstrowskiCorrectionForANonOrthogonalBasis) {
  // T = Q^T X Q = diag(lambda) exactly for X = Q^-T diag(lambda) Q^-1, Q = s I:
  // lambda_max(X) = lambda_top / s^2, beyond lambda_top for s < 1 (lambda > 0)
  // and for s > 1 (lambda < 0). Without the correction the bound would be lambda_top.
  const int n = 3;
  for (double s : {0.9, 1.1}) {
    for (double top : {0.5, -0.5}) {
      const Eigen::MatrixXd G = Eigen::Vector3d(-3, -2, top).asDiagonal();
      const double exact = top / (s * s);
      const double bound = eigenbasis_upper(s * Eigen::MatrixXd::Identity(n, n), G);
      EXPECT_GE(bound, exact) << s << " " << top;
      if ((s < 1) == (top > 0)) {
        EXPECT_GT(exact, top);  // the case the correction is for
      }
    }
  }
  // A basis far from orthogonal gives no bound.
  EXPECT_EQ(eigenbasis_upper(0.5 * Eigen::MatrixXd::Identity(n, n), Eigen::Matrix3d(Eigen::Vector3d(-3, -2, -1).asDiagonal())),
            std::numeric_limits<double>::infinity());
}

TEST(EigenBounds, IntervalMatrixBoundsHoldAtVerticesAndAreTightForPoints) {
  std::mt19937_64 rng(13);
  std::normal_distribution<double> g(0, 1);
  std::uniform_int_distribution<int> bit(0, 1);
  for (int n : {3, 5, 8}) {
    for (double r : {0.0, 1e-6, 0.1}) {
      IMat X(n, n);
      LMat C(n, n);
      for (int i = 0; i < n; ++i)
        for (int j = i; j < n; ++j) {
          const double c = g(rng) - (i == j ? 1.5 * i : 0.0);
          C(i, j) = C(j, i) = c;
          X(i, j) = X(j, i) = Interval(c - r, c + r);
        }
      double lower = 0, upper = 0;
      lambda_max_bounds(X, lower, upper);
      for (int s = 0; s < 300; ++s) {
        LMat V = C;
        for (int i = 0; i < n; ++i)
          for (int j = i; j < n; ++j) V(i, j) = V(j, i) = C(i, j) + (bit(rng) ? r : -r);
        const long double lm = top_eig(V);
        EXPECT_GE(static_cast<long double>(upper), lm) << n << " " << r;
        EXPECT_LE(static_cast<long double>(lower), lm) << n << " " << r;
      }
      if (r == 0) {
        const long double lm = top_eig(C);
        EXPECT_LT(static_cast<long double>(upper) - lm, 1e-12L) << n;
        EXPECT_GT(static_cast<long double>(lower) - lm, -1e-12L) << n;
      }
    }
  }
}

// The largest lambda_max over the vertices of the first d symbols' cube, the
// others at +-1 too (every vertex of the whole cube when the set has at most
// 12 symbols), remainders at every sign: long double, for sets small enough.
long double vertex_max(const Mat<LongAffine>& S) {
  const int n = static_cast<int>(S.rows());
  const std::size_t K = S(0, 0).a.size();
  long double worst = -1e300L;
  for (std::size_t mask = 0; mask < (std::size_t{1} << K); ++mask) {
    LMat X(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = i; j < n; ++j) {
        long double v = S(i, j).c;
        for (std::size_t k = 0; k < K; ++k) v += ((mask >> k) & 1 ? 1.0L : -1.0L) * S(i, j).a[k];
        X(i, j) = X(j, i) = v;
      }
    worst = std::max(worst, top_eig(X));
  }
  return worst;
}

TEST(EigenBounds, VertexBoundHoldsAtSampledMembersForEveryN) {
  // Sets with d input symbols (fewer and more than the vertices enumerated),
  // hundreds of other symbols, remainders; the bound with every other symbol
  // kept and with most folded into the remainders. Members at vertices and
  // inside, long double eigenvalues, zero tolerance.
  std::mt19937_64 rng(71);
  std::normal_distribution<double> g(0, 1);
  for (int n : {3, 4, 6, 10})
    for (int t = 0; t < 6; ++t) {
      const int d = t % 2 == 0 ? 4 : 9, K = d + (t < 4 ? 300 : 3);
      const double scale = t % 3 == 0 ? 0.3 : 0.03;
      Mat<LongAffine> S = random_set(rng, n, K, 0.0, t % 2 == 0 ? 0.0 : 0.01);
      for (int i = 0; i < n; ++i)
        for (int j = i; j < n; ++j) {
          for (int k = 0; k < K; ++k)
            S(i, j).a[static_cast<std::size_t>(k)] = (k < d ? scale : 0.1 * scale / std::sqrt(K)) * g(rng);
          S(j, i) = S(i, j);
        }
      const QuadForms F(S);
      for (int kept : {0, 16, K}) {
        const double upper = lambda_max_upper_vertices(F, d, 6, std::numeric_limits<double>::infinity(), kept);
        ASSERT_TRUE(std::isfinite(upper)) << n << " " << t << " " << kept;
        for (int s = 0; s < 300; ++s) {
          const long double lm = top_eig(member(rng, S, s % 2 == 0));
          ASSERT_GE(static_cast<long double>(upper), lm) << "n " << n << " t " << t << " kept " << kept;
        }
      }
    }
}

TEST(EigenBounds, VertexBoundIsTheVertexMaximumWithoutARest) {
  // With at most 6 symbols and no remainders the perturbation is X(v)'s
  // rounding alone: the bound is the largest lambda_max over the cube's
  // vertices, which is the set's maximum, up to rounding.
  std::mt19937_64 rng(72);
  for (int n : {3, 5, 8, 12})
    for (int K : {1, 3, 6}) {
      const Mat<LongAffine> S = random_set(rng, n, K, 0.4, 0.0);
      const long double exact = vertex_max(S);
      const double upper = lambda_max_upper_vertices(QuadForms(S), K, 6);
      EXPECT_GE(static_cast<long double>(upper), exact) << n << " " << K;
      EXPECT_LT(static_cast<long double>(upper) - exact, 1e-12L * (1 + std::fabs(static_cast<double>(exact))))
          << n << " " << K;
    }
}

TEST(EigenBounds, VertexBoundResolvesCouplingsToAFarEigenvalue) {
  // The shape of the trained cart-pole's boxes in the frame: a top eigenvalue
  // -0.1 near two others, a far one at -6.4, and five input symbols that move
  // the couplings to the far direction by about 0.3 each and the near block by
  // 0.02. The eigenbasis bound takes every coupling at its largest at once;
  // the vertex bound is the set's maximum (no other symbols, no remainders).
  std::mt19937_64 rng(73);
  std::normal_distribution<double> g(0, 1);
  const int n = 4, K = 5;
  const double centre[n] = {-6.4, -0.5, -0.2, -0.1};
  double rotated_loss = 0;
  for (int t = 0; t < 8; ++t) {
    Mat<LongAffine> S(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = i; j < n; ++j) {
        LongAffine x(i == j ? centre[i] : 0.0);
        x.a.resize(K);
        for (double& v : x.a) v = (i == 0 && j > 0 ? 0.3 : 0.02) * g(rng);
        S(i, j) = S(j, i) = x;
      }
    const QuadForms F(S);
    const long double exact = vertex_max(S);
    const double vertices = lambda_max_upper_vertices(F, K, 6), rotated = lambda_max_upper_rotated(F);
    EXPECT_GE(static_cast<long double>(vertices), exact) << t;
    EXPECT_LT(static_cast<long double>(vertices) - exact, 1e-12L) << t;
    EXPECT_GE(static_cast<long double>(rotated), exact) << t;
    rotated_loss += (rotated - static_cast<double>(exact)) / 8;
    // Where a vertex's own top eigenvalue is above stop_above no bound below
    // it can come out: +inf (the caller keeps its own); below, the same bound.
    EXPECT_EQ(lambda_max_upper_vertices(F, K, 6, static_cast<double>(exact) - 1e-9),
              std::numeric_limits<double>::infinity());
    EXPECT_EQ(lambda_max_upper_vertices(F, K, 6, vertices), vertices);
    // Fewer symbols enumerated, the others as a perturbation: looser.
    EXPECT_GT(lambda_max_upper_vertices(F, K, 2), vertices) << t;
  }
  EXPECT_GT(rotated_loss, 0.2);  // 0.40 on these sets
}

TEST(EigenBounds, LinearThreeStateModelIsCertifiedInOneBox) {
  // f = A x + B u, M = P with A^T P + P A = -I, lambda so that
  // S = -I + 2 lambda P has lambda_max exactly -0.01 everywhere (issue 19's case:
  // Gershgorin's bound of this S was +0.186).
  testing::RandomModelSpec spec;
  spec.n = 3;
  spec.metric = MetricKind::kConstant;
  Model model = testing::random_model(spec, 5);
  model.f.net.layers.clear();
  Eigen::Matrix3d A;
  A << -1.2, 0.8, 0.3, -0.5, -0.9, 0.6, 0.2, -0.7, -1.1;
  model.f.A0 = A;
  // vec(A^T P + P A) = (I kron A^T + A^T kron I) vec(P) = -vec(I).
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  Eigen::MatrixXd Kr(9, 9);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) Kr.block(3 * i, 3 * j, 3, 3) = I(i, j) * A.transpose() + A(j, i) * I;
  Eigen::VectorXd rhs = -Eigen::Map<const Eigen::VectorXd>(I.data(), 9);
  const Eigen::VectorXd vp = Kr.fullPivLu().solve(rhs);
  Eigen::Matrix3d P = Eigen::Map<const Eigen::Matrix3d>(vp.data());
  P = 0.5 * (P + P.transpose());
  const double top = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(P).eigenvalues()[2];
  model.metric.constant = P;
  model.lambda = 0.99 / (2 * top);
  const double r = -1 + 2 * model.lambda * top;  // -0.01 up to rounding
  const Box dom = model.domain.joint();
  for (bool lng : {true, false}) {
    const BoxBounds b = lng ? long_affine_box_bounds(model, dom.lo, dom.hi) : affine_box_bounds(model, dom.lo, dom.hi);
    EXPECT_LT(b.r_upper, 0) << lng;
    EXPECT_GE(b.r_upper, r - 1e-12) << lng;
    EXPECT_LT(b.r_upper, r + 1e-9) << lng;
  }
  double lo = 0, hi = 0;
  lambda_max_bounds(enclose_residual(model, dom.lo, dom.hi).S, lo, hi);
  EXPECT_LT(hi, r + 1e-9);
}

// Every bounder's box bounds hold at sampled points of small boxes of random
// models with 3 to 10 states and every metric kind.
class HighDimBounds : public ::testing::TestWithParam<int> {};

TEST_P(HighDimBounds, BoxBoundsHoldAtSampledPoints) {
  const int n = GetParam();
  for (MetricKind kind : {MetricKind::kConstant, MetricKind::kNetwork, MetricKind::kNetworkFull}) {
    testing::RandomModelSpec spec;
    spec.n = n;
    spec.m = n >= 6 ? 2 : 1;
    spec.metric = kind;
    spec.hidden = 8;
    spec.activation = Activation::kTanh;
    const Model model = testing::random_model(spec, 40 + n);
    const ResidualEvaluator eval(model);
    const Box dom = model.domain.joint();
    std::mt19937_64 rng(static_cast<std::uint64_t>(n));
    std::uniform_real_distribution<double> w(0, 1);
    for (double frac : {1e-4, 1e-2}) {
      Eigen::VectorXd c(dom.lo.size());
      for (Eigen::Index i = 0; i < c.size(); ++i) c[i] = dom.lo[i] + w(rng) * (dom.hi[i] - dom.lo[i]);
      const Eigen::VectorXd lo = (c - frac * dom.width()).cwiseMax(dom.lo);
      const Eigen::VectorXd hi = (c + frac * dom.width()).cwiseMin(dom.hi);
      const BoxBounds a = affine_box_bounds(model, lo, hi);
      const BoxBounds l = long_affine_box_bounds(model, lo, hi);
      const ResidualEnclosure e = enclose_residual(model, lo, hi);
      // The vertex bound made whatever the eigenbasis bound gives, on the
      // residual's long forms (udot a symbol, coordinates).
      const ResidualParts<LongAffine> parts = long_affine_residual(model, lo, hi);
      const double v = long_lambda_max_upper(parts.S, QuadForms(parts.S), model.n + 2 * model.m,
                                             std::numeric_limits<double>::infinity(),
                                             std::numeric_limits<double>::infinity());
      ASSERT_TRUE(std::isfinite(l.r_upper)) << n << " " << metric_kind_name(kind);
      ASSERT_TRUE(std::isfinite(v)) << n << " " << metric_kind_name(kind);
      for (int s = 0; s < 25; ++s) {
        Eigen::VectorXd z(lo.size());
        for (Eigen::Index i = 0; i < z.size(); ++i) z[i] = lo[i] + w(rng) * (hi[i] - lo[i]);
        const PointDetail d = eval.detail(z.data());
        const PointSummary ps = eval.summarize(d);
        const std::string where = "n " + std::to_string(n) + " " + metric_kind_name(kind);
        testing::expect_bounds_hold_at(d, ps, a, where + " affine");
        testing::expect_bounds_hold_at(d, ps, l, where + " long");
        EXPECT_LE(ps.r, e.r_upper + 1e-12 * (1 + d.S.cwiseAbs().maxCoeff())) << where;
        EXPECT_LE(ps.r, v + 1e-12 * (1 + d.S.cwiseAbs().maxCoeff())) << where << " vertices";
        EXPECT_GE(ps.r, e.r_lower - 1e-12 * (1 + d.S.cwiseAbs().maxCoeff())) << where;
      }
      // On the smallest box the bounds are close: the rotated bound's loss is
      // about the forms' spread, not Gershgorin's off-diagonal row sums.
      if (frac == 1e-4) {
        const PointSummary pc = eval.summarize(eval.detail(c.data()));
        EXPECT_LT(l.r_upper - pc.r, 0.05 * (1 + std::fabs(pc.r))) << n << " " << metric_kind_name(kind);
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(States, HighDimBounds, ::testing::Values(3, 4, 6, 10));

}  // namespace
}  // namespace asnde
