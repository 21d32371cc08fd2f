// The verifier's state reader and validation (verify --resume), with a zero
// box budget: the state is read, checked and proven again, nothing more.
#include "models/checkpoint.hpp"
#include "tests/fuzz/fuzz_common.hpp"
#include "verify/branch_and_bound.hpp"


extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const asnde::Model& m = asnde::fuzz::test_model();
  const std::string path = asnde::fuzz::write_input(data, size, ".state.json");
  asnde::VerifyConfig cfg;
  cfg.max_boxes = 0;
  cfg.time_limit = 0;
  cfg.threads = 1;
  cfg.state_file = path + ".out";
  asnde::fuzz::expect_clean([&] { (void)asnde::resume_verify(m, path, cfg); });
  return 0;
}
