cmake_minimum_required(VERSION 3.20)
project(asnde-audit VERSION 0.1.0 LANGUAGES CXX)
include(GNUInstallDirs)

# ---------------------------------------------------------------------------
# Options
# ---------------------------------------------------------------------------
option(ASNDE_PORTABLE "Build for a generic x86-64 instead of the host's instruction set" OFF)
option(ASNDE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ASNDE_BUILD_TESTS "Build the tests" ON)
option(ASNDE_FUZZ "Build the libFuzzer targets of the readers (clang; tests/fuzz)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# ---------------------------------------------------------------------------
# Dependencies (all from Debian's packages; scripts/setup-debian.sh installs them)
# ---------------------------------------------------------------------------
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
pkg_check_modules(NLOPT REQUIRED IMPORTED_TARGET nlopt)
pkg_check_modules(SLEEF REQUIRED IMPORTED_TARGET sleef)
# GMP: exact integer sums of box volumes (recheck and resume prove that leaves
# cover their region with no gap; verify/exact_volume.hpp).
pkg_check_modules(GMP REQUIRED IMPORTED_TARGET gmp)
# cairo: the report's figures as PNG and PDF beside SVG and PGFPlots
# (reports/canvas_cairo.cpp). Optional: on when pkg-config finds it.
pkg_check_modules(CAIRO QUIET IMPORTED_TARGET cairo)
option(ASNDE_WITH_CAIRO "write the report's figures as PNG and PDF too (cairo)" ${CAIRO_FOUND})
if(ASNDE_WITH_CAIRO AND NOT CAIRO_FOUND)
  message(FATAL_ERROR "ASNDE_WITH_CAIRO is on but cairo was not found: apt-get install libcairo2-dev")
endif()
# ONNX (Debian's libonnx-dev, on protobuf): networks given as ONNX graphs
# (asnde-checkpoint/1.1 "onnx"; models/onnx_graph.hpp). Optional: on when CMake
# finds it; without it such checkpoints are refused with exit 2.
find_package(ONNX QUIET)
find_package(Protobuf QUIET)
if(ONNX_FOUND AND Protobuf_FOUND)
  set(asnde_onnx_default ON)
else()
  set(asnde_onnx_default OFF)
endif()
option(ASNDE_WITH_ONNX "read networks given as ONNX graphs (libonnx-dev, libprotobuf-dev)" ${asnde_onnx_default})
if(ASNDE_WITH_ONNX AND NOT asnde_onnx_default)
  message(FATAL_ERROR "ASNDE_WITH_ONNX is on but ONNX or protobuf was not found: apt-get install libonnx-dev libprotobuf-dev")
endif()
# MPI (OpenMPI): `mpirun -n K asnde-audit verify` spreads the branch and bound
# over K ranks (verify/mpi_rounds.hpp). Optional: on when CMake finds it.
find_package(MPI COMPONENTS CXX QUIET)
option(ASNDE_WITH_MPI "build the MPI round runner (mpirun -n K asnde-audit verify)" ${MPI_CXX_FOUND})
if(ASNDE_WITH_MPI AND NOT MPI_CXX_FOUND)
  message(FATAL_ERROR "ASNDE_WITH_MPI is on but no MPI was found: apt-get install libopenmpi-dev openmpi-bin")
endif()

# ---------------------------------------------------------------------------
# Compiler flags shared by every target of the project.
# Floating point stays strict: no -ffast-math anywhere, and no contraction of
# a*b+c into an FMA by the compiler, so that results do not depend on what the
# optimizer fuses and the rounding arguments of the bound code hold as written.
# ---------------------------------------------------------------------------
# Strict floating point is part of the interface: the bound code's inline
# arithmetic (verify/interval.hpp, verify/long_affine.hpp) is compiled in every
# translation unit that includes it, and its rounding arguments assume no
# contraction into FMAs. The host's instruction set is not: it stays private to
# this project's targets, so that a consumer chooses its own.
add_library(asnde_strict_fp INTERFACE)
target_compile_options(asnde_strict_fp INTERFACE -ffp-contract=off -fno-fast-math)
add_library(asnde_flags INTERFACE)
target_compile_options(asnde_flags INTERFACE -Wall -Wextra)
target_link_libraries(asnde_flags INTERFACE asnde_strict_fp)
if(NOT ASNDE_PORTABLE)
  target_compile_options(asnde_flags INTERFACE -march=native)
  # GCC 12 warns about its own AVX-512 intrinsics header (GCC bug 105593:
  # _mm512_undefined_* reported as "may be used uninitialized") wherever Eigen's
  # matrix-product kernels are inlined. Only that false positive is silenced.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    target_compile_options(asnde_flags INTERFACE -Wno-maybe-uninitialized)
  endif()
endif()
# The sanitizers' and the fuzzer's instrumentation must reach every object, and
# their runtimes the link: part of the interface in those builds.
if(ASNDE_FUZZ)
  # The library instrumented for coverage-guided fuzzing, with the sanitizers
  # that turn memory and undefined-behaviour errors into findings.
  target_compile_options(asnde_strict_fp INTERFACE -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                                                   -fno-sanitize-recover=undefined)
  target_link_options(asnde_strict_fp INTERFACE -fsanitize=address,undefined)
endif()
if(ASNDE_SANITIZE)
  target_compile_options(asnde_strict_fp INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
                                                   -fno-sanitize-recover=undefined)
  target_link_options(asnde_strict_fp INTERFACE -fsanitize=address,undefined)
endif()

# ---------------------------------------------------------------------------
# The toolkit library. Arrows point one way: cli -> reports -> verify -> sampling -> models.
# ---------------------------------------------------------------------------
configure_file(cmake/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/include/asnde/version.hpp @ONLY)

# One library per layer, so that the layering holds at link time (a layer links
# only the layers below it); `asnde` is all four.
add_library(asnde_models STATIC
  models/activation.cpp
  models/allocator.cpp
  models/checkpoint.cpp
  models/json_source.cpp
  models/batched_residual.cpp
  models/metric.cpp
  models/network.cpp
  models/graph.cpp
  $<IF:$<BOOL:${ASNDE_WITH_ONNX}>,models/onnx_graph.cpp,models/onnx_graph_none.cpp>
  models/residual.cpp
  models/sha256.cpp
  models/vector_math.cpp
)
add_library(asnde_sampling STATIC
  sampling/csv.cpp
  sampling/point_set.cpp
  sampling/quantile_sketch.cpp
  sampling/sample_audit.cpp
  sampling/sampler.cpp
  sampling/sobol.cpp
  sampling/statistics.cpp
)
add_library(asnde_verify STATIC
  verify/activation_bounds.cpp
  verify/affine_bounds.cpp
  verify/box_forms.cpp
  verify/cuts.cpp
  verify/udot_vertices.cpp
  verify/eigen_bounds.cpp
  verify/affine_network.cpp
  verify/neuron_forms.cpp
  verify/long_products.cpp
  verify/box_bounds.cpp
  verify/branch_and_bound.cpp
  verify/box_step.cpp
  verify/box_wire.cpp
  verify/contraction_objective.cpp
  verify/contraction_rate.cpp
  verify/exact_volume.cpp
  verify/leaf_proof.cpp
  verify/invariance.cpp
  verify/iss_constants.cpp
  verify/network_bounds.cpp
  verify/recheck.cpp
  verify/region.cpp
  verify/residual_bounds.cpp
  verify/rounding.cpp
  verify/worst_case.cpp
  verify/max_bound.cpp
  verify/shards.cpp
  verify/merge.cpp
)
add_library(asnde_reports STATIC
  reports/audit_document.cpp
  reports/audit_json.cpp
  reports/figures.cpp
  reports/full_audit.cpp
  reports/gate.cpp
  reports/markdown_summary.cpp
  reports/report_table.cpp
  reports/slice.cpp
  reports/cert_json.cpp
  reports/worst_json.cpp
  reports/point_output.cpp
  reports/atomic_file.cpp
  reports/canvas.cpp
  $<IF:$<BOOL:${ASNDE_WITH_CAIRO}>,reports/canvas_cairo.cpp,reports/canvas_raster_none.cpp>
)
foreach(layer models sampling verify reports)
  set_target_properties(asnde_${layer} PROPERTIES EXPORT_NAME ${layer} POSITION_INDEPENDENT_CODE ON)
  target_include_directories(asnde_${layer} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}> $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include>
    $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/include/asnde>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/asnde>)
  # EIGEN_DONT_PARALLELIZE: Eigen's products never start threads of their own; the
  # toolkit parallelizes over points itself, deterministically.
  # EIGEN_MAX_*ALIGN_BYTES: one alignment for every translation unit, whatever
  # its instruction set. Eigen derives it from the ISA (64 with AVX-512, 16 with
  # SSE2), and objects laid out with one value and freed with another corrupt
  # the heap (a consumer built without -march=native did, against this build).
  target_compile_definitions(asnde_${layer} PUBLIC EIGEN_DONT_PARALLELIZE EIGEN_MAX_ALIGN_BYTES=64
                                                   EIGEN_MAX_STATIC_ALIGN_BYTES=64)
  target_link_libraries(asnde_${layer} PUBLIC asnde_strict_fp PRIVATE $<BUILD_INTERFACE:asnde_flags>)
endforeach()
target_link_libraries(asnde_models
  PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX
  PRIVATE PkgConfig::SLEEF)
if(ASNDE_WITH_ONNX)
  target_link_libraries(asnde_models PRIVATE onnx_proto protobuf::libprotobuf)
  set(ASNDE_ONNX_DEPENDENCY "find_dependency(ONNX)\nfind_dependency(Protobuf)")
endif()
target_link_libraries(asnde_sampling PUBLIC asnde_models)
target_link_libraries(asnde_verify PUBLIC asnde_sampling PRIVATE PkgConfig::IPOPT PkgConfig::NLOPT PkgConfig::GMP)
target_link_libraries(asnde_reports PUBLIC asnde_verify)
if(ASNDE_WITH_CAIRO)
  target_link_libraries(asnde_reports PRIVATE PkgConfig::CAIRO)
  set(ASNDE_CAIRO_DEPENDENCY "pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)")
endif()
add_library(asnde INTERFACE)
set_target_properties(asnde PROPERTIES EXPORT_NAME asnde)
target_link_libraries(asnde INTERFACE asnde_reports)
add_library(asnde::asnde ALIAS asnde)

add_executable(asnde-audit
  cli/main.cpp
  cli/cmd_eval.cpp
  cli/cmd_sample.cpp
  cli/cmd_search.cpp
  cli/cmd_verify.cpp
  cli/cmd_merge.cpp
  cli/cmd_audit.cpp
  cli/cmd_report.cpp
)
target_link_libraries(asnde-audit PRIVATE asnde asnde_flags CLI11::CLI11)
if(ASNDE_WITH_MPI)
  # Not part of the installed package: only the command-line tool links MPI.
  add_library(asnde_mpi STATIC verify/mpi_rounds.cpp)
  target_link_libraries(asnde_mpi PUBLIC asnde_verify MPI::MPI_CXX PRIVATE asnde_flags)
  target_compile_definitions(asnde_mpi PUBLIC ASNDE_WITH_MPI=1)
  target_link_libraries(asnde-audit PRIVATE asnde_mpi)
endif()

# The Python module asnde_audit (pybind11 from Debian; python/): the library
# in-process for training loops, and the exporter with its round-trip check.
# Built for Debian's /usr/bin/python3 (where python3-torch is) unless
# Python_EXECUTABLE says otherwise. Optional: on when pybind11 is found. The
# build tree's package is ${CMAKE_BINARY_DIR}/python (PYTHONPATH for the tests);
# `pip install --no-build-isolation ./python` builds and installs it.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python 3.9 COMPONENTS Interpreter Development.Module QUIET)
if(Python_FOUND)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
set(asnde_python_default OFF)
if(Python_FOUND AND pybind11_FOUND AND NOT ASNDE_FUZZ AND NOT ASNDE_SANITIZE)
  set(asnde_python_default ON)
endif()
option(ASNDE_WITH_PYTHON "build the Python module asnde_audit (pybind11)" ${asnde_python_default})
if(ASNDE_WITH_PYTHON)
  if(NOT pybind11_FOUND)
    message(FATAL_ERROR "ASNDE_WITH_PYTHON is on but pybind11 was not found: apt-get install pybind11-dev python3-dev")
  endif()
  pybind11_add_module(asnde_python_core MODULE python/src/core.cpp)
  set_target_properties(asnde_python_core PROPERTIES OUTPUT_NAME _core
                        LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/asnde_audit)
  target_link_libraries(asnde_python_core PRIVATE asnde asnde_flags)
  # The package's Python files beside the extension, so that the build tree is
  # an importable package.
  file(GLOB asnde_python_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/asnde_audit/*.py)
  set(asnde_python_copies)
  foreach(src ${asnde_python_sources})
    get_filename_component(name ${src} NAME)
    set(dst ${CMAKE_BINARY_DIR}/python/asnde_audit/${name})
    add_custom_command(OUTPUT ${dst} COMMAND ${CMAKE_COMMAND} -E copy ${src} ${dst} DEPENDS ${src})
    list(APPEND asnde_python_copies ${dst})
  endforeach()
  add_custom_target(asnde_python_package ALL DEPENDS ${asnde_python_copies})
  add_dependencies(asnde_python_core asnde_python_package)
endif()

# Benchmarks: programs that print figures (not tests).
add_executable(bench_residual bench/bench_residual.cpp)
target_link_libraries(bench_residual PRIVATE asnde asnde_flags)
add_executable(bench_distributed bench/bench_distributed.cpp)
target_link_libraries(bench_distributed PRIVATE asnde asnde_flags)
add_executable(bench_verify bench/bench_verify.cpp)
target_link_libraries(bench_verify PRIVATE asnde asnde_flags)
add_executable(bench_search bench/bench_search.cpp)
target_link_libraries(bench_search PRIVATE asnde asnde_flags)
add_executable(bench_soundness bench/bench_soundness.cpp)
target_link_libraries(bench_soundness PRIVATE asnde asnde_flags)

# ---------------------------------------------------------------------------
# Installation: the program, the libraries, their headers (under include/asnde)
# and a CMake package, so that another project writes
#   find_package(asnde_audit CONFIG REQUIRED)  and links  asnde::asnde.
# ---------------------------------------------------------------------------
include(CMakePackageConfigHelpers)
install(TARGETS asnde-audit RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS asnde asnde_models asnde_sampling asnde_verify asnde_reports asnde_strict_fp
        EXPORT asnde_auditTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
foreach(layer models sampling verify reports)
  install(DIRECTORY ${layer}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/asnde/${layer} FILES_MATCHING PATTERN "*.hpp")
endforeach()
install(FILES include/asnde/asnde.hpp ${CMAKE_CURRENT_BINARY_DIR}/include/asnde/version.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/asnde)
install(EXPORT asnde_auditTargets NAMESPACE asnde:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/asnde_audit)
configure_package_config_file(cmake/asnde_auditConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/asnde_auditConfig.cmake
                              INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/asnde_audit)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/asnde_auditConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/asnde_auditConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/asnde_auditConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/asnde_audit)

if(ASNDE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(ASNDE_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
