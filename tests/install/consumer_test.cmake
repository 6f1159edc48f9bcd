# Installs the build tree into a scratch prefix, then configures, builds and
# runs a downstream project that uses find_package(pneuma).
set(prefix "${BIN}/install-test/prefix")
set(cbuild "${BIN}/install-test/consumer")
file(REMOVE_RECURSE "${BIN}/install-test")
execute_process(COMMAND ${CMAKE_COMMAND} --install "${BIN}" --prefix "${prefix}" RESULT_VARIABLE rc OUTPUT_QUIET)
if(rc)
  message(FATAL_ERROR "cmake --install failed (${rc})")
endif()
# A sanitizer build's libraries need the sanitizer runtime in the consumer too
# (ASan insists on coming first in the executable's library list).
load_cache("${BIN}" READ_WITH_PREFIX built_ PNEUMA_SANITIZE PNEUMA_TSAN)
set(san_flags "")
if(built_PNEUMA_SANITIZE)
  set(san_flags "-fsanitize=address,undefined")
elseif(built_PNEUMA_TSAN)
  set(san_flags "-fsanitize=thread")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -S "${SRC}/tests/install/consumer" -B "${cbuild}" -G Ninja
                        -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=Release
                        "-DCMAKE_CXX_FLAGS=${san_flags}" "-DCMAKE_EXE_LINKER_FLAGS=${san_flags}"
                        -DCMAKE_DISABLE_FIND_PACKAGE_nlohmann_json=ON -DCMAKE_DISABLE_FIND_PACKAGE_yaml-cpp=ON
                        RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "consumer configure failed (${rc})")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build "${cbuild}" RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "consumer build failed (${rc})")
endif()
execute_process(COMMAND "${cbuild}/consumer" RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "consumer run failed (${rc})")
endif()
