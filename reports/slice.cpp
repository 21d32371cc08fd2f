#include "reports/slice.hpp"

#include <algorithm>
#include <limits>
#include <tuple>

#include "models/error.hpp"
#include "models/residual.hpp"

namespace asnde {

// Joins rectangles of the same verdict that share a whole edge, until none do: the
// same union with far fewer rectangles (the verifier's leaves come from bisection,
// so neighbours' edges are the same floating-point numbers).
void merge_slice_rects(std::vector<SliceRect>& rects) {
  for (bool changed = true; changed;) {
    changed = false;
    for (int pass = 0; pass < 2; ++pass) {
      // pass 0: neighbours along a (same b-range); pass 1: along b (same a-range).
      auto key = [pass](const SliceRect& r) {
        return pass == 0 ? std::make_tuple(r.verdict, r.b_lo, r.b_hi, r.a_lo)
                         : std::make_tuple(r.verdict, r.a_lo, r.a_hi, r.b_lo);
      };
      std::sort(rects.begin(), rects.end(), [&](const auto& x, const auto& y) { return key(x) < key(y); });
      std::vector<SliceRect> out;
      for (const SliceRect& r : rects) {
        if (!out.empty()) {
          SliceRect& p = out.back();
          const bool joins = p.verdict == r.verdict &&
                             (pass == 0 ? p.b_lo == r.b_lo && p.b_hi == r.b_hi && p.a_hi == r.a_lo
                                        : p.a_lo == r.a_lo && p.a_hi == r.a_hi && p.b_hi == r.b_lo);
          if (joins) {
            (pass == 0 ? p.a_hi : p.b_hi) = pass == 0 ? r.a_hi : r.b_hi;
            changed = true;
            continue;
          }
        }
        out.push_back(r);
      }
      rects.swap(out);
    }
  }
}

std::string coordinate_name(const Model& model, int k) {
  const int n = model.n, m = model.m;
  if (k < n) return "x" + std::to_string(k + 1);
  if (k < n + m) return "u" + std::to_string(k - n + 1);
  return "udot" + std::to_string(k - n - m + 1);
}

int coordinate_index(const Model& model, const std::string& name) {
  for (int k = 0; k < model.n + 2 * model.m; ++k)
    if (coordinate_name(model, k) == name) return k;
  return -1;
}

void check_slice_config(const Model& model, const SliceConfig& c, const std::string& flag) {
  const int d = model.n + 2 * model.m;
  if (c.axis_a < 0 || c.axis_a >= d || c.axis_b < 0 || c.axis_b >= d || c.axis_a == c.axis_b)
    throw InputError(flag, "", "expected two different coordinates among x1..x" + std::to_string(model.n) +
                                   (model.m ? ", u1.., udot1.." : ""),
                     "name two coordinates, e.g. --slice x1,x2");
  if (c.resolution < 2 || c.resolution > 1024)
    throw InputError(flag, "", "expected a resolution in [2, 1024], found " + std::to_string(c.resolution));
  if (c.fixed.size() && c.fixed.size() != d) throw InternalError("slice: fixed point of the wrong size");
}

Slice compute_slice(const Model& model, const SliceConfig& config, const VerifyResult* verify, bool drop_dMdu_udot) {
  check_slice_config(model, config, "--slice");
  const Box dom = model.domain.joint();
  const int d = static_cast<int>(dom.size());
  Slice s;
  s.config = config;
  s.name_a = coordinate_name(model, config.axis_a);
  s.name_b = coordinate_name(model, config.axis_b);
  s.fixed = config.fixed.size() ? config.fixed : dom.center();
  const int A = config.axis_a, B = config.axis_b, K = config.resolution;
  s.a_lo = dom.lo[A], s.a_hi = dom.hi[A], s.b_lo = dom.lo[B], s.b_hi = dom.hi[B];
  EvalOptions opt;
  opt.drop_dMdu_udot = drop_dMdu_udot;
  const ResidualEvaluator eval(model, opt);
  std::vector<double> z(static_cast<std::size_t>(K) * K * d);
  for (int i = 0; i < K; ++i)
    for (int j = 0; j < K; ++j) {
      double* p = z.data() + (static_cast<std::size_t>(i) * K + j) * d;
      for (int k = 0; k < d; ++k) p[k] = s.fixed[k];
      p[A] = s.a_lo + (i + 0.5) * (s.a_hi - s.a_lo) / K;
      p[B] = s.b_lo + (j + 0.5) * (s.b_hi - s.b_lo) / K;
    }
  std::vector<PointSummary> out(static_cast<std::size_t>(K) * K);
  eval.summarize_block(z.data(), out.size(), out.data());
  s.r.resize(K, K);
  for (int i = 0; i < K; ++i)
    for (int j = 0; j < K; ++j) {
      const double r = out[static_cast<std::size_t>(i) * K + j].r;
      s.r(i, j) = std::isfinite(r) ? r : std::numeric_limits<double>::infinity();
    }
  if (verify) {
    for (const LeafBox& b : verify->leaves) {
      if (b.verdict == Verdict::kUndecided) continue;
      bool meets = true;
      for (int k = 0; k < d && meets; ++k)
        // Half-open, so that a slice on a face two leaves share meets one of them only.
        if (k != A && k != B)
          meets = b.lo[k] <= s.fixed[k] && (s.fixed[k] < b.hi[k] || (b.hi[k] == dom.hi[k] && s.fixed[k] == b.hi[k]));
      if (meets) s.rects.push_back({b.lo[A], b.hi[A], b.lo[B], b.hi[B], b.verdict});
    }
    merge_slice_rects(s.rects);
  }
  return s;
}

}  // namespace asnde
