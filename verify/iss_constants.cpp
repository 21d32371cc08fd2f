#include "verify/iss_constants.hpp"

#include "verify/rounding.hpp"

#include <cmath>
#include <limits>

namespace asnde {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
double up(double v) { return next_up(v); }
double down(double v) { return next_down(v); }
}  // namespace

IssConstants iss_constants_estimate(double lambda, double m_lo, double m_hi, double b_u, double b_w) {
  IssConstants c;
  c.lambda = lambda, c.m_lo = m_lo, c.m_hi = m_hi, c.b_u = b_u, c.b_w = b_w;
  c.valid = lambda > 0 && m_lo > 0 && std::isfinite(m_hi) && std::isfinite(b_u) && std::isfinite(b_w);
  if (!c.valid) return c;
  c.kappa = std::sqrt(m_hi / m_lo);
  c.gamma_u = b_u / (lambda * std::sqrt(m_lo));
  c.gamma_w = b_w / (lambda * std::sqrt(m_lo));
  return c;
}

IssConstants iss_constants_proven(double lambda, double m_lo_lower, double m_hi_upper, double b_u_upper,
                                  double b_w_upper) {
  IssConstants c;
  c.lambda = lambda, c.m_lo = m_lo_lower, c.m_hi = m_hi_upper, c.b_u = b_u_upper, c.b_w = b_w_upper;
  c.valid = lambda > 0 && m_lo_lower > 0 && std::isfinite(m_hi_upper) && std::isfinite(b_u_upper) &&
            std::isfinite(b_w_upper) && b_u_upper >= 0 && b_w_upper >= 0;
  if (!c.valid) return c;
  c.kappa = up(std::sqrt(up(m_hi_upper / m_lo_lower)));
  const double denom = down(lambda * down(std::sqrt(m_lo_lower)));  // <= lambda sqrt(m_lo)
  if (!(denom > 0)) {
    c.valid = false;
    return c;
  }
  c.gamma_u = up(b_u_upper / denom);
  c.gamma_w = up(b_w_upper / denom);
  return c;
}

}  // namespace asnde
