#pragma once
// The benchmarks' main: an error (a missing or malformed checkpoint, a bad data
// file) is printed with its fix and exits with status 2, like the CLI, instead
// of terminating the program. Each benchmark defines run_bench.
#include <cstdio>
#include "asnde/version.hpp"
#include <exception>

#include "models/allocator.hpp"

int run_bench(int argc, char** argv);

int main(int argc, char** argv) {
  asnde::tune_allocator();
  try {
    return run_bench(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", argv[0], e.what());
    return 2;
  }
}
