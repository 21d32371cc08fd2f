// Exact volume sums and the region index (verify/exact_volume.hpp, region.hpp):
// the coverage checks of recheck and resume rest on them.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>

#include "models/error.hpp"
#include "verify/exact_volume.hpp"
#include "verify/region.hpp"
#include "tests/random_model.hpp"

namespace asnde {
namespace {

std::vector<BoxRef> refs(const std::vector<Box>& boxes) {
  std::vector<BoxRef> r;
  for (const Box& b : boxes) r.push_back({&b.lo, &b.hi});
  return r;
}

// Random bisections of a box at rounded midpoints (as the verifier makes them):
// the leaves cover it exactly; dropping any one, however small, leaves a gap a
// floating-point sum could not see.
TEST(ExactVolume, BisectionLeavesCoverExactlyAndAGapIsSeen) {
  std::mt19937_64 rng(7);
  Box root{Eigen::Vector3d(-2.0, -0.3, 0.1), Eigen::Vector3d(2.0, 1.7, 0.1 + 1e-3)};
  std::vector<Box> leaves{root};
  for (int step = 0; step < 3000; ++step) {
    std::uniform_int_distribution<std::size_t> pick(0, leaves.size() - 1);
    const std::size_t i = step < 40 ? leaves.size() - 1 : pick(rng);  // a deep chain first: tiny leaves
    const int axis = static_cast<int>(rng() % 3);
    Box a = leaves[i], b = leaves[i];
    const double mid = 0.5 * (a.lo[axis] + a.hi[axis]);
    a.hi[axis] = mid;
    b.lo[axis] = mid;
    leaves[i] = a;
    leaves.push_back(b);
  }
  const std::vector<int> axes{0, 1, 2};
  const VolumeTally all = tally_volumes({{&root.lo, &root.hi}}, refs(leaves), std::vector<int>(leaves.size(), 0), 1, axes);
  EXPECT_EQ(all.total_vs_reference, 0);
  EXPECT_EQ(all.fraction[0], 1.0);
  // The smallest leaf: its volume is far below the rounding error of a double sum.
  std::size_t smallest = 0;
  double vmin = INFINITY;
  for (std::size_t i = 0; i < leaves.size(); ++i) {
    const double v = (leaves[i].hi - leaves[i].lo).prod();
    if (v < vmin) vmin = v, smallest = i;
  }
  EXPECT_LT(vmin / (root.hi - root.lo).prod(), 1e-12);
  std::vector<Box> gap = leaves;
  gap.erase(gap.begin() + static_cast<long>(smallest));
  const VolumeTally t = tally_volumes({{&root.lo, &root.hi}}, refs(gap), std::vector<int>(gap.size(), 0), 1, axes);
  EXPECT_EQ(t.total_vs_reference, -1);
  // Duplicating it instead overshoots.
  std::vector<Box> twice = leaves;
  twice.push_back(leaves[smallest]);
  EXPECT_EQ(tally_volumes({{&root.lo, &root.hi}}, refs(twice), std::vector<int>(twice.size(), 0), 1, axes).total_vs_reference, 1);
  // Classes: the fractions of two halves are 1/2 each, exactly.
  Box l = root, r = root;
  l.hi[0] = r.lo[0] = 0.0;
  const VolumeTally h = tally_volumes({{&root.lo, &root.hi}}, refs({l, r}), {0, 1}, 2, axes);
  EXPECT_EQ(h.fraction[0], 0.5);
  EXPECT_EQ(h.fraction[1], 0.5);
  EXPECT_FALSE(h.empty[0]);
}

// A degenerate axis (the domain's width 0 there) does not count.
TEST(ExactVolume, DegenerateAxesDoNotCount) {
  Box root{Eigen::Vector2d(0, 3), Eigen::Vector2d(1, 3)};
  Box a{Eigen::Vector2d(0, 3), Eigen::Vector2d(0.25, 3)}, b{Eigen::Vector2d(0.25, 3), Eigen::Vector2d(1, 3)};
  const VolumeTally t = tally_volumes({{&root.lo, &root.hi}}, refs({a, b}), {0, 0}, 1, {0});
  EXPECT_EQ(t.total_vs_reference, 0);
  EXPECT_FALSE(t.reference_empty);
}

TEST(ExactVolume, OverlapsAreFound) {
  Box a{Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 1)}, b{Eigen::Vector2d(0.5, 0.5), Eigen::Vector2d(2, 2)},
      c{Eigen::Vector2d(1, 0), Eigen::Vector2d(2, 0.5)};  // c touches a's face only
  std::size_t count = 0;
  const auto pairs = overlapping_boxes(refs({a, b, c}), {0, 1}, Eigen::Vector2d(2, 2), 10, &count);
  ASSERT_EQ(count, 1u);
  EXPECT_EQ(pairs[0], std::make_pair(std::size_t{0}, std::size_t{1}));
}

// The tube's dilation along each axis in turn is the box dilation: against the
// direct (2D + 1)^d enumeration on small grids.
TEST(TubeRegion, DilationMatchesTheDirectEnumeration) {
  const Model model = testing::random_model(testing::RandomModelSpec{}, 3);
  std::mt19937_64 rng(3);
  const Box dom = model.domain.joint();
  for (int K : {1, 3, 7}) {
    for (int D : {0, 1, 2, 9}) {
      PointTable data;
      data.z.resize(6, model.n + model.m);
      std::uniform_real_distribution<double> u(0, 1);
      for (Eigen::Index r = 0; r < data.z.rows(); ++r)
        for (int k = 0; k < model.n + model.m; ++k) data.z(r, k) = dom.lo[k] + u(rng) * (dom.hi[k] - dom.lo[k]);
      const Region reg = tube_region(model, data, K, D);
      // direct: the marked cells' indices, then every cell within D of one
      const int d = model.n + model.m;
      std::set<std::vector<long>> marked, expect;
      for (Eigen::Index r = 0; r < data.z.rows(); ++r) {
        std::vector<long> c(static_cast<std::size_t>(d));
        for (int k = 0; k < d; ++k) {
          const double w = dom.hi[k] - dom.lo[k];
          c[static_cast<std::size_t>(k)] = std::min<long>(K - 1, static_cast<long>(std::floor((data.z(r, k) - dom.lo[k]) / w * K)));
        }
        marked.insert(c);
      }
      for (long id = 0; id < static_cast<long>(std::pow(K, d)); ++id) {
        std::vector<long> c(static_cast<std::size_t>(d));
        long rest = id;
        for (int k = 0; k < d; ++k) c[static_cast<std::size_t>(k)] = rest % K, rest /= K;
        for (const auto& m : marked) {
          bool near = true;
          for (int k = 0; k < d; ++k) near = near && std::labs(m[static_cast<std::size_t>(k)] - c[static_cast<std::size_t>(k)]) <= D;
          if (near) {
            expect.insert(c);
            break;
          }
        }
      }
      EXPECT_EQ(reg.cells.size(), expect.size()) << "K " << K << " D " << D;
      // every cell found by the index, and each holds only itself
      const RegionIndex index(reg);
      for (std::size_t i = 0; i < reg.cells.size(); ++i)
        EXPECT_EQ(index.cell_holding(reg.cells[i].lo, reg.cells[i].hi), static_cast<long>(i));
    }
  }
}

TEST(TubeRegion, SparseDilationInEightDimensionsMatchesTheDirectEnumeration) {
  testing::RandomModelSpec spec;
  spec.n = 6;
  spec.m = 2;
  const Model model = testing::random_model(spec, 4);
  const Box dom = model.domain.joint();
  const int d = model.n + model.m, K = 5;
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(0, 1);
  for (int D : {0, 1, 2}) {
    PointTable data;
    data.z.resize(3, model.n + 2 * model.m);
    for (Eigen::Index r = 0; r < data.z.rows(); ++r)
      for (Eigen::Index k = 0; k < data.z.cols(); ++k)
        data.z(r, k) = k < d ? dom.lo[k] + u(rng) * (dom.hi[k] - dom.lo[k]) : 0.0;
    const Region reg = tube_region(model, data, K, D);
    std::vector<std::vector<long>> marked;
    for (Eigen::Index r = 0; r < data.z.rows(); ++r) {
      std::vector<long> c(static_cast<std::size_t>(d));
      for (int k = 0; k < d; ++k)
        c[static_cast<std::size_t>(k)] = std::min<long>(
            K - 1, static_cast<long>(std::floor((data.z(r, k) - dom.lo[k]) / (dom.hi[k] - dom.lo[k]) * K)));
      marked.push_back(c);
    }
    std::size_t expect = 0;
    std::vector<long> c(static_cast<std::size_t>(d));
    for (long id = 0; id < static_cast<long>(std::pow(K, d)); ++id) {
      long rest = id;
      for (int k = 0; k < d; ++k) c[static_cast<std::size_t>(k)] = rest % K, rest /= K;
      for (const auto& mk : marked) {
        bool near = true;
        for (int k = 0; k < d && near; ++k) near = std::labs(mk[static_cast<std::size_t>(k)] - c[static_cast<std::size_t>(k)]) <= D;
        if (near) {
          ++expect;
          break;
        }
      }
    }
    EXPECT_EQ(reg.cells.size(), expect) << "D " << D;
    EXPECT_DOUBLE_EQ(reg.volume_fraction_of_domain, static_cast<double>(expect) / std::pow(K, d));
  }
}

TEST(TubeRegion, ThirteenDimensionalTubeIsBuiltWithoutTheGridAndCapped) {
  // A 10-state, 3-input model's (x, u) space at 16 cells per axis: 16^13 = 4.5e15
  // cells, never enumerated. A straight line of points visits a few hundred.
  testing::RandomModelSpec spec;
  spec.n = 10;
  spec.m = 3;
  spec.hidden = 4;
  const Model model = testing::random_model(spec, 5);
  const Box dom = model.domain.joint();
  PointTable data;
  data.z.resize(400, model.n + 2 * model.m);
  for (Eigen::Index r = 0; r < data.z.rows(); ++r)
    for (Eigen::Index k = 0; k < data.z.cols(); ++k) {
      const double t = (static_cast<double>(r) + 0.5) / 400.0;
      data.z(r, k) = k < 13 ? dom.lo[k] + (k % 2 ? t : 1 - t) * (dom.hi[k] - dom.lo[k]) : 0.0;
    }
  const Region plain = tube_region(model, data, 16, 0);
  EXPECT_GE(plain.cells.size(), 16u);
  EXPECT_LE(plain.cells.size(), 400u);
  // Dilated by one cell, each visited cell grows to up to 3^13 = 1.6 million: over
  // the cap of 4 million cells, an input error that names the fix.
  try {
    tube_region(model, data, 16, 1);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--dilate"), std::string::npos) << e.what();
  }
  // On a coarse grid the dilation fits: 2 cells per axis, all 2^13 of them.
  const Region coarse = tube_region(model, data, 2, 1);
  EXPECT_EQ(coarse.cells.size(), 8192u);
}

}  // namespace
}  // namespace asnde
