# Every dependency comes from a Debian 12 package; a missing one stops the
# configure step with the package name to install.
include(FindPkgConfig)

macro(pneuma_require found pkg what)
  if(NOT ${found})
    message(FATAL_ERROR "Pneuma needs ${what}: install the Debian package '${pkg}' (apt-get install ${pkg})")
  endif()
endmacro()

find_package(Eigen3 3.4 QUIET NO_MODULE)
pneuma_require(Eigen3_FOUND libeigen3-dev "Eigen 3.4")
find_package(yaml-cpp QUIET)
pneuma_require(yaml-cpp_FOUND libyaml-cpp-dev "yaml-cpp")
find_package(nlohmann_json 3 QUIET)
pneuma_require(nlohmann_json_FOUND nlohmann-json3-dev "nlohmann-json")
find_package(CLI11 QUIET)
pneuma_require(CLI11_FOUND libcli11-dev "CLI11")
find_package(fmt QUIET)
pneuma_require(fmt_FOUND libfmt-dev "fmt")
find_package(ZLIB QUIET)
pneuma_require(ZLIB_FOUND zlib1g-dev "zlib (CRC-32 of the wire protocol)")
pkg_check_modules(SODIUM QUIET IMPORTED_TARGET libsodium)
pneuma_require(SODIUM_FOUND libsodium-dev "libsodium (HMAC-SHA-256 tags of the authenticated control link)")
find_package(Threads REQUIRED)

find_package(SUNDIALS 6 QUIET)
pneuma_require(SUNDIALS_FOUND libsundials-dev "SUNDIALS 6.4 (CVODES, KLU)")
if(NOT TARGET SUNDIALS::sunlinsolklu_shared)
  message(FATAL_ERROR "Pneuma needs the SUNDIALS KLU linear solver: install 'libsundials-dev' and 'libsuitesparse-dev'")
endif()

pkg_check_modules(IPOPT QUIET IMPORTED_TARGET ipopt)
pneuma_require(IPOPT_FOUND coinor-libipopt-dev "Ipopt 3.11")

if(PNEUMA_BUILD_TESTS)
  find_package(GTest QUIET)
  pneuma_require(GTest_FOUND libgtest-dev "GoogleTest")
  find_package(benchmark QUIET)
  pneuma_require(benchmark_FOUND libbenchmark-dev "Google Benchmark")
endif()

# The Python module (PNEUMA_PYTHON): Debian's /usr/bin/python3 (the pyenv
# python3 on PATH has no numpy) and pybind11. Missing ones turn the default
# off; runners/python/CMakeLists.txt names the package when PNEUMA_PYTHON=ON.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python the module is built for")
endif()
find_package(Python3 COMPONENTS Interpreter Development QUIET)
find_package(pybind11 CONFIG QUIET)
