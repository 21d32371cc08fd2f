// The affine bounder's frame (BounderOptions::eigen_frame) and the long forms'
// matrix products it runs on:
//  * product, product_transposed and add_scaled on long forms give Eigen's
//    centres and coefficients bit for bit, and remainders no larger (the exact
//    zero terms they leave out only added up() steps); += is + bit for bit;
//  * with any invertible frame Q the forms of A and S contain A Q and Q^T S Q
//    at sampled points, for every kind of model with n = 3;
//  * bounds in the frame come back to S's coordinates through Q's departure
//    from orthogonality, in the cases where leaving that factor out is wrong;
//  * on a wide cart-pole cell the frame's bound is far below the coordinates'.
#include <gtest/gtest.h>

#include <random>

#include "models/checkpoint.hpp"
#include "tests/bound_checks.hpp"
#include "tests/random_model.hpp"
#include "verify/affine_bounds.hpp"
#include "verify/eigen_bounds.hpp"
#include "verify/long_affine.hpp"

namespace asnde {
namespace {

LongAffine random_form(std::mt19937_64& rng, int kind) {
  std::normal_distribution<double> g(0, 1);
  std::uniform_int_distribution<int> len(1, 40);
  LongAffine x;
  if (kind == 0) return x;             // exact zero
  if (kind == 1) return LongAffine(g(rng));  // a constant
  x.c = g(rng);
  x.a.resize(static_cast<std::size_t>(len(rng)));
  for (double& v : x.a) v = g(rng);
  x.e = std::fabs(g(rng)) * 1e-3;
  return x;
}

Mat<LongAffine> random_matrix(std::mt19937_64& rng, Eigen::Index r, Eigen::Index c, bool lower = false) {
  std::uniform_int_distribution<int> kind(0, 5);
  Mat<LongAffine> X(r, c);
  for (Eigen::Index j = 0; j < c; ++j)
    for (Eigen::Index i = 0; i < r; ++i) X(i, j) = lower && j > i ? LongAffine() : random_form(rng, kind(rng));
  return X;
}

// Same centre and coefficients; a remainder at most the reference's, and within
// the up() steps of the exact zero terms below it.
void expect_same_form(const LongAffine& ours, const LongAffine& ref, const char* what) {
  EXPECT_EQ(ours.c, ref.c) << what;
  const std::size_t len = std::max(ours.a.size(), ref.a.size());
  for (std::size_t k = 0; k < len; ++k) ASSERT_EQ(ours.coef(k), ref.coef(k)) << what << " coefficient " << k;
  // Each exact zero term Eigen adds costs its sum u times the sum's magnitude,
  // and a factor 1 + 2^-40 on the remainder (up()).
  EXPECT_LE(ours.e, ref.e) << what;
  EXPECT_GE(ours.e, ref.e * (1 - 1e-10) - 16 * 0x1p-53 * ref.magnitude() - 1e-290) << what;
}

TEST(LongProducts, EqualEigensProductsEntryForEntry) {
  std::mt19937_64 rng(41);
  for (int rep = 0; rep < 20; ++rep) {
    const Eigen::Index n = 2 + rep % 4;
    const Mat<LongAffine> X = random_matrix(rng, n, n + 1), Y = random_matrix(rng, n + 1, n);
    const Mat<LongAffine> P = product<LongAffine>(X, Y), R = X * Y;
    for (Eigen::Index i = 0; i < R.size(); ++i) expect_same_form(P(i), R(i), "X Y");
    const Mat<LongAffine> Z = random_matrix(rng, n, n + 1);
    const Mat<LongAffine> PT = product_transposed<LongAffine>(X, Z), RT = X * Z.transpose();
    for (Eigen::Index i = 0; i < RT.size(); ++i) expect_same_form(PT(i), RT(i), "X Z^T");
    // A Gram matrix of a triangular factor: Eigen's lower triangle, mirrored.
    const Mat<LongAffine> L = random_matrix(rng, n, n, true);
    const Mat<LongAffine> G = product_transposed<LongAffine>(L, L), RG = L * L.transpose();
    for (Eigen::Index j = 0; j < n; ++j)
      for (Eigen::Index i = j; i < n; ++i) {
        expect_same_form(G(i, j), RG(i, j), "L L^T");
        EXPECT_TRUE(G(j, i) == G(i, j));
      }
    Mat<LongAffine> acc = random_matrix(rng, n, n), ref = acc;
    const Mat<LongAffine> D = random_matrix(rng, n, n);
    const LongAffine s = random_form(rng, 2 + rep % 2);
    add_scaled<LongAffine>(acc, D, s);
    ref = ref + D * s;
    for (Eigen::Index i = 0; i < ref.size(); ++i) expect_same_form(acc(i), ref(i), "acc + D s");
  }
}

TEST(LongProducts, InPlaceSumsAreTheSumsBitForBit) {
  std::mt19937_64 rng(42);
  std::uniform_int_distribution<int> kind(0, 3);
  for (int rep = 0; rep < 200; ++rep) {
    const LongAffine x = random_form(rng, kind(rng)), y = random_form(rng, kind(rng));
    LongAffine s = x, d = x, t = x;
    s += y;
    d -= y;
    t += t;
    EXPECT_TRUE(s == x + y);
    EXPECT_EQ(s.e, (x + y).e);
    EXPECT_TRUE(d == x - y);
    EXPECT_EQ(d.e, (x - y).e);
    EXPECT_TRUE(t == x + x);
    EXPECT_EQ(t.e, (x + x).e);
    LongAffine p;
    multiply_into(p, x, y);
    EXPECT_TRUE(p == x * y);
  }
}

using testing::expect_contains;
using testing::symbols_at;

TEST(EigenFrame, FormsHoldTheFramesMatricesAtSampledPoints) {
  int models = 0;
  const auto specs = testing::all_specs();
  for (std::size_t si = 0; si < specs.size(); ++si) {
    if (specs[si].n < 3) continue;
    const Model model = testing::random_model(specs[si], 7700 + static_cast<int>(si));
    if (model.metric.is_dual()) continue;
    ++models;
    const int n = model.n;
    const ResidualEvaluator eval(model);
    const Box dom = model.domain.joint();
    std::mt19937_64 rng(300 + si);
    std::uniform_real_distribution<double> w(0, 1);
    std::normal_distribution<double> g(0, 1);
    // Any invertible Q: an orthogonal one scaled by 1.1 and perturbed.
    Eigen::MatrixXd R(n, n);
    for (Eigen::Index i = 0; i < R.size(); ++i) R(i) = g(rng);
    const Eigen::MatrixXd orthogonal = Eigen::HouseholderQR<Eigen::MatrixXd>(R).householderQ();
    Eigen::MatrixXd Q = 1.1 * orthogonal;
    for (Eigen::Index i = 0; i < Q.size(); ++i) Q(i) += 0.05 * g(rng);
    for (double frac : {1e-3, 0.05, 0.3}) {
      Eigen::VectorXd c(dom.size());
      for (Eigen::Index i = 0; i < c.size(); ++i) c[i] = dom.lo[i] + w(rng) * (dom.hi[i] - dom.lo[i]);
      const Eigen::VectorXd lo = (c - frac * dom.width()).cwiseMax(dom.lo);
      const Eigen::VectorXd hi = (c + frac * dom.width()).cwiseMin(dom.hi);
      const ResidualParts<LongAffine> p = long_affine_residual(model, lo, hi, {}, &Q);
      for (int s = 0; s < 25; ++s) {
        Eigen::VectorXd z(c.size());
        for (Eigen::Index i = 0; i < z.size(); ++i) z[i] = lo[i] + w(rng) * (hi[i] - lo[i]);
        if (s == 0) z = lo;
        const auto eps = symbols_at(z, lo, hi);
        const PointDetail d = eval.detail(z.data());
        const Eigen::MatrixXd AQ = d.A * Q, QSQ = Q.transpose() * d.S * Q;
        const std::string where = "spec " + std::to_string(si) + " frac " + std::to_string(frac);
        for (Eigen::Index i = 0; i < AQ.size(); ++i) expect_contains(p.A(i), eps, AQ(i), where + " A Q");
        for (Eigen::Index i = 0; i < QSQ.size(); ++i) expect_contains(p.S(i), eps, QSQ(i), where + " Q^T S Q");
        for (Eigen::Index i = 0; i < d.M.size(); ++i) expect_contains(p.M(i), eps, d.M(i), where + " M");
        for (Eigen::Index i = 0; i < d.B.size(); ++i) expect_contains(p.B(i), eps, d.B(i), where + " B");
      }
      // The bounder's own frame (S's eigenvectors at the centre): its bounds hold too.
      const BoxBounds b = long_affine_box_bounds(model, lo, hi);
      for (int s = 0; s < 25; ++s) {
        Eigen::VectorXd z(c.size());
        for (Eigen::Index i = 0; i < z.size(); ++i) z[i] = lo[i] + w(rng) * (hi[i] - lo[i]);
        const PointDetail d = eval.detail(z.data());
        testing::expect_bounds_hold_at(d, eval.summarize(d), b, "spec " + std::to_string(si));
      }
    }
  }
  EXPECT_GE(models, 8);
}

TEST(EigenFrame, BoundsComeBackThroughTheFramesDepartureFromOrthogonality) {
  // S with known eigenvalues, Q = s I with s = 1.1 and 0.9: lambda_max(Q^T S Q)
  // = s^2 lambda_max(S), delta = |s^2 - 1| sqrt(3) bounds ||Q^T Q - I||_F.
  for (double s : {1.1, 0.9})
    for (double top : {-1.0, 1.0}) {
      const double delta = std::fabs(s * s - 1) * std::sqrt(3.0) * (1 + 1e-15);
      const double t = s * s * top;  // lambda_max in the frame, exactly (up to rounding)
      BoxBounds b;
      b.r_upper = t * (1 + 1e-15 * (t > 0 ? 1 : -1));
      b.r_lower = t * (1 - 1e-15 * (t > 0 ? 1 : -1));
      frame_to_coordinates(b, delta);
      EXPECT_LE(b.r_lower, top) << "s " << s << " top " << top;
      EXPECT_GE(b.r_upper, top) << "s " << s << " top " << top;
      EXPECT_EQ(b.r_upper <= 0, t <= 0);  // signs are kept
    }
  // The defect the bounder takes for its frame: ||Q^T Q - I||_F, from above.
  for (double s : {1.1, 0.9}) {
    const double exact = std::fabs(s * s - 1) * std::sqrt(3.0);
    const double delta = orthogonality_defect(s * Eigen::MatrixXd::Identity(3, 3));
    EXPECT_GE(delta, exact);
    EXPECT_LE(delta, exact * (1 + 1e-12));
  }
  BoxBounds none;
  frame_to_coordinates(none, 0.1);  // infinite bounds stay so
  EXPECT_EQ(none.r_upper, std::numeric_limits<double>::infinity());
  EXPECT_EQ(none.r_lower, -std::numeric_limits<double>::infinity());
}

TEST(EigenFrame, BoundsAWideCartPoleCellFarBelowTheCoordinates) {
  const Model model = load_checkpoint(ASNDE_EXAMPLES_DIR "/trained/cartpole-asnde-adaptive.json");
  const Box dom = model.domain.joint();
  // The middle half, per (x, u) axis, of the tube cell {7, 10, 7, 6, 7} of 16.
  const int cell[5] = {7, 10, 7, 6, 7};
  Eigen::VectorXd lo = dom.lo, hi = dom.hi;
  for (int k = 0; k < 5; ++k) {
    const double c = dom.lo[k] + dom.width()[k] * (cell[k] + 0.5) / 16.0, w = dom.width()[k] / 32.0;
    lo[k] = c - w / 2;
    hi[k] = c + w / 2;
  }
  EvalOptions coordinates;
  coordinates.bounder.eigen_frame = false;
  const BoxBounds framed = long_affine_box_bounds(model, lo, hi);
  const BoxBounds plain = long_affine_box_bounds(model, lo, hi, coordinates);
  // Measured: 0.098 against 0.70 (sampled max r about -0.08).
  EXPECT_LT(framed.r_upper, 0.25 * plain.r_upper);
  EXPECT_LE(framed.r_lower, framed.r_upper);
  const ResidualEvaluator eval(model);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> w(0, 1);
  for (int s = 0; s < 50; ++s) {
    Eigen::VectorXd z(lo.size());
    for (Eigen::Index i = 0; i < z.size(); ++i) z[i] = lo[i] + w(rng) * (hi[i] - lo[i]);
    const PointDetail d = eval.detail(z.data());
    testing::expect_bounds_hold_at(d, eval.summarize(d), framed, "cart-pole cell");
  }
}

}  // namespace
}  // namespace asnde
