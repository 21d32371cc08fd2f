#include "verify/invariance.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>

#include "models/residual.hpp"
#include "sampling/sobol.hpp"
#include "verify/affine_bounds.hpp"
#include "verify/box_bounds.hpp"
#include "verify/residual_bounds.hpp"

namespace asnde {

namespace {

struct FaceBox {
  Eigen::VectorXd lo, hi;  // over z = (x, u, udot)
  double volume = 1;       // fraction of the face's (x, u) volume
};

// An upper bound of s f_axis over the box, the smaller of the interval and (where
// the model fits the forms) the affine bound; both are proven.
double outward_upper(const Model& model, const Eigen::VectorXd& lo, const Eigen::VectorXd& hi, int axis, double s) {
  const Interval fi = enclose_residual(model, lo, hi).f[axis];
  double up = s > 0 ? fi.hi() : -fi.lo();
  if (affine_supported(model)) {
    const Interval fa = affine_residual(model, lo, hi).f[axis].range();
    up = std::min(up, s > 0 ? fa.hi() : -fa.lo());
  }
  return std::isnan(up) ? std::numeric_limits<double>::infinity() : up;
}

// A proven lower bound of s f_axis at the single point z.
double outward_lower_at(const Model& model, const Eigen::VectorXd& z, int axis, double s) {
  const Interval fi = enclose_residual(model, z, z).f[axis];
  const double lo = s > 0 ? fi.lo() : -fi.hi();
  return std::isnan(lo) ? -std::numeric_limits<double>::infinity() : lo;
}

}  // namespace

InvarianceResult check_forward_invariance(const Model& model, const InvarianceConfig& config) {
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  InvarianceResult res;
  res.config = config;
  const int n = model.n, m = model.m;
  const Box dom = model.domain.joint();
  const ResidualEvaluator eval(model);
  bool all_inward = true, any_outward = false;
  res.sampled_inward = true;
  for (int axis = 0; axis < n; ++axis) {
    for (int side = 0; side < 2; ++side) {
      FaceCheck fc;
      fc.axis = axis;
      fc.upper = side == 1;
      const double s = fc.upper ? 1.0 : -1.0;
      const double bound = fc.upper ? dom.hi[axis] : dom.lo[axis];
      Eigen::VectorXd lo = dom.lo, hi = dom.hi;
      lo[axis] = hi[axis] = bound;
      lo.tail(m) = dom.lo.tail(m);
      hi.tail(m) = dom.lo.tail(m);
      // The free coordinates of the face: x without `axis`, then u.
      std::vector<int> free;
      for (int k = 0; k < n + m; ++k)
        if (k != axis) free.push_back(k);

      // Sampled.
      fc.sampled_max_outward = -std::numeric_limits<double>::infinity();
      {
        const int fd = static_cast<int>(free.size());
        Eigen::VectorXd z = lo, q(std::max(fd, 1));
        const Sobol sobol(std::max(fd, 1), true, config.seed + 7919u * static_cast<std::uint64_t>(2 * axis + side));
        const std::size_t count = fd == 0 ? 1 : config.samples_per_face;
        for (std::size_t i = 0; i < count; ++i) {
          sobol.point(i, q.data());
          for (int k = 0; k < fd; ++k) z[free[k]] = dom.lo[free[k]] + q[k] * (dom.hi[free[k]] - dom.lo[free[k]]);
          const PointDetail pd = eval.detail(z.head(n), z.segment(n, m), z.tail(m));
          double v = s * pd.f[axis];
          if (!std::isfinite(v)) v = std::numeric_limits<double>::infinity();
          if (v > fc.sampled_max_outward) {
            fc.sampled_max_outward = v;
            fc.sampled_argmax = z.head(n + m);
          }
        }
      }
      if (fc.sampled_max_outward > 0) res.sampled_inward = false;

      // Proven: branch and bound over the face, largest box first.
      std::deque<FaceBox> queue{{lo, hi, 1.0}};
      double undecided = 0, upper = -std::numeric_limits<double>::infinity();
      while (!queue.empty()) {
        if (fc.boxes >= config.max_boxes_per_face || (config.time_limit > 0 && elapsed() > config.time_limit)) break;
        FaceBox b = std::move(queue.front());
        queue.pop_front();
        ++fc.boxes;
        const double ub = outward_upper(model, b.lo, b.hi, axis, s);
        if (ub <= 0) {
          upper = std::max(upper, ub);
          continue;
        }
        const Eigen::VectorXd c = (0.5 * (b.lo + b.hi)).eval();
        const double lb = outward_lower_at(model, c, axis, s);
        if (lb > 0) {
          fc.outward_point = c.head(n + m);
          fc.outward_lower = lb;
          queue.push_front(std::move(b));
          break;
        }
        int split = -1;
        double best = 0;
        for (int k : free) {
          const double w = (b.hi[k] - b.lo[k]) / (dom.hi[k] - dom.lo[k]);
          if (w > best) best = w, split = k;
        }
        if (split < 0 || best < 1e-9) {
          undecided += b.volume;
          upper = std::max(upper, ub);
          continue;
        }
        const double mid = 0.5 * (b.lo[split] + b.hi[split]);
        FaceBox left = b, right = std::move(b);
        left.hi[split] = mid;
        right.lo[split] = mid;
        left.volume = right.volume = 0.5 * left.volume;
        queue.push_back(std::move(left));
        queue.push_back(std::move(right));
      }
      for (const FaceBox& b : queue) {
        undecided += b.volume;
        upper = std::max(upper, outward_upper(model, b.lo, b.hi, axis, s));
      }
      fc.undecided_fraction = undecided;
      fc.proven_max_outward_upper = upper;
      if (fc.outward_point.size()) {
        fc.verdict = "outward";
        any_outward = true;
        all_inward = false;
      } else if (undecided == 0 && upper <= 0) {
        fc.verdict = "inward";
      } else {
        all_inward = false;
      }
      res.faces.push_back(std::move(fc));
    }
  }
  res.verdict = any_outward ? "refuted" : all_inward ? "proven" : "undecided";
  res.wall_s = elapsed();
  return res;
}

}  // namespace asnde
