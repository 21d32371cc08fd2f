#pragma once
// libFuzzer targets of the readers (issue 21, part 15). Each writes the input
// to a file of its own process (the readers take paths, as the CLI does) and
// reads it as the CLI would. Bad input must end in asnde::InputError (exit 2)
// or CheckFailed; anything else — another exception, a crash, a sanitizer
// report, a hang — is a finding.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "models/checkpoint.hpp"
#include "models/error.hpp"

namespace asnde::fuzz {

inline std::string write_input(const std::uint8_t* data, std::size_t size, const char* suffix) {
  const std::string path = "/tmp/asnde-fuzz-" + std::to_string(::getpid()) + suffix;
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

/// Runs `read`; InputError and CheckFailed are the expected ends of bad input.
template <class F>
void expect_clean(F&& read) {
  try {
    read();
  } catch (const InputError&) {
  } catch (const CheckFailed&) {
  } catch (const std::bad_alloc&) {  // the CLI maps it to exit 2 as well
  }
}

/// The small test checkpoint the cert and state targets read against.
inline const Model& test_model() {
  static const Model m = load_checkpoint(ASNDE_FUZZ_CHECKPOINT);
  return m;
}

}  // namespace asnde::fuzz
