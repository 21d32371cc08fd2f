#include "models/allocator.hpp"

#include <cstdlib>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace asnde {

void tune_allocator() {
#if defined(__GLIBC__)
  // Setting any of these also turns off glibc's dynamic mmap threshold, so all
  // three are set together, to the values measured in allocator.hpp.
  constexpr int kMiB = 1 << 20;
  if (std::getenv("MALLOC_TRIM_THRESHOLD_") == nullptr) mallopt(M_TRIM_THRESHOLD, 64 * kMiB);
  if (std::getenv("MALLOC_TOP_PAD_") == nullptr) mallopt(M_TOP_PAD, 8 * kMiB);
  if (std::getenv("MALLOC_MMAP_THRESHOLD_") == nullptr) mallopt(M_MMAP_THRESHOLD, 32 * kMiB);
#endif
}

}  // namespace asnde
