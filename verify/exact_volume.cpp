#include "verify/exact_volume.hpp"

#include <gmp.h>

#include <climits>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <algorithm>
#include <limits>

#include "models/error.hpp"

namespace asnde {

namespace {

// An owned mpz_t.
struct Z {
  mpz_t v;
  Z() { mpz_init(v); }
  ~Z() { mpz_clear(v); }
  Z(const Z&) = delete;
  Z& operator=(const Z&) = delete;
};

// x = mant * 2^exp with an odd integer mant (x != 0, finite).
void decompose(double x, std::int64_t& mant, int& exp) {
  int e = 0;
  const double f = std::frexp(x, &e);  // x = f 2^e, 0.5 <= |f| < 1
  mant = static_cast<std::int64_t>(std::ldexp(f, 53));  // exact: 53 bits
  exp = e - 53;
  while ((mant & 1) == 0) mant /= 2, ++exp;
}

// The lowest exponent among the coordinates of an axis (INT_MAX if all are 0).
void lower_exponent(double x, int& lowest) {
  if (x == 0) return;
  std::int64_t mant = 0;
  int exp = 0;
  decompose(x, mant, exp);
  if (exp < lowest) lowest = exp;
}

// out = x / 2^E, an integer since E <= the exponent of x's lowest bit.
void to_integer(double x, int E, mpz_t out) {
  if (x == 0) {
    mpz_set_ui(out, 0);
    return;
  }
  std::int64_t mant = 0;
  int exp = 0;
  decompose(x, mant, exp);
  mpz_set_si(out, static_cast<long>(mant));
  mpz_mul_2exp(out, out, static_cast<mp_bitcnt_t>(exp - E));
}

}  // namespace

VolumeTally tally_volumes(const std::vector<BoxRef>& reference, const std::vector<BoxRef>& boxes,
                          const std::vector<int>& cls, int classes, const std::vector<int>& axes) {
  if (cls.size() != boxes.size() || classes < 1) throw InternalError("tally_volumes: classes do not match the boxes");
  std::vector<int> E(axes.size(), INT_MAX);
  auto scan = [&](const BoxRef& b) {
    for (std::size_t a = 0; a < axes.size(); ++a) {
      const double lo = (*b.lo)[axes[a]], hi = (*b.hi)[axes[a]];
      if (!std::isfinite(lo) || !std::isfinite(hi)) throw InternalError("tally_volumes: a coordinate is not finite");
      lower_exponent(lo, E[a]);
      lower_exponent(hi, E[a]);
    }
  };
  for (const BoxRef& b : reference) scan(b);
  for (const BoxRef& b : boxes) scan(b);
  for (int& e : E)
    if (e == INT_MAX) e = 0;

  Z lo, hi, w, vol;
  auto volume = [&](const BoxRef& b) {  // into vol, in units of 2^(sum E)
    mpz_set_ui(vol.v, 1);
    for (std::size_t a = 0; a < axes.size(); ++a) {
      to_integer((*b.lo)[axes[a]], E[a], lo.v);
      to_integer((*b.hi)[axes[a]], E[a], hi.v);
      mpz_sub(w.v, hi.v, lo.v);
      if (mpz_sgn(w.v) < 0) mpz_set_ui(w.v, 0);
      mpz_mul(vol.v, vol.v, w.v);
    }
  };
  Z ref;
  for (const BoxRef& b : reference) {
    volume(b);
    mpz_add(ref.v, ref.v, vol.v);
  }
  std::vector<Z> sums(static_cast<std::size_t>(classes));
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    if (cls[i] < 0 || cls[i] >= classes) throw InternalError("tally_volumes: a class out of range");
    volume(boxes[i]);
    mpz_add(sums[static_cast<std::size_t>(cls[i])].v, sums[static_cast<std::size_t>(cls[i])].v, vol.v);
  }
  VolumeTally t;
  t.reference_empty = mpz_sgn(ref.v) == 0;
  Z total;
  mpq_t q;
  mpq_init(q);
  for (const Z& s : sums) {
    mpz_add(total.v, total.v, s.v);
    t.empty.push_back(mpz_sgn(s.v) == 0);
    if (t.reference_empty) {
      t.fraction.push_back(0);
      continue;
    }
    mpq_set_num(q, s.v);
    mpq_set_den(q, ref.v);
    mpq_canonicalize(q);
    t.fraction.push_back(mpq_get_d(q));
  }
  mpq_clear(q);
  t.total_vs_reference = mpz_cmp(total.v, ref.v) < 0 ? -1 : mpz_cmp(total.v, ref.v) > 0 ? 1 : 0;
  return t;
}

std::vector<std::pair<std::size_t, std::size_t>> overlapping_boxes(const std::vector<BoxRef>& boxes,
                                                                   const std::vector<int>& axes,
                                                                   const Eigen::VectorXd& domain_width,
                                                                   std::size_t limit, std::size_t* count) {
  std::vector<std::pair<std::size_t, std::size_t>> pairs;
  std::size_t found = 0;
  const std::size_t N = boxes.size();
  if (!axes.empty()) {
    int axis = axes.front();
    double best = std::numeric_limits<double>::infinity();
    for (int k : axes) {
      double w = 0;
      for (const BoxRef& b : boxes) w += (*b.hi)[k] - (*b.lo)[k];
      if (w / domain_width[k] < best) best = w / domain_width[k], axis = k;
    }
    std::vector<std::size_t> order(N);
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      const double la = (*boxes[a].lo)[axis], lb = (*boxes[b].lo)[axis];
      return la < lb || (la == lb && a < b);
    });
    for (std::size_t p = 0; p < N; ++p) {
      const BoxRef& bi = boxes[order[p]];
      for (std::size_t q = p + 1; q < N; ++q) {
        const BoxRef& bj = boxes[order[q]];
        if (!((*bj.lo)[axis] < (*bi.hi)[axis])) break;
        bool overlap = true;
        for (int k : axes) overlap = overlap && (*bi.lo)[k] < (*bj.hi)[k] && (*bj.lo)[k] < (*bi.hi)[k];
        if (overlap) {
          ++found;
          if (pairs.size() < limit) pairs.emplace_back(std::min(order[p], order[q]), std::max(order[p], order[q]));
        }
      }
    }
  }
  if (count) *count = found;
  return pairs;
}

}  // namespace asnde
