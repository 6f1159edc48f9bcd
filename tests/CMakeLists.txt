# One GoogleTest executable per test folder, picked up by glob so each folder
# owns its files; CTest sees every TEST through gtest_discover_tests.
include(GoogleTest)

function(pneuma_test_folder folder)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cc)
  if(NOT srcs)
    return()
  endif()
  string(REPLACE "/" "_" name ${folder})
  set(target test_${name})
  add_executable(${target} ${srcs})
  target_link_libraries(${target} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main fmt::fmt)
  # "tests/support/..." and the folders' shared test headers.
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${target} PRIVATE PNEUMA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                              PNEUMA_BINARY_DIR="${PROJECT_BINARY_DIR}")
  pneuma_warnings(${target})
  # The label is the folder ("runners/control"): `ctest -L` takes a regular
  # expression, so -L runners and -L control both select these tests.
  gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${folder})
endfunction()

# Tests mirror the libraries: each folder links the library it tests.
pneuma_test_folder(common pneuma_common pneuma_yaml yaml-cpp CLI11::CLI11)
pneuma_test_folder(models pneuma_models)
pneuma_test_folder(problems pneuma_problems)
pneuma_test_folder(solvers pneuma_solvers)
pneuma_test_folder(hardware/protocol pneuma_protocol PkgConfig::SODIUM)
pneuma_test_folder(hardware/sim pneuma_sim)
pneuma_test_folder(hardware/rig pneuma_rig_app)
pneuma_test_folder(hardware/relay pneuma_relay pneuma_sim)
pneuma_test_folder(runners/control pneuma_control)
pneuma_test_folder(runners/sysid pneuma_sysid pneuma_loops pneuma_rig_app)
pneuma_test_folder(runners/adapt pneuma_adapt)
pneuma_test_folder(runners/studies pneuma_studies)
pneuma_test_folder(runners/loops pneuma_loops pneuma_rig_app)
# tests/fuzz/corpus through the fuzz targets (pneuma_fuzz_targets: tests/fuzz/CMakeLists.txt).
pneuma_test_folder(fuzz pneuma_fuzz_targets)

# pneuma_protocol builds and links without models or SUNDIALS.
add_test(NAME hardware.protocol_deps
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/hardware/protocol_deps_test.sh $<TARGET_FILE:pneuma_protocol>)
set_tests_properties(hardware.protocol_deps PROPERTIES LABELS "hardware;protocol" TIMEOUT 60)

# find_package(pneuma) works for a downstream project.
add_test(NAME install.consumer
         COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DBIN=${PROJECT_BINARY_DIR}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/install/consumer_test.cmake)
set_tests_properties(install.consumer PROPERTIES LABELS install TIMEOUT 600)

# The Python report: synthetic results through reports/make_report.py, every figure checked.
add_test(NAME reports.make_report COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/reports/test_report.py)
set_tests_properties(reports.make_report PROPERTIES LABELS reports TIMEOUT 300)
add_test(NAME reports.real_compare_run
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/reports/real_run_test.sh $<TARGET_FILE:pneuma> ${PROJECT_SOURCE_DIR})
set_tests_properties(reports.real_compare_run PROPERTIES LABELS reports TIMEOUT 600)
add_test(NAME runners.experiments COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/runners/experiments_test.sh $<TARGET_FILE:pneuma>)
set_tests_properties(runners.experiments PROPERTIES LABELS runners TIMEOUT 600)
add_test(NAME runners.sweep COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/runners/sweep_test.sh $<TARGET_FILE:pneuma>)
set_tests_properties(runners.sweep PROPERTIES LABELS runners TIMEOUT 600)
# A real single-node Slurm (munged, slurmctld, slurmd started and stopped by the test) runs the
# emitted 3-shard sweep; skipped (77) unless root with slurm-wlm + munge (scripts/ci_slurm.sh).
add_test(NAME slurm.sweep COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/slurm_sweep_test.sh $<TARGET_FILE:pneuma>)
set_tests_properties(slurm.sweep PROPERTIES LABELS slurm TIMEOUT 900 SKIP_RETURN_CODE 77)
# Results survive SIGKILL: compare and sweep killed at seeded random points and resumed.
add_test(NAME runners.kill_resume COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/runners/kill_resume_test.sh $<TARGET_FILE:pneuma>)
set_tests_properties(runners.kill_resume PROPERTIES LABELS runners TIMEOUT 600)
# Output files are never silently overwritten (--force replaces); params_file paths.
add_test(NAME runners.output_guard COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/runners/output_guard_test.sh $<TARGET_FILE:pneuma>)
set_tests_properties(runners.output_guard PROPERTIES LABELS runners TIMEOUT 600)

# Issue 16: the fault-injecting write (LD_PRELOAD, test-only), the reliability
# scenarios and the property test over every file-writing command.
add_library(pneuma_fault_write MODULE ${CMAKE_CURRENT_SOURCE_DIR}/support/fault_write.cc)
target_link_libraries(pneuma_fault_write PRIVATE ${CMAKE_DL_LIBS})
# Never instrumented: it is preloaded into the commands' children too (report's
# python), which must not run a sanitizer runtime (tests/runners/fault_property_test.sh).
set_target_properties(pneuma_fault_write PROPERTIES COMPILE_OPTIONS "" LINK_OPTIONS "")
add_test(NAME runners.reliability COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/runners/reliability_test.sh
         $<TARGET_FILE:pneuma> $<TARGET_FILE:pneuma_fault_write>)
set_tests_properties(runners.reliability PROPERTIES LABELS "runners;reliability" TIMEOUT 600)
add_test(NAME runners.fault_property COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/runners/fault_property_test.sh
         $<TARGET_FILE:pneuma> $<TARGET_FILE:pneuma_fault_write>)
set_tests_properties(runners.fault_property PROPERTIES LABELS "runners;reliability" TIMEOUT 900)
# Fault-injection soak of the control loop: rig and mpc through `pneuma relay` (~60 s; SOAK_SECONDS=N for longer).
add_test(NAME runners.fault_soak COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/runners/fault_soak_test.sh $<TARGET_FILE:pneuma>)
set_tests_properties(runners.fault_soak PROPERTIES LABELS runners TIMEOUT 900)

# Google Benchmark binaries (figures, no assertions).
add_subdirectory(bench)
# CLI conventions (--version, help, did-you-mean, exit codes, solve's summary and exit status).
add_test(NAME runners.cli_conventions COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/runners/cli_conventions_test.sh $<TARGET_FILE:pneuma>)
set_tests_properties(runners.cli_conventions PROPERTIES LABELS runners TIMEOUT 300)
# A closed-loop sweep's winner deployed: the winner file, mpc --print-config, the refusals.
add_test(NAME runners.deploy COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/runners/deploy_test.sh $<TARGET_FILE:pneuma>)
set_tests_properties(runners.deploy PROPERTIES LABELS runners TIMEOUT 600)
# Logs followed while running: .partial files flushed every second, moved into place at the end.
add_test(NAME runners.tail_logs COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/runners/tail_logs_test.sh $<TARGET_FILE:pneuma>)
set_tests_properties(runners.tail_logs PROPERTIES LABELS runners TIMEOUT 300)
# Online adaptation through the CLI: mpc --adapt with the rig (~15 s), its log, a SIGKILLed run's log.partial, sysid --from-adapt-log, refusals.
add_test(NAME runners.adapt_cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/runners/adapt_cli_test.sh $<TARGET_FILE:pneuma>)
set_tests_properties(runners.adapt_cli PROPERTIES LABELS runners TIMEOUT 120)
# Security of the control link through the CLI: the bind rule, a stranger's flood, FAULT rate limits.
add_test(NAME runners.control_link COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/runners/control_link_test.sh $<TARGET_FILE:pneuma>)
set_tests_properties(runners.control_link PROPERTIES LABELS runners TIMEOUT 300)
add_test(NAME bench.smoke COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/bench/bench_smoke_test.sh $<TARGET_FILE:pneuma>
                                  ${CMAKE_CURRENT_BINARY_DIR}/bench)
set_tests_properties(bench.smoke PROPERTIES LABELS bench TIMEOUT 600)

# The README's tour runs as shown, its layout table matches the tree, its links resolve (tests/docs/).
add_test(NAME docs.readme_tour
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/docs/readme_tour_test.sh $<TARGET_FILE:pneuma> ${PROJECT_SOURCE_DIR})
set_tests_properties(docs.readme_tour PROPERTIES LABELS docs TIMEOUT 600)

# The wire-protocol client (runners/python/pneuma/wire.py, stdlib only): needs the CLI, not the module.
add_test(NAME python.wire
         COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python/test_wire.py)
set_tests_properties(python.wire PROPERTIES LABELS python TIMEOUT 300 ENVIRONMENT "PNEUMA_BUILD_DIR=${PROJECT_BINARY_DIR}")

# The Python package (PNEUMA_PYTHON): every binding through pytest, against this build's module and CLI.
# (tests/python/test_wire.py, the wire-protocol client's, is python.wire above.)
if(PNEUMA_PYTHON)
  add_test(NAME python.bindings
           COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python
                   --ignore=${CMAKE_CURRENT_SOURCE_DIR}/python/test_wire.py)
  set_tests_properties(python.bindings PROPERTIES LABELS python TIMEOUT 900
                       ENVIRONMENT "PNEUMA_BUILD_DIR=${PROJECT_BINARY_DIR};MPLBACKEND=Agg")
endif()
