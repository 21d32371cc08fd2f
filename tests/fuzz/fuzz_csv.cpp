// The points CSV reader (sampling/csv.hpp), for n = 2, m = 1 (x1, x2, u1[, udot1]).
#include "sampling/csv.hpp"
#include "tests/fuzz/fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = asnde::fuzz::write_input(data, size, ".csv");
  asnde::fuzz::expect_clean([&] { (void)asnde::read_points_csv(path, 2, 1); });
  return 0;
}
