find_package(GTest REQUIRED)
include(GoogleTest)

file(GLOB_RECURSE DMPC_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cpp)
add_executable(dropout_mpc_tests ${DMPC_TEST_SOURCES})
target_include_directories(dropout_mpc_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dropout_mpc_tests PRIVATE dropout_mpc_lib GTest::gtest GTest::gtest_main)
target_compile_definitions(dropout_mpc_tests PRIVATE
  DMPC_EXE="$<TARGET_FILE:dropout_mpc>"
  DMPC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(dropout_mpc_tests dropout_mpc)
gtest_discover_tests(dropout_mpc_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
