#pragma once
// The constants of the paper's Euclidean incremental ISS bound (Theorem 1, eq. (euclidean)):
//   ||x1(t) - x2(t)|| <= kappa e^{-lambda t} ||x1(0) - x2(0)||
//                        + gamma_u ||u1 - u2||_inf + gamma_w ||w1 - w2||_inf,
//   kappa = sqrt(m_hi / m_lo),  gamma_u = b_u / (lambda sqrt(m_lo)),  gamma_w = b_w / (lambda sqrt(m_lo)),
// with m_lo <= lambda(M) <= m_hi, b_u = sup ||M^{1/2} B||_2, b_w = sup ||M^{1/2} E||_2.
//
// From proven bounds (m_lo from below, m_hi, b_u, b_w from above) the constants
// are computed with directed rounding: IEEE-754 +, *, / and sqrt are correctly
// rounded, so stepping each result one ulp in the safe direction (nextafter)
// gives a bound of the real value. The gains are upper bounds of the true gains
// and therefore valid in the theorem wherever its hypothesis holds.
namespace asnde {

struct IssConstants {
  bool valid = false;  ///< false when lambda <= 0 or m_lo <= 0 (no finite gain follows)
  double lambda = 0, m_lo = 0, m_hi = 0, b_u = 0, b_w = 0;
  double kappa = 0, gamma_u = 0, gamma_w = 0;
};

/// Plain floating-point values, for sampled estimates (evidence).
IssConstants iss_constants_estimate(double lambda, double m_lo, double m_hi, double b_u, double b_w);

/// Upper bounds of kappa, gamma_u, gamma_w from proven m_lo_lower <= m_lo and
/// upper bounds of m_hi, b_u, b_w; lambda is exact (the model's rate).
IssConstants iss_constants_proven(double lambda, double m_lo_lower, double m_hi_upper, double b_u_upper,
                                  double b_w_upper);

}  // namespace asnde
