#include "sampling/sobol.hpp"

#include "models/error.hpp"
#include "sampling/rng.hpp"

namespace asnde {
namespace {

struct SobolInit {
  std::uint32_t poly;
  std::uint32_t m[18];
};
#include "sampling/sobol_directions.inc"

int degree(std::uint32_t poly) {
  int s = -1;
  while (poly) {
    poly >>= 1;
    ++s;
  }
  return s;
}

}  // namespace

int Sobol::max_dim() { return kSobolMaxDim; }

Sobol::Sobol(int dim, bool scramble, std::uint64_t seed)
    : dim_(dim), v_(static_cast<std::size_t>(dim) * kBits), shift_(static_cast<std::size_t>(dim), 0) {
  if (dim < 1 || dim > kSobolMaxDim)
    throw InternalError("Sobol dimension " + std::to_string(dim) + " outside [1, " + std::to_string(kSobolMaxDim) +
                        "]");
  for (int j = 0; j < dim; ++j) {
    std::uint32_t* v = &v_[static_cast<std::size_t>(j) * kBits];
    if (j == 0) {
      for (int k = 0; k < kBits; ++k) v[k] = 1u << (kBits - 1 - k);
      continue;
    }
    const std::uint32_t poly = kSobolInit[j].poly;
    const int s = degree(poly);
    std::uint64_t m[kBits];
    for (int k = 0; k < s; ++k) m[k] = kSobolInit[j].m[k];
    // m_k = 2^s m_{k-s} xor m_{k-s} xor sum_{i=1}^{s-1} 2^i a_i m_{k-i}, a_i the inner
    // coefficients of the polynomial (Bratley and Fox 1988, Joe and Kuo 2003).
    for (int k = s; k < kBits; ++k) {
      std::uint64_t mk = (m[k - s] << s) ^ m[k - s];
      for (int i = 1; i < s; ++i)
        if ((poly >> (s - i)) & 1u) mk ^= m[k - i] << i;
      m[k] = mk;
    }
    for (int k = 0; k < kBits; ++k) v[k] = static_cast<std::uint32_t>(m[k] << (kBits - 1 - k));
  }
  if (!scramble) return;
  // Linear matrix scramble: x -> L x with L random lower triangular (unit diagonal)
  // over GF(2), bits ordered from the most significant; applied to the direction
  // integers, since x is their xor. Then a random digital shift.
  for (int j = 0; j < dim; ++j) {
    CounterRng rng(seed, 0x5eed50b01ULL, static_cast<std::uint64_t>(j));
    std::uint32_t rows[kBits];
    for (int r = 0; r < kBits; ++r) {
      // Row r has its diagonal bit (position r from the top) set and random bits above it.
      const std::uint32_t diag = 1u << (kBits - 1 - r);
      const std::uint32_t above = r == 0 ? 0u : static_cast<std::uint32_t>(rng.next() >> 32) & ~((diag << 1) - 1u);
      rows[r] = diag | above;
    }
    std::uint32_t* v = &v_[static_cast<std::size_t>(j) * kBits];
    for (int k = 0; k < kBits; ++k) {
      std::uint32_t out = 0;
      for (int r = 0; r < kBits; ++r)
        if (__builtin_parity(rows[r] & v[k])) out |= 1u << (kBits - 1 - r);
      v[k] = out;
    }
    shift_[static_cast<std::size_t>(j)] = static_cast<std::uint32_t>(rng.next() >> 32);
  }
}

void Sobol::points(std::uint64_t first, std::size_t count, double* out) const {
  if (count == 0) return;
  std::uint32_t x[kSobolMaxDim];
  const std::uint64_t gray = first ^ (first >> 1);
  for (int j = 0; j < dim_; ++j) {
    const std::uint32_t* v = &v_[static_cast<std::size_t>(j) * kBits];
    x[j] = shift_[static_cast<std::size_t>(j)];
    for (int k = 0; k < kBits; ++k)
      if ((gray >> k) & 1u) x[j] ^= v[k];
  }
  for (std::size_t p = 0;; ++p) {
    for (int j = 0; j < dim_; ++j) out[p * static_cast<std::size_t>(dim_) + static_cast<std::size_t>(j)] =
        static_cast<double>(x[j]) * 0x1.0p-32;
    if (p + 1 == count) break;
    // Gray codes of i - 1 and i differ in bit ctz(i): one xor per coordinate.
    const int bit = __builtin_ctzll(first + p + 1);
    for (int j = 0; j < dim_; ++j) x[j] ^= v_[static_cast<std::size_t>(j) * kBits + static_cast<std::size_t>(bit)];
  }
}

void Sobol::point(std::uint64_t i, double* out) const {
  const std::uint64_t gray = i ^ (i >> 1);
  for (int j = 0; j < dim_; ++j) {
    const std::uint32_t* v = &v_[static_cast<std::size_t>(j) * kBits];
    std::uint32_t x = shift_[static_cast<std::size_t>(j)];
    for (int k = 0; k < kBits; ++k)
      if ((gray >> k) & 1u) x ^= v[k];
    out[j] = static_cast<double>(x) * 0x1.0p-32;
  }
}

}  // namespace asnde
