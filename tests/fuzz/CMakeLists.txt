# libFuzzer targets (clang with -DASNDE_FUZZ=ON; tests/fuzz/run.sh runs them).
set(asnde_fuzz_targets checkpoint csv audit cert state)
if(ASNDE_WITH_ONNX)
  list(APPEND asnde_fuzz_targets onnx)
endif()
foreach(target ${asnde_fuzz_targets})
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_include_directories(fuzz_${target} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(fuzz_${target} PRIVATE
                             ASNDE_FUZZ_CHECKPOINT="${PROJECT_SOURCE_DIR}/tests/data/valid_small.json")
  target_compile_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(fuzz_${target} PRIVATE asnde asnde_flags)
endforeach()
