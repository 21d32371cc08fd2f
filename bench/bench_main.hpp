#pragma once
// The benchmarks' main: an error (a missing or malformed checkpoint, a bad data
// file) is printed with its fix and exits with status 2, like the CLI, instead
// of terminating the program. Each benchmark defines run_bench.
#include <cstdio>
#include <exception>

int run_bench(int argc, char** argv);

int main(int argc, char** argv) {
  try {
    return run_bench(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", argv[0], e.what());
    return 2;
  }
}
