find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per suite; each links the library and GoogleTest.
function(cranelab_add_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE cranelab GTest::gtest GTest::gtest_main fmt::fmt)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

cranelab_add_test(test_integrators test_integrators.cpp)
cranelab_add_test(test_rigid_reduction test_rigid_reduction.cpp)
cranelab_add_test(test_scenario test_scenario.cpp)
cranelab_add_test(test_output_writer test_output_writer.cpp)

add_test(NAME cli_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh
         $<TARGET_FILE:cranelab_cli> ${PROJECT_SOURCE_DIR})
set_tests_properties(cli_test PROPERTIES TIMEOUT 300 ENVIRONMENT PYTHON=/usr/bin/python3)
