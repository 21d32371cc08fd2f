// Soundness of the network enclosures: over many seeded random networks of
// every activation and random boxes, every sampled value and Jacobian lies
// inside the enclosure (the "bounds contain the truth" property).
#include <gtest/gtest.h>

#include <random>

#include "tests/random_model.hpp"
#include "verify/network_bounds.hpp"

namespace asnde {
namespace {

TEST(NetworkBounds, EnclosuresContainSampledValuesAndJacobians) {
  int checked = 0;
  for (const auto& spec : testing::all_specs()) {
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      const Model model = testing::random_model(spec, 3000 + seed + static_cast<std::uint64_t>(checked));
      const Network& net = model.f.net;
      const Eigen::Index k = net.input_width();
      std::mt19937_64 rng(seed + static_cast<std::uint64_t>(checked));
      std::uniform_real_distribution<double> u(-1.5, 1.5), w(0.0, 1.0);
      for (double scale : {1e-6, 1e-3, 0.1, 1.0}) {
        Eigen::VectorXd c(k), lo(k), hi(k);
        for (Eigen::Index i = 0; i < k; ++i) c[i] = u(rng);
        lo = c.array() - scale;
        hi = c.array() + scale;
        const NetworkEnclosure e = enclose_network(net, lo, hi);
        for (int s = 0; s < 40; ++s) {
          Eigen::VectorXd v(k);
          for (Eigen::Index i = 0; i < k; ++i) v[i] = s == 0 ? lo[i] : s == 1 ? hi[i] : lo[i] + w(rng) * (hi[i] - lo[i]);
          Eigen::VectorXd y;
          Eigen::MatrixXd J;
          net.value_and_jacobian<double>(v, y, J);
          for (Eigen::Index i = 0; i < y.size(); ++i) {
            // The point evaluation is itself rounded: allow its own error, far below any radius here.
            const double tol = 1e-13 * (1 + std::fabs(y[i]));
            ASSERT_GE(y[i], e.value[i].lo() - tol) << "value " << i << " scale " << scale;
            ASSERT_LE(y[i], e.value[i].hi() + tol) << "value " << i << " scale " << scale;
            for (Eigen::Index j = 0; j < J.cols(); ++j) {
              const double tj = 1e-13 * (1 + std::fabs(J(i, j)));
              ASSERT_GE(J(i, j), e.jacobian(i, j).lo() - tj) << "jacobian " << i << "," << j;
              ASSERT_LE(J(i, j), e.jacobian(i, j).hi() + tj) << "jacobian " << i << "," << j;
            }
          }
        }
        // Tightness: a tiny box gives a tiny enclosure.
        if (scale == 1e-6) {
          EXPECT_LT(e.value.rad.maxCoeff(), 1e-3);
        }
      }
      ++checked;
    }
  }
  EXPECT_GT(checked, 100);
}

TEST(NetworkBounds, PointBoxEnclosesTheRoundedEvaluationTightly) {
  testing::RandomModelSpec spec;
  const Model model = testing::random_model(spec, 17);
  const Eigen::VectorXd v = Eigen::VectorXd::Constant(3, 0.25);
  const NetworkEnclosure e = enclose_network(model.f.net, v, v);
  Eigen::VectorXd y;
  Eigen::MatrixXd J;
  model.f.net.value_and_jacobian<double>(v, y, J);
  for (Eigen::Index i = 0; i < y.size(); ++i) {
    EXPECT_TRUE(e.value[i].contains(y[i]));
    EXPECT_LT(e.value.rad[i], 1e-12);
  }
}

}  // namespace
}  // namespace asnde
