#include "sampling/point_set.hpp"

#include <cmath>
#include <sstream>

#include "models/error.hpp"
#include "sampling/rng.hpp"

namespace asnde {
namespace {

// Region streams keep the random numbers of different regions independent.
constexpr std::uint64_t kShellStream = 2;
constexpr std::uint64_t kHullStream = 3;

}  // namespace

// ---------------------------------------------------------------------------
GridPoints::GridPoints(Box box, long per_axis, const std::string& flag) : box_(std::move(box)), k_(per_axis) {
  if (per_axis < 1) throw InputError(flag, "", "expected at least 1 point per axis, found " + std::to_string(per_axis));
  double total = 1;
  for (Eigen::Index i = 0; i < box_.size(); ++i) total *= static_cast<double>(per_axis);
  if (total > 0x1.0p40)
    throw InputError(flag, "", std::to_string(per_axis) + " points per axis over " + std::to_string(box_.size()) +
                                   " axes is " + std::to_string(total) + " points, more than 2^40",
                     "use fewer points per axis, or --sobol N for a quasi-random set of any size");
  size_ = static_cast<std::size_t>(total);
}

void GridPoints::fill(std::size_t first, std::size_t count, double* out) const {
  const Eigen::Index d = box_.size();
  for (std::size_t p = 0; p < count; ++p) {
    std::size_t idx = first + p;
    // The last axis varies fastest.
    for (Eigen::Index a = d - 1; a >= 0; --a) {
      const long j = static_cast<long>(idx % static_cast<std::size_t>(k_));
      idx /= static_cast<std::size_t>(k_);
      const double t = k_ == 1 ? 0.5 : static_cast<double>(j) / static_cast<double>(k_ - 1);
      // Endpoints exactly: lo at j = 0, hi at j = k - 1.
      out[p * d + a] = j == k_ - 1 && k_ > 1 ? box_.hi[a] : box_.lo[a] + t * (box_.hi[a] - box_.lo[a]);
    }
  }
}

std::string GridPoints::describe() const {
  return "grid(" + std::to_string(k_) + " per axis, " + std::to_string(size_) + " points)";
}

// ---------------------------------------------------------------------------
SobolPoints::SobolPoints(Box box, std::size_t count, bool scramble, std::uint64_t seed)
    : box_(std::move(box)),
      count_(count),
      sobol_(static_cast<int>(box_.size()), scramble, seed),
      scramble_(scramble),
      seed_(seed) {
  if (count > (std::size_t(1) << 32))
    throw InputError("--sobol", "", "at most 2^32 Sobol points, found " + std::to_string(count));
}

void SobolPoints::fill(std::size_t first, std::size_t count, double* out) const {
  const Eigen::Index d = box_.size();
  sobol_.points(first, count, out);
  for (std::size_t p = 0; p < count; ++p) {
    double* z = out + p * d;
    for (Eigen::Index a = 0; a < d; ++a) z[a] = box_.lo[a] + z[a] * (box_.hi[a] - box_.lo[a]);
  }
}

std::string SobolPoints::describe() const {
  return std::string(scramble_ ? "scrambled " : "") + "sobol(" + std::to_string(count_) + " points" +
         (scramble_ ? ", seed " + std::to_string(seed_) : std::string()) + ")";
}

// ---------------------------------------------------------------------------
UniformPoints::UniformPoints(Box box, std::size_t count, std::uint64_t seed, std::uint64_t stream)
    : box_(std::move(box)), count_(count), seed_(seed), stream_(stream) {}

void UniformPoints::fill(std::size_t first, std::size_t count, double* out) const {
  const Eigen::Index d = box_.size();
  for (std::size_t p = 0; p < count; ++p) {
    CounterRng rng(seed_, stream_, first + p);
    for (Eigen::Index a = 0; a < d; ++a) out[p * d + a] = box_.lo[a] + rng.uniform() * (box_.hi[a] - box_.lo[a]);
  }
}

std::string UniformPoints::describe() const {
  return "uniform(" + std::to_string(count_) + " points, seed " + std::to_string(seed_) + ")";
}

// ---------------------------------------------------------------------------
ShellPoints::ShellPoints(Box box, std::size_t count, double delta, std::uint64_t seed)
    : box_(std::move(box)), count_(count), delta_(delta), seed_(seed) {
  if (!(delta >= 1e-4 && delta <= 1))
    throw InputError("--shell", "", "expected a shell thickness delta in [1e-4, 1], found " + std::to_string(delta),
                     "delta is a fraction of each side of the domain box, e.g. 0.05");
  if (!((box_.hi - box_.lo).array() > 0).any())
    throw InputError("--shell", "", "the domain box has no axis of positive width, so it has no exterior shell");
}

double ShellPoints::normalized_distance(const Box& box, const double* z) {
  double d = 0;
  for (Eigen::Index a = 0; a < box.size(); ++a) {
    const double w = box.hi[a] - box.lo[a];
    if (!(w > 0)) continue;
    const double out = z[a] < box.lo[a] ? box.lo[a] - z[a] : (z[a] > box.hi[a] ? z[a] - box.hi[a] : 0.0);
    d = std::max(d, out / w);
  }
  return d;
}

void ShellPoints::fill(std::size_t first, std::size_t count, double* out) const {
  const Eigen::Index d = box_.size();
  for (std::size_t p = 0; p < count; ++p) {
    CounterRng rng(seed_, kShellStream, first + p);
    double* z = out + p * d;
    // Rejection from the grown box; acceptance 1 - (1 + 2 delta)^-d' >= 2 delta / (1 + 2 delta).
    for (;;) {
      bool outside = false;
      for (Eigen::Index a = 0; a < d; ++a) {
        const double w = box_.hi[a] - box_.lo[a];
        if (!(w > 0)) {
          z[a] = box_.lo[a];
          continue;
        }
        const double t = -delta_ + rng.uniform() * (1 + 2 * delta_);
        outside = outside || t < 0 || t > 1;
        z[a] = box_.lo[a] + t * w;
      }
      if (outside && normalized_distance(box_, z) > 0) break;
    }
  }
}

std::string ShellPoints::describe() const {
  std::ostringstream s;
  s << "shell(" << count_ << " points, delta " << delta_ << ", seed " << seed_ << ")";
  return s.str();
}

// ---------------------------------------------------------------------------
HullPoints::HullPoints(Eigen::MatrixXd observed, bool has_udot, Box udot_box, std::size_t count, std::uint64_t seed,
                       std::string source)
    : observed_(std::move(observed)),
      has_udot_(has_udot),
      udot_box_(std::move(udot_box)),
      count_(count),
      seed_(seed),
      source_(std::move(source)) {
  if (observed_.rows() == 0) throw InputError(source_, "", "the data file has no rows", "give the observed points");
}

void HullPoints::fill(std::size_t first, std::size_t count, double* out) const {
  const Eigen::Index c = observed_.cols();
  const Eigen::Index d = dim();
  const Eigen::Index vertices = c + 1;
  const auto rows = static_cast<std::uint64_t>(observed_.rows());
  for (std::size_t p = 0; p < count; ++p) {
    CounterRng rng(seed_, kHullStream, first + p);
    double* z = out + p * d;
    for (Eigen::Index a = 0; a < c; ++a) z[a] = 0;
    double total = 0;
    for (Eigen::Index v = 0; v < vertices; ++v) {
      const auto row = static_cast<Eigen::Index>(rng.below(rows));
      const double w = -std::log(rng.uniform_open0());
      total += w;
      for (Eigen::Index a = 0; a < c; ++a) z[a] += w * observed_(row, a);
    }
    for (Eigen::Index a = 0; a < c; ++a) z[a] /= total;
    for (Eigen::Index a = 0; a < d - c; ++a)
      z[c + a] = udot_box_.lo[a] + rng.uniform() * (udot_box_.hi[a] - udot_box_.lo[a]);
  }
}

std::string HullPoints::describe() const {
  return "hull(" + std::to_string(count_) + " points from " + std::to_string(observed_.rows()) + " observations in " +
         source_ + ", seed " + std::to_string(seed_) + ")";
}

}  // namespace asnde
