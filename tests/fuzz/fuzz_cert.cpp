// recheck's certificate reader (verify/recheck.hpp) against the small test
// checkpoint (tests/data/valid_small.json, through ASNDE_FUZZ_CHECKPOINT).
#include <cstdlib>

#include "models/checkpoint.hpp"
#include "tests/fuzz/fuzz_common.hpp"
#include "verify/recheck.hpp"


extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const asnde::Model& m = asnde::fuzz::test_model();
  const std::string path = asnde::fuzz::write_input(data, size, ".cert.json");
  asnde::RecheckOptions opt;
  opt.split_depth = 1;  // the reader is the target, not the proving effort
  asnde::fuzz::expect_clean([&] { (void)asnde::recheck_certificate(m, path, opt); });
  return 0;
}
