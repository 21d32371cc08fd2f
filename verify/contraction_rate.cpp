#include "verify/contraction_rate.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace asnde {

RateResult bracket_contraction_rate(const Model& model, const Region& region, double sampled_rate_min,
                                    const RateConfig& config, const double* known_certified) {
  const auto t0 = std::chrono::steady_clock::now();
  RateResult res;
  res.sampled_rate_min = sampled_rate_min;
  Model m = model;
  // lo: the largest rate proven; hi: the smallest rate not certified (a proof of
  // violation there, or only a failure to certify).
  double hi = sampled_rate_min;
  bool have_lo = false;
  double lo = 0;
  if (known_certified) {
    have_lo = true;
    lo = *known_certified;
  }
  const double step0 = std::max(config.rel_step * std::fabs(sampled_rate_min), config.abs_step);
  double step = step0;
  for (int k = 0; k < config.steps; ++k) {
    if (!std::isfinite(hi)) break;
    const double lambda = have_lo ? 0.5 * (lo + hi) : hi - step;
    if (have_lo && !(lambda > lo && lambda < hi)) break;
    m.lambda = lambda;
    const VerifyResult vr = verify(m, region, config.verify);
    RateStep st;
    st.lambda = lambda;
    st.certified_fraction = vr.certified_fraction;
    st.violated_fraction = vr.violated_fraction;
    st.undecided_fraction = vr.undecided_fraction;
    st.stop_reason = vr.stop_reason;
    st.wall_s = vr.wall_s;
    res.steps.push_back(st);
    if (vr.certified_fraction >= 1.0) {
      have_lo = true;
      lo = lambda;
      if (!res.have_proven_lower || lambda > res.proven_lower) res.proven_lower = lambda;
      res.have_proven_lower = true;
    } else {
      hi = lambda;
      step *= 2;
      if (vr.violated_fraction > 0 || vr.have_counterexample) {
        if (!res.have_proven_upper || lambda < res.proven_upper) res.proven_upper = lambda;
        res.have_proven_upper = true;
      }
    }
  }
  if (known_certified && !res.have_proven_lower) {
    res.have_proven_lower = true;
    res.proven_lower = *known_certified;
  }
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace asnde
