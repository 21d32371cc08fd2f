#pragma once
// Sobol points in [0, 1)^d (Joe-Kuo direction numbers, Gray-code order, 32 bits),
// optionally scrambled by Matousek's linear matrix scramble plus a digital shift
// ("random linear scrambling", J. Matousek, J. Complexity 14 (1998) 527-556), the
// scramble scipy.stats.qmc.Sobol also uses. Point i is computed directly from i,
// so any subrange can be generated independently (threads, streaming).
#include <cstddef>
#include <cstdint>
#include <vector>

namespace asnde {

class Sobol {
 public:
  static constexpr int kBits = 32;
  /// Largest supported dimension.
  static int max_dim();

  /// Unscrambled when `scramble` is false (then `seed` is unused).
  Sobol(int dim, bool scramble, std::uint64_t seed);

  int dim() const { return dim_; }
  /// Point i (i < 2^32) into out[0..dim).
  void point(std::uint64_t i, double* out) const;
  /// Points first .. first + count - 1, row-major: the same values as point(),
  /// one xor per coordinate after the first.
  void points(std::uint64_t first, std::size_t count, double* out) const;

 private:
  int dim_;
  std::vector<std::uint32_t> v_;      // dim x kBits direction integers, row-major
  std::vector<std::uint32_t> shift_;  // dim
};

}  // namespace asnde
