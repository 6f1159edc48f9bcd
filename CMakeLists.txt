cmake_minimum_required(VERSION 3.20)
project(pneuma VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(BUILD_SHARED_LIBS "Build shared libraries" ON)
option(PNEUMA_BUILD_TESTS "Build the GoogleTest suite" ON)
option(PNEUMA_SANITIZE "Build with ASan+UBSan" OFF)
option(PNEUMA_TSAN "Build with ThreadSanitizer" OFF)
option(PNEUMA_FUZZ "Build libFuzzer targets (clang only)" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(PneumaDeps)
include(GNUInstallDirs)
# The sanitizer runtimes cannot be loaded into an uninstrumented python3.
if(pybind11_FOUND AND Python3_Development_FOUND AND NOT (PNEUMA_SANITIZE OR PNEUMA_TSAN OR PNEUMA_FUZZ))
  set(python_default ON)
else()
  set(python_default OFF)
endif()
option(PNEUMA_PYTHON "Build the Python module pneuma (pybind11; default ON when pybind11-dev and python3-dev are installed)"
       ${python_default})
# Installed libraries find each other (and the CLI finds them) without LD_LIBRARY_PATH.
set(CMAKE_INSTALL_RPATH "$ORIGIN;$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")

include(PneumaLibrary)  # pneuma_library / pneuma_app_library, the include/pneuma root

if(PNEUMA_SANITIZE)
  # UBSan's alignment and null checks instrument every reference bind and
  # member access: on Eigen code they double the compile time (fit_parametric.cc
  # 25 s with them, 13 s without) and slow the run. Eigen's aligned SIMD loads
  # fault on a misaligned address anyway, and ASan reports any null or wild
  # dereference. Every other UBSan check stays on.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize=alignment,null -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(PNEUMA_TSAN)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

if(PNEUMA_FUZZ)
  include(PneumaFuzz)  # clang check; libFuzzer coverage + ASan/UBSan on every Pneuma target
endif()

add_subdirectory(common)
add_subdirectory(models)
add_subdirectory(problems)
add_subdirectory(solvers)
add_subdirectory(hardware)
add_subdirectory(runners)
if(PNEUMA_PYTHON)
  add_subdirectory(runners/python)
endif()

if(PNEUMA_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
# Fuzz target bodies: the fuzz_* executables (PNEUMA_FUZZ) and the corpus replay test (tests).
if(PNEUMA_FUZZ OR PNEUMA_BUILD_TESTS)
  add_subdirectory(tests/fuzz)
endif()

# ---- install + exported package (find_package(pneuma)) ----
include(CMakePackageConfigHelpers)
install(EXPORT pneumaTargets NAMESPACE pneuma:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pneuma)
configure_package_config_file(cmake/pneumaConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/pneumaConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pneuma)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/pneumaConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/pneumaConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/pneumaConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/pneuma)
