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
