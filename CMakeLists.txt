cmake_minimum_required(VERSION 3.22)
project(dropout_mpc VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(DROPOUT_MPC_BUILD_TESTS "Build the GoogleTest suite" ON)
option(DROPOUT_MPC_SANITIZE "Build with AddressSanitizer + UBSan" OFF)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(NLopt REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(Threads REQUIRED)

add_compile_options(-Wall -Wextra)
if(DROPOUT_MPC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

file(GLOB_RECURSE DMPC_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(FILTER DMPC_SOURCES EXCLUDE REGEX ".*/src/cli/main\\.cpp$")
add_library(dropout_mpc_lib STATIC ${DMPC_SOURCES})
target_include_directories(dropout_mpc_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dropout_mpc_lib PUBLIC Eigen3::Eigen NLopt::nlopt nlohmann_json::nlohmann_json
                      Threads::Threads)

add_executable(dropout_mpc src/cli/main.cpp)
target_link_libraries(dropout_mpc PRIVATE dropout_mpc_lib CLI11::CLI11)

# Benchmarks (Google Benchmark): built with the project when the library is present, not tests.
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(dropout_mpc_bench bench/bench_main.cpp)
  target_link_libraries(dropout_mpc_bench PRIVATE dropout_mpc_lib benchmark::benchmark)
  target_compile_definitions(dropout_mpc_bench PRIVATE DMPC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
else()
  message(STATUS "Google Benchmark not found: dropout_mpc_bench is not built")
endif()

if(DROPOUT_MPC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
