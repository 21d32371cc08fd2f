#pragma once
// Process-wide allocator settings for the programs (asnde-audit, the benchmarks).
//
// The affine bounder builds and drops many short-lived arrays of a few hundred
// kilobytes per box (verify/long_affine.hpp). With glibc's defaults each free at
// the top of the heap is trimmed back to the kernel and each new allocation
// faults its pages in again: on the trained Duffing model (tube, 2000 boxes, one
// thread) that was 90000 page faults and about a fifth of the run's CPU time.
// tune_allocator keeps up to 64 MiB of freed memory at the heap's top and keeps
// allocations below 32 MiB on the heap (4200 page faults; the resident set
// grows by under 1 MiB). For n = 10 a box's udot vertices hold tens of MiB of
// quadratic-form layouts: with 8 MiB kept, the trained quadrotor's first 40
// tube boxes took 45.7 s, with 64 MiB 35.8 s (resident set 436 and 446 MiB). It
// changes speed only, never a result.
//
// A user's own MALLOC_TRIM_THRESHOLD_, MALLOC_TOP_PAD_ or MALLOC_MMAP_THRESHOLD_
// takes precedence. A no-op on C libraries other than glibc.
namespace asnde {

void tune_allocator();

}  // namespace asnde
