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
cranelab_add_test(test_rodas4 test_rodas4.cpp)
cranelab_add_test(test_radau5 test_radau5.cpp)
target_include_directories(test_radau5 PRIVATE ${PROJECT_SOURCE_DIR}/src/integrators)
# The tableau is a private header of the library.
target_include_directories(test_rodas4 PRIVATE ${PROJECT_SOURCE_DIR}/src/integrators)
cranelab_add_test(test_dop853 test_dop853.cpp)
cranelab_add_test(test_orthonormal_basis test_orthonormal_basis.cpp)
target_include_directories(test_dop853 PRIVATE ${PROJECT_SOURCE_DIR}/src/integrators)
cranelab_add_test(test_rigid_reduction test_rigid_reduction.cpp)
target_include_directories(test_rigid_reduction PRIVATE ${PROJECT_SOURCE_DIR}/src)  # sin_cos.h
cranelab_add_test(test_trajectory test_trajectory.cpp)
cranelab_add_test(test_scenario test_scenario.cpp)
cranelab_add_test(test_output_writer test_output_writer.cpp)

add_test(NAME cli_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh
         $<TARGET_FILE:cranelab_cli> ${PROJECT_SOURCE_DIR})
set_tests_properties(cli_test PROPERTIES TIMEOUT 300 ENVIRONMENT PYTHON=/usr/bin/python3)

# Physical checks of every scenario (tests/check_scenarios.py): one test per scenarios/*.toml; a
# scenario without a registered check fails. Re-globbed at build time, so a new scenario is tested.
file(GLOB CRANELAB_SCENARIOS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/scenarios/*.toml
     ${PROJECT_SOURCE_DIR}/scenarios/thesis/*.toml)
foreach(scenario ${CRANELAB_SCENARIOS})
  get_filename_component(stem ${scenario} NAME_WLE)
  add_test(NAME scenario_${stem}
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_scenarios.py
                   --cli $<TARGET_FILE:cranelab_cli> --scenario ${scenario}
                   --out ${CMAKE_CURRENT_BINARY_DIR}/scenario_out/${stem})
  set_tests_properties(scenario_${stem} PROPERTIES TIMEOUT 300 LABELS scenario)
endforeach()
cranelab_add_test(test_energy test_energy.cpp)
cranelab_add_test(test_simulator test_simulator.cpp)
cranelab_add_test(test_closed_loop test_closed_loop.cpp)
# The closed-loop system (src/closed_loop_system.h) is a private header of the library.
target_include_directories(test_closed_loop PRIVATE ${PROJECT_SOURCE_DIR}/src)
cranelab_add_test(test_no_allocation test_no_allocation.cpp)
cranelab_add_test(test_thesis_errata test_thesis_errata.cpp thesis_appendix_a.cpp)
cranelab_add_test(test_lagrangian test_lagrangian.cpp reference_crane.cpp)
cranelab_add_test(test_model_limits test_model_limits.cpp reference_crane.cpp)

# Controller and analysis suites: every tests/{controllers,analysis}/test_*.cpp is one executable.
file(GLOB CRANELAB_LAW_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/controllers/test_*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/analysis/test_*.cpp)
foreach(test_source ${CRANELAB_LAW_TESTS})
  get_filename_component(test_name ${test_source} NAME_WE)
  cranelab_add_test(${test_name} ${test_source})
endforeach()
cranelab_add_test(test_arkode test_arkode.cpp)

# Sweeps: the design, pairing, threads, resuming, the summary (tests/sweep/); the CLI end to end.
file(GLOB CRANELAB_SWEEP_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sweep/test_*.cpp)
foreach(test_source ${CRANELAB_SWEEP_TESTS})
  get_filename_component(test_name ${test_source} NAME_WE)
  cranelab_add_test(${test_name} ${test_source})
  target_compile_definitions(${test_name} PRIVATE CRANELAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()

# The demo's figure scripts on synthetic runs (a fake CLI): every thesis figure and the index.
add_test(NAME plot_scripts COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_plot_scripts.py)
set_tests_properties(plot_scripts PROPERTIES TIMEOUT 900)

# `cranelab analyze` end to end: each command with --json, its keys and files, bad input.
add_test(NAME analyze_cli_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/analysis/analyze_cli_test.sh
         $<TARGET_FILE:cranelab_cli> ${PROJECT_SOURCE_DIR})
set_tests_properties(analyze_cli_test PROPERTIES TIMEOUT 600 ENVIRONMENT PYTHON=/usr/bin/python3)
add_test(NAME sweep_cli_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sweep/sweep_cli_test.sh
         $<TARGET_FILE:cranelab_cli> ${PROJECT_SOURCE_DIR})
set_tests_properties(sweep_cli_test PROPERTIES TIMEOUT 300)
cranelab_add_test(test_dense_lu_solver test_dense_lu_solver.cpp)
target_include_directories(test_dense_lu_solver PRIVATE ${PROJECT_SOURCE_DIR}/src/integrators)
target_link_libraries(test_dense_lu_solver PRIVATE SUNDIALS::nvecserial SUNDIALS::sunmatrixdense SUNDIALS::sunlinsoldense)
cranelab_add_test(test_compiled_serial_ops test_compiled_serial_ops.cpp)
target_include_directories(test_compiled_serial_ops PRIVATE ${PROJECT_SOURCE_DIR}/src/integrators)
target_link_libraries(test_compiled_serial_ops PRIVATE SUNDIALS::cvodes SUNDIALS::nvecserial SUNDIALS::sunmatrixdense SUNDIALS::sunlinsoldense)
