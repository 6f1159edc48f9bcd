# Fuzz targets (issue 8; how to run: README "Fuzzing", scripts/ci_fuzz.sh).
#
# The bodies (fuzz_*.cc, declared in fuzz_targets.h) form pneuma_fuzz_targets,
# built in every configuration that has tests or fuzzing: the normal build's
# corpus replay test (corpus_replay_test.cc, label fuzz, registered by
# tests/CMakeLists.txt) runs tests/fuzz/corpus/ through them. With
# PNEUMA_FUZZ=ON (clang, cmake/PneumaFuzz.cmake) each body also becomes a
# libFuzzer executable fuzz_<name> in the build directory.
#
# The wire parsers come from pneuma_protocol (no numerics). The study, results
# and log parsers are compiled in from their folders instead of linking
# pneuma_studies / pneuma_sysid: those pull in the controller, the simulated
# rig and identification, which the sanitized fuzz build would otherwise
# compile as well. Nothing that links this library may also link
# pneuma_studies or pneuma_sysid (the same symbols twice).
add_library(pneuma_fuzz_targets STATIC
  fuzz_check.cc fuzz_wire.cc fuzz_problem_yaml.cc fuzz_study_yaml.cc fuzz_log_csv.cc fuzz_results_jsonl.cc
  ${PROJECT_SOURCE_DIR}/runners/studies/study.cc
  ${PROJECT_SOURCE_DIR}/runners/studies/rank_rule.cc
  ${PROJECT_SOURCE_DIR}/runners/studies/result_reader.cc
  ${PROJECT_SOURCE_DIR}/runners/sysid/log_csv.cc)
target_include_directories(pneuma_fuzz_targets PUBLIC ${PROJECT_SOURCE_DIR} ${PNEUMA_INCLUDE_ROOT})
target_link_libraries(pneuma_fuzz_targets PUBLIC pneuma_solvers pneuma_protocol nlohmann_json::nlohmann_json
  PRIVATE pneuma_yaml fmt::fmt yaml-cpp)
pneuma_warnings(pneuma_fuzz_targets)

if(PNEUMA_FUZZ)
  set(pneuma_fuzz_functions wire=FuzzWire problem_yaml=FuzzProblemYaml study_yaml=FuzzStudyYaml
                            log_csv=FuzzLogCsv results_jsonl=FuzzResultsJsonl)
  foreach(pair ${pneuma_fuzz_functions})
    string(REPLACE "=" ";" pair ${pair})
    list(GET pair 0 name)
    list(GET pair 1 function)
    add_executable(fuzz_${name} libfuzzer_main.cc)
    target_compile_definitions(fuzz_${name} PRIVATE PNEUMA_FUZZ_TARGET=${function})
    target_link_libraries(fuzz_${name} PRIVATE pneuma_fuzz_targets)
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    set_target_properties(fuzz_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
    pneuma_warnings(fuzz_${name})
  endforeach()
  add_custom_target(fuzz_all DEPENDS fuzz_wire fuzz_problem_yaml fuzz_study_yaml fuzz_log_csv fuzz_results_jsonl)
endif()
