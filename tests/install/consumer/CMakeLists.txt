# A downstream project: find_package(pneuma) and solve a shipped problem. It links
# pneuma::solvers only, so it needs neither nlohmann_json nor yaml-cpp (the test
# configures it with both hidden from find_package).
cmake_minimum_required(VERSION 3.20)
project(pneuma_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(pneuma REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE pneuma::solvers)
# Its own problems/ folder is on the include path, as a downstream project's would be.
target_include_directories(consumer PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
