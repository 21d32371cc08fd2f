// The checkpoint reader (models/checkpoint.hpp) on arbitrary bytes.
#include "models/checkpoint.hpp"
#include "tests/fuzz/fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = asnde::fuzz::write_input(data, size, ".json");
  asnde::fuzz::expect_clean([&] { (void)asnde::load_checkpoint(path); });
  return 0;
}
