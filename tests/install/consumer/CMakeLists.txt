# A downstream project: find_package(pneuma) and solve a shipped problem.
cmake_minimum_required(VERSION 3.20)
project(pneuma_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(pneuma REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE pneuma::solvers)
