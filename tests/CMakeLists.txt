find_package(GTest REQUIRED)
include(GoogleTest)

# The Python package the tests use: this build's; a build without it (the sanitizer build) uses
# the Release build's, build/python (scripts/build.sh), which scripts/test.sh builds first.
if(DROPOUT_MPC_PYTHON_BUILT)
  set(DMPC_TEST_PYTHON ${CMAKE_BINARY_DIR}/python)
else()
  set(DMPC_TEST_PYTHON ${PROJECT_SOURCE_DIR}/build/python)
endif()

file(GLOB_RECURSE DMPC_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cpp)
add_executable(dropout_mpc_tests ${DMPC_TEST_SOURCES})
target_include_directories(dropout_mpc_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dropout_mpc_tests PRIVATE dropout_mpc_lib GTest::gtest GTest::gtest_main)
target_compile_definitions(dropout_mpc_tests PRIVATE
  DMPC_EXE="$<TARGET_FILE:dropout_mpc>"
  DMPC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  DMPC_TEST_PYTHON="${DMPC_TEST_PYTHON}")
add_dependencies(dropout_mpc_tests dropout_mpc)
gtest_discover_tests(dropout_mpc_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

# PyTorch interop: runs where python3-torch is installed, skipped (exit 77) elsewhere.
add_test(NAME torch_interop
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/torch/test_torch_interop.py
                 $<TARGET_FILE:dropout_mpc> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/torch_interop)
set_tests_properties(torch_interop PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 ENVIRONMENT "DMPC_PYTHON=${DMPC_TEST_PYTHON}")

# The Python package (python/dropout_mpc) against the CLI, with pytest: where it is built.
if(DROPOUT_MPC_PYTHON_BUILT)
  # Two CTest tests, so that they run side by side: the package's tests, and the scripts end to end.
  set(pytest_env "PYTHONPATH=${DMPC_TEST_PYTHON};DMPC_EXE=$<TARGET_FILE:dropout_mpc>;DMPC_BUILD=${CMAKE_BINARY_DIR}")
  add_test(NAME python_package
           COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider --junitxml=${CMAKE_BINARY_DIR}/pytest_package.xml
                   --ignore=${CMAKE_CURRENT_SOURCE_DIR}/python/test_scripts.py ${CMAKE_CURRENT_SOURCE_DIR}/python)
  # The scripts end to end in two halves (pytest -k: a list of tests and its complement, so none
  # is left out), side by side under ctest -j2: whole, they were the suite's longest test (about
  # 3 min on one core, while the other core ran out of C++ tests after 1.5 min).
  set(scripts_half "byte_identity or convergence_sh or real_robot_sh or zoo_sh or plant_identification_sh"
                   " or layout_step_time or calibration_study or study_overfit")
  string(CONCAT scripts_half ${scripts_half})
  foreach(half 1 2)
    if(half EQUAL 1)
      set(select "${scripts_half}")
    else()
      set(select "not (${scripts_half})")
    endif()
    add_test(NAME python_scripts_${half}
             COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider -k "${select}"
                     --junitxml=${CMAKE_BINARY_DIR}/pytest_scripts_${half}.xml ${CMAKE_CURRENT_SOURCE_DIR}/python/test_scripts.py)
  endforeach()
  set_tests_properties(python_package python_scripts_1 python_scripts_2 PROPERTIES TIMEOUT 900
                       WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} ENVIRONMENT "${pytest_env}")
  # The longest tests (about 1.5 min each) first, beside the C++ tests, not after them: ctest -j2
  # of a fresh build has no measured costs to order by.
  set_tests_properties(python_scripts_1 python_scripts_2 PROPERTIES COST 10000)
endif()
