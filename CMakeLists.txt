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
option(DROPOUT_MPC_FUZZ "Build the libFuzzer targets (clang) instead of the tests" OFF)
option(DROPOUT_MPC_BENCH "Build the benchmarks where Google Benchmark is installed" ON)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(NLopt REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(Threads REQUIRED)

add_compile_options(-Wall -Wextra)
if(DROPOUT_MPC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(DROPOUT_MPC_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "DROPOUT_MPC_FUZZ needs clang: configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
  set(DROPOUT_MPC_BUILD_TESTS OFF)
endif()

file(GLOB_RECURSE DMPC_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(FILTER DMPC_SOURCES EXCLUDE REGEX ".*/src/cli/main\\.cpp$")
add_library(dropout_mpc_lib STATIC ${DMPC_SOURCES})
target_include_directories(dropout_mpc_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dropout_mpc_lib PUBLIC Eigen3::Eigen NLopt::nlopt nlohmann_json::nlohmann_json
                      Threads::Threads)

add_executable(dropout_mpc src/cli/main.cpp)
target_link_libraries(dropout_mpc PRIVATE dropout_mpc_lib CLI11::CLI11)
install(TARGETS dropout_mpc RUNTIME DESTINATION bin)

# Benchmarks (Google Benchmark): built with the project when the library is present, not tests.
find_package(benchmark QUIET)
if(DROPOUT_MPC_FUZZ)
  foreach(target config weights csv)
    add_executable(fuzz_${target} fuzz/fuzz_${target}.cpp)
    target_link_libraries(fuzz_${target} PRIVATE dropout_mpc_lib)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  endforeach()
elseif(benchmark_FOUND AND DROPOUT_MPC_BENCH)
  add_executable(dropout_mpc_bench bench/bench_main.cpp)
  target_link_libraries(dropout_mpc_bench PRIVATE dropout_mpc_lib benchmark::benchmark)
  target_compile_definitions(dropout_mpc_bench PRIVATE DMPC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
elseif(DROPOUT_MPC_BENCH)
  message(STATUS "Google Benchmark not found: dropout_mpc_bench is not built")
endif()

# The Python package (pybind11, Debian's pybind11-dev): python/dropout_mpc and its core module,
# built beside the CLI. Not in sanitizer or fuzzing builds (an instrumented extension
# needs the sanitizer runtime preloaded into Python).
option(DROPOUT_MPC_PYTHON "Build the Python package where pybind11 is installed" ON)
if(DROPOUT_MPC_PYTHON AND NOT DROPOUT_MPC_SANITIZE AND NOT DROPOUT_MPC_FUZZ)
  find_package(Python3 COMPONENTS Interpreter Development QUIET)
  find_package(pybind11 CONFIG QUIET)
  if(pybind11_FOUND AND Python3_FOUND)
    set_target_properties(dropout_mpc_lib PROPERTIES POSITION_INDEPENDENT_CODE ON)
    pybind11_add_module(dropout_mpc_core MODULE python/src/core.cpp)
    # The package in the build tree, build/python/dropout_mpc: PYTHONPATH=build/python.
    set_target_properties(dropout_mpc_core PROPERTIES OUTPUT_NAME _core
                          LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python/dropout_mpc)
    # The pure-Python modules are linked, not copied: an edit is live without a rebuild, and a
    # module's __file__ resolves (os.path.realpath) to its source in the clone.
    file(GLOB_RECURSE DROPOUT_MPC_PY_SOURCES CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR}/python/dropout_mpc
         ${PROJECT_SOURCE_DIR}/python/dropout_mpc/*.py)
    # Links to modules since removed go first.
    file(GLOB_RECURSE linked RELATIVE ${CMAKE_BINARY_DIR}/python/dropout_mpc ${CMAKE_BINARY_DIR}/python/dropout_mpc/*.py)
    foreach(py ${linked})
      if(NOT py IN_LIST DROPOUT_MPC_PY_SOURCES)
        file(REMOVE ${CMAKE_BINARY_DIR}/python/dropout_mpc/${py})
      endif()
    endforeach()
    foreach(py ${DROPOUT_MPC_PY_SOURCES})
      get_filename_component(dir ${CMAKE_BINARY_DIR}/python/dropout_mpc/${py} DIRECTORY)
      file(MAKE_DIRECTORY ${dir})
      file(CREATE_LINK ${PROJECT_SOURCE_DIR}/python/dropout_mpc/${py} ${CMAKE_BINARY_DIR}/python/dropout_mpc/${py}
           SYMBOLIC)
    endforeach()
    target_link_libraries(dropout_mpc_core PRIVATE dropout_mpc_lib)
    set(DROPOUT_MPC_PYTHON_BUILT ON)
    # cmake --install: the package where Debian's python3 looks under the prefix
    # (/usr/local/lib/python3.X/dist-packages for the default prefix).
    set(DROPOUT_MPC_PYTHON_INSTALL_DIR "lib/python3.${Python3_VERSION_MINOR}/dist-packages" CACHE STRING
        "Where cmake --install puts the Python package, under the prefix")
    install(TARGETS dropout_mpc_core LIBRARY DESTINATION ${DROPOUT_MPC_PYTHON_INSTALL_DIR}/dropout_mpc)
    install(DIRECTORY python/dropout_mpc DESTINATION ${DROPOUT_MPC_PYTHON_INSTALL_DIR} FILES_MATCHING PATTERN "*.py"
            PATTERN "__pycache__" EXCLUDE)
  else()
    message(STATUS "pybind11 or the Python headers not found: the Python package is not built "
                   "(scripts/setup.sh installs pybind11-dev and python3-dev)")
  endif()
endif()

if(DROPOUT_MPC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
