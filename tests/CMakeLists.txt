find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(asnde_tests
  test_affine_bounds.cpp
  test_box_wire.cpp
  test_long_affine.cpp
  test_eigen_frame.cpp
  test_batched.cpp
  test_checkpoint.cpp
  test_exact_volume.cpp
  test_exact_rounding.cpp
  test_graph.cpp
  test_mpfr_kernels.cpp
  test_eigen_bounds.cpp
  test_interval.cpp
  test_network_bounds.cpp
  test_residual.cpp
  test_residual_bounds.cpp
  test_reports.cpp
  test_canvas.cpp
  test_activation_bounds.cpp
  test_sampling.cpp
  test_search.cpp
  test_max_bound.cpp
  test_verify.cpp
)
target_include_directories(asnde_tests PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(asnde_tests PRIVATE ASNDE_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
                                               ASNDE_EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/examples")
# gmpxx: exact rationals for the zero-tolerance tests of the rounding terms.
pkg_check_modules(GMPXX REQUIRED IMPORTED_TARGET gmpxx)
# MPFR (Debian's libmpfr-dev): the correctly rounded references of the nonlinear
# kernels' zero-tolerance tests (test_mpfr_kernels.cpp).
pkg_check_modules(MPFR REQUIRED IMPORTED_TARGET mpfr)
target_link_libraries(asnde_tests PRIVATE asnde asnde_flags GTest::gtest_main PkgConfig::GMPXX PkgConfig::MPFR)
# The unit tests; the few that take more than a few seconds are labelled slow
# instead, so that `ctest -L unit` stays under a minute.
set(ASNDE_SLOW_UNIT_TESTS "Verify.CutPartsCountAndRecheck:MaxBound.UpperBoundHoldsAtEverySampledPointOfTrainedModels:Search.NeverBeatenByADenseGridOnTrainedCheckpoints:SearchPortfolio.NeverBelowItsOwnMethodsAndListsEach")
if(ASNDE_WITH_CAIRO)
  # Decodes the PNG figures again (test_canvas.cpp).
  target_link_libraries(asnde_tests PRIVATE PkgConfig::CAIRO)
  target_compile_definitions(asnde_tests PRIVATE ASNDE_WITH_CAIRO=1)
endif()
if(ASNDE_WITH_ONNX)
  # Malformed graphs built as ModelProtos with libonnx's own classes.
  target_sources(asnde_tests PRIVATE test_onnx_refusals.cpp)
  target_link_libraries(asnde_tests PRIVATE onnx_proto protobuf::libprotobuf)
endif()
if(ASNDE_SANITIZE)
  target_compile_definitions(asnde_tests PRIVATE ASNDE_SANITIZED=1)
endif()
gtest_discover_tests(asnde_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "-${ASNDE_SLOW_UNIT_TESTS}" PROPERTIES LABELS unit)
gtest_discover_tests(asnde_tests DISCOVERY_TIMEOUT 60 TEST_FILTER "${ASNDE_SLOW_UNIT_TESTS}" PROPERTIES LABELS slow)

# The program, as a user runs it.
add_test(NAME cli_malformed_checkpoints_exit_2
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_errors.sh $<TARGET_FILE:asnde-audit> ${CMAKE_CURRENT_SOURCE_DIR}/data)
add_test(NAME example_sample_demo
         COMMAND $<TARGET_FILE:asnde-audit> sample ${PROJECT_SOURCE_DIR}/examples/duffing-demo.json
                 --sobol 4096 --shell 0.05 --hull ${PROJECT_SOURCE_DIR}/examples/duffing-demo-data.csv
                 --out ${CMAKE_CURRENT_BINARY_DIR}/demo-audit.json)
set_tests_properties(example_sample_demo PROPERTIES PASS_REGULAR_EXPRESSION "interior +4096")

# The independent PyTorch autograd computation (Debian's python3-torch).
find_program(DEBIAN_PYTHON NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
add_test(NAME torch_crosscheck
         COMMAND ${DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/torch_crosscheck.py $<TARGET_FILE:asnde-audit>)
set_tests_properties(torch_crosscheck PROPERTIES TIMEOUT 600)
if(ASNDE_WITH_ONNX)
  # An analytic plant with a learned residual, as torch.onnx.export writes it
  # (examples/python/onnx_plant_demo.py): certified, and the certificate rechecks.
  add_test(NAME example_onnx_pendulum_certified
           COMMAND $<TARGET_FILE:asnde-audit> verify ${PROJECT_SOURCE_DIR}/examples/onnx-pendulum.json
                   --time-limit 0 --max-boxes 5000 --boxes --out ${CMAKE_CURRENT_BINARY_DIR}/onnx-pendulum-cert.json)
  set_tests_properties(example_onnx_pendulum_certified PROPERTIES
                       PASS_REGULAR_EXPRESSION "\\(complete,.*certified 100%, violated 0%, undecided 0%" TIMEOUT 300)
  add_test(NAME recheck_onnx_pendulum
           COMMAND $<TARGET_FILE:asnde-audit> recheck ${PROJECT_SOURCE_DIR}/examples/onnx-pendulum.json
                   ${CMAKE_CURRENT_BINARY_DIR}/onnx-pendulum-cert.json)
  set_tests_properties(recheck_onnx_pendulum PROPERTIES DEPENDS example_onnx_pendulum_certified LABELS cli)
  set_tests_properties(example_onnx_pendulum_certified PROPERTIES LABELS cli)
  # The converter of the public ControlSynth spiral models, on random weights in
  # their layouts (their own weights are not shipped: docs/third-party.md).
  add_test(NAME convert_controlsynth_synthetic
           COMMAND ${DEBIAN_PYTHON} ${PROJECT_SOURCE_DIR}/examples/python/convert_controlsynth.py --synthetic
                   --out ${CMAKE_CURRENT_BINARY_DIR}/controlsynth --exe $<TARGET_FILE:asnde-audit>)
  set_tests_properties(convert_controlsynth_synthetic PROPERTIES TIMEOUT 300 LABELS python)
  add_test(NAME onnx_crosscheck
           COMMAND ${DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/onnx_crosscheck.py $<TARGET_FILE:asnde-audit>)
  set_tests_properties(onnx_crosscheck PROPERTIES TIMEOUT 300 LABELS python)
endif()
add_test(NAME example_search_demo
         COMMAND $<TARGET_FILE:asnde-audit> search ${PROJECT_SOURCE_DIR}/examples/duffing-demo.json
                 --seed-points 2048 --out ${CMAKE_CURRENT_BINARY_DIR}/demo-worst.json)
set_tests_properties(example_search_demo PROPERTIES PASS_REGULAR_EXPRESSION "r_max = 1\\.2201639")
add_test(NAME exporter_round_trip
         COMMAND ${DEBIAN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_exporter.py $<TARGET_FILE:asnde-audit>)
# The paper's table from the committed trained checkpoints reproduces exactly.
add_test(NAME trained_table_reproduces
         COMMAND ${DEBIAN_PYTHON} ${PROJECT_SOURCE_DIR}/examples/make_table.py --exe $<TARGET_FILE:asnde-audit>
                 --out ${CMAKE_CURRENT_BINARY_DIR}/table --check)
add_test(NAME example_verify_demo
         COMMAND $<TARGET_FILE:asnde-audit> verify ${PROJECT_SOURCE_DIR}/examples/duffing-demo.json
                 --max-boxes 20000 --time-limit 0 --out ${CMAKE_CURRENT_BINARY_DIR}/demo-cert.json)
set_tests_properties(example_verify_demo PROPERTIES PASS_REGULAR_EXPRESSION "certified 92\\.[0-9]+%, violated 6\\.[0-9]+%")
add_test(NAME verify_recheck_resume_cli
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/verify_cli.sh $<TARGET_FILE:asnde-audit> ${PROJECT_SOURCE_DIR}/examples)
set_tests_properties(verify_recheck_resume_cli PROPERTIES TIMEOUT 900)
if(ASNDE_SANITIZE)
  # The killed-and-resumed runs at 15000 boxes, not 60000: at 60000 the sanitizers'
  # build took 691 s of the 900. With the second-order bounder 15000 took 591 s
  # (next to another test): 1500 s leaves room.
  set_tests_properties(verify_recheck_resume_cli PROPERTIES ENVIRONMENT ASNDE_TEST_BOXES=15000 TIMEOUT 1500)
endif()
# Issue #7's goal for a model with a margin (paper-size networks, sampled max r = -0.225):
# certified on 100% of its box.
add_test(NAME verify_margin_model_certified
         COMMAND $<TARGET_FILE:asnde-audit> verify ${PROJECT_SOURCE_DIR}/bench/paper-size.json
                 --time-limit 0 --max-boxes 50000 --out ${CMAKE_CURRENT_BINARY_DIR}/paper-size-cert.json)
set_tests_properties(verify_margin_model_certified PROPERTIES PASS_REGULAR_EXPRESSION "\\(complete,.*certified 100%, violated 0%, undecided 0%" TIMEOUT 900)
# Issue #19: the provable-margin models at n = 3, 4, 6, 10 (bench/margin-nN.json,
# each with its norm proof beside it) certified on 100% of the box, and rechecked.
foreach(N 3 4 6 10)
  add_test(NAME verify_margin_n${N}_certified
           COMMAND $<TARGET_FILE:asnde-audit> verify ${PROJECT_SOURCE_DIR}/bench/margin-n${N}.json --boxes
                   --time-limit 0 --max-boxes 20000 --out ${CMAKE_CURRENT_BINARY_DIR}/margin-n${N}-cert.json)
  set_tests_properties(verify_margin_n${N}_certified PROPERTIES
                       PASS_REGULAR_EXPRESSION "\\(complete,.*certified 100%, violated 0%, undecided 0%")
  add_test(NAME recheck_margin_n${N}
           COMMAND $<TARGET_FILE:asnde-audit> recheck ${PROJECT_SOURCE_DIR}/bench/margin-n${N}.json
                   ${CMAKE_CURRENT_BINARY_DIR}/margin-n${N}-cert.json)
  set_tests_properties(recheck_margin_n${N} PROPERTIES DEPENDS verify_margin_n${N}_certified)
endforeach()
# Issue 22: the installed CMake package used by another project.
add_test(NAME cmake_package_consumer
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/consumer_package.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}
                 ${PROJECT_SOURCE_DIR}/examples/duffing-demo.json)
set_tests_properties(cmake_package_consumer PROPERTIES TIMEOUT 900 LABELS cli)
# Issue 20: mpirun -n K verify gives the single process's certificate, resumes
# across rank counts and after a kill; misfits refused.
if(ASNDE_WITH_MPI)
  add_test(NAME mpi_verify_cli
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mpi_cli.sh $<TARGET_FILE:asnde-audit> ${PROJECT_SOURCE_DIR}/examples)
  set_tests_properties(mpi_verify_cli PROPERTIES TIMEOUT 900 LABELS cli)
  if(ASNDE_SANITIZE)
    # The demo and fewer boxes in the sanitizers' build; OpenMPI's own
    # allocations at exit are not LeakSanitizer-clean (ours are checked by the
    # unit tests, BoxWire among them).
    set_tests_properties(mpi_verify_cli PROPERTIES ENVIRONMENT
      "ASNDE_MPI_TEST_BOXES=512;ASNDE_MPI_TEST_KILL_BOXES=6000;ASNDE_MPI_TEST_CKPT=${PROJECT_SOURCE_DIR}/examples/duffing-demo.json;ASAN_OPTIONS=detect_leaks=0:abort_on_error=1")
  endif()
endif()
# Issue 22: --domain, a checkpoint audited on another box.
add_test(NAME domain_override_cli
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/domain_cli.sh $<TARGET_FILE:asnde-audit> ${PROJECT_SOURCE_DIR}/examples)
set_tests_properties(domain_override_cli PROPERTIES TIMEOUT 600 LABELS cli)
# Issue 20: shards verified apart, merged and rechecked; misfits refused.
add_test(NAME shards_merge_cli
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/shards_cli.sh $<TARGET_FILE:asnde-audit> ${PROJECT_SOURCE_DIR}/examples)
set_tests_properties(shards_merge_cli PROPERTIES TIMEOUT 1200)
if(ASNDE_SANITIZE)
  # The demo at 64 boxes per shard in the sanitizers' build (the trained model at
  # 400 otherwise): the merge rechecks every leaf, three times in the test, and
  # had not finished after 14 minutes there at 200 boxes of the trained model.
  set_tests_properties(shards_merge_cli PROPERTIES ENVIRONMENT
                       "ASNDE_SHARD_TEST_BOXES=64;ASNDE_SHARD_TEST_TUBE_BOXES=256;ASNDE_SHARD_TEST_CKPT=${PROJECT_SOURCE_DIR}/examples/duffing-demo.json")
endif()
# Issue #5: audit, report and gate end to end; the report's text against golden
# files; the LaTeX compiled with pdflatex (skipped when texlive is absent).
add_test(NAME audit_report_gate_cli
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/audit_cli.sh $<TARGET_FILE:asnde-audit> ${PROJECT_SOURCE_DIR}/examples
                 ${CMAKE_CURRENT_SOURCE_DIR}/data)
set_tests_properties(audit_report_gate_cli PROPERTIES TIMEOUT 900)
add_test(NAME report_golden_text
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/report_golden.sh $<TARGET_FILE:asnde-audit> ${CMAKE_CURRENT_SOURCE_DIR}/data/report)
add_test(NAME report_latex_compiles
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/report_latex.sh $<TARGET_FILE:asnde-audit> ${CMAKE_CURRENT_SOURCE_DIR}/data)
set_tests_properties(report_latex_compiles PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
# The example CI step (examples/ci/audit-gate.sh) passes on the margin model and fails on the demo.
add_test(NAME example_ci_gate_passes
         COMMAND bash ${PROJECT_SOURCE_DIR}/examples/ci/audit-gate.sh $<TARGET_FILE:asnde-audit>
                 ${PROJECT_SOURCE_DIR}/bench/paper-size.json ${CMAKE_CURRENT_BINARY_DIR}/ci-gate-pass
                 --quick --verify-time 0 --verify-boxes 50000 --no-rate)
set_tests_properties(example_ci_gate_passes PROPERTIES TIMEOUT 600)
# (exit status 1 exactly: a failed threshold, not bad input)
add_test(NAME example_ci_gate_fails
         COMMAND bash -c "bash \"$0\" \"$1\" \"$2\" \"$3\" --quick --verify-time 0 --verify-boxes 4000 --no-rate; test $? -eq 1"
                 ${PROJECT_SOURCE_DIR}/examples/ci/audit-gate.sh $<TARGET_FILE:asnde-audit>
                 ${PROJECT_SOURCE_DIR}/examples/duffing-demo.json ${CMAKE_CURRENT_BINARY_DIR}/ci-gate-fail)
set_tests_properties(example_ci_gate_fails PROPERTIES TIMEOUT 600)
# Issue 21: planted violations (bench/bench_soundness.cpp): 24 generated models
# that contract everywhere but in a region 1e-3 to 1e-6 of the box wide; the
# planted point (r > 0 proven) is never certified. The full run (216 models)
# is the benchmark's default.
add_test(NAME planted_violations_never_certified
         COMMAND $<TARGET_FILE:bench_soundness> --models 24 --boxes 1000)
set_tests_properties(planted_violations_never_certified PROPERTIES TIMEOUT 900 LABELS slow)

# The Python module (python/): pytest on the build tree's package, against
# PyTorch autograd and the program; and the README's pip install into a venv.
if(ASNDE_WITH_PYTHON)
  add_test(NAME python_module
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/python/tests)
  set_tests_properties(python_module PROPERTIES TIMEOUT 600 LABELS python
                       ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;ASNDE_CLI=$<TARGET_FILE:asnde-audit>;PYTHONDONTWRITEBYTECODE=1")
  add_test(NAME python_pip_install
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/pip_install.sh ${Python_EXECUTABLE} ${PROJECT_SOURCE_DIR}
                   ${CMAKE_BINARY_DIR})
  set_tests_properties(python_pip_install PROPERTIES TIMEOUT 900 LABELS python RUN_SERIAL TRUE
                       ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1")
endif()

# Labels: `ctest -L unit` (the C++ unit tests), `-L cli` (the program end to end),
# `-L python` (the PyTorch cross-checks and the exporter), `-L slow` (the long
# end-to-end runs; each also carries its other label).
set_tests_properties(cli_malformed_checkpoints_exit_2 example_sample_demo example_search_demo example_verify_demo
                     verify_recheck_resume_cli verify_margin_model_certified shards_merge_cli audit_report_gate_cli
                     report_golden_text report_latex_compiles example_ci_gate_passes example_ci_gate_fails
                     PROPERTIES LABELS cli)
foreach(N 3 4 6 10)
  set_tests_properties(verify_margin_n${N}_certified recheck_margin_n${N} PROPERTIES LABELS cli)
endforeach()
set_tests_properties(torch_crosscheck exporter_round_trip trained_table_reproduces PROPERTIES LABELS python)
set_tests_properties(verify_recheck_resume_cli shards_merge_cli audit_report_gate_cli PROPERTIES LABELS "cli;slow")
