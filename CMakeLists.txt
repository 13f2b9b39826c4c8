cmake_minimum_required(VERSION 3.25)
project(cranelab VERSION 0.1.0 LANGUAGES CXX)

option(CRANELAB_BUILD_TESTS "Build the test suite" ON)
option(CRANELAB_BUILD_BENCHMARKS "Build the Google Benchmark kernels and the whole-run harness" ON)
option(CRANELAB_EIGEN_NAN_INIT "Initialise Eigen storage with NaN (debug aid: catches reads of unset entries)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(SUNDIALS 6.4 REQUIRED COMPONENTS cvodes arkode nvecserial sunmatrixdense sunlinsoldense)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(Threads REQUIRED)

add_library(cranelab
  src/ritz_basis.cpp
  src/crane_params.cpp
  src/crane_model.cpp
  src/dynamics_kernel.cpp
  src/rigid_reduction.cpp
  src/integrators/rk4.cpp
  src/integrators/dopri5.cpp
  src/integrators/rodas4.cpp
  src/integrators/difference_jacobian.cpp
  src/integrators/radau5.cpp
  src/integrators/dop853.cpp
  src/integrators/cvode_integrator.cpp
  src/integrators/arkode_integrator.cpp
  src/integrators/dense_lu.cpp
  src/integrators/dense_lu_solver.cpp
  src/integrators/compiled_serial_ops.cpp
  src/integrators/integrator_factory.cpp
  src/input_signal.cpp
  src/closed_loop_system.cpp
  src/simulator.cpp
  src/scenario.cpp
  src/toml_render.cpp
  src/scenario_run.cpp
  src/output_writer.cpp
  src/trajectory.cpp
)
# Controllers, analyses and sweeps: one source per law, command or part, picked up as they are added.
file(GLOB CRANELAB_LAW_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/src/controllers/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/analysis/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/src/sweep/*.cpp)
target_sources(cranelab PRIVATE ${CRANELAB_LAW_SOURCES})
add_library(cranelab::cranelab ALIAS cranelab)
target_include_directories(cranelab PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>)
target_compile_features(cranelab PUBLIC cxx_std_20)
# -Wmaybe-uninitialized: GCC 12 false positives inside Eigen's small products.
# -fno-semantic-interposition: the library is built position independent for the Python module;
# this keeps GCC inlining across its own functions as in a non-PIC build.
# -fno-math-errno: nothing reads errno, so sqrt is one instruction and sin/cos of one angle can
# merge; results are unchanged (errno is the only difference).
target_compile_options(cranelab PRIVATE -Wall -Wextra -Wpedantic -Wno-maybe-uninitialized -fno-semantic-interposition
                                        -fno-math-errno)
# toml++ is public: cranelab/scenario_table.h builds scenarios from parsed tables.
target_link_libraries(cranelab
  PUBLIC Eigen3::Eigen tomlplusplus::tomlplusplus
  PRIVATE SUNDIALS::cvodes SUNDIALS::arkode SUNDIALS::nvecserial SUNDIALS::sunmatrixdense SUNDIALS::sunlinsoldense
          fmt::fmt Threads::Threads quadmath)
if(CRANELAB_EIGEN_NAN_INIT)
  target_compile_definitions(cranelab PUBLIC EIGEN_INITIALIZE_MATRICES_BY_NAN)
endif()
configure_file(include/cranelab/version.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/cranelab/version.h @ONLY)

file(GLOB CRANELAB_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/app/*.cpp)
add_executable(cranelab_cli ${CRANELAB_CLI_SOURCES})
set_target_properties(cranelab_cli PROPERTIES OUTPUT_NAME cranelab)
target_link_libraries(cranelab_cli PRIVATE cranelab CLI11::CLI11 fmt::fmt tomlplusplus::tomlplusplus)
target_compile_options(cranelab_cli PRIVATE -Wall -Wextra -Wpedantic)
# Where `cranelab analyze` finds scripts/plot_analysis.py when run from the build tree.
target_compile_definitions(cranelab_cli PRIVATE CRANELAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

if(CRANELAB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CRANELAB_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
# The Python module `cranelab` (pybind11; docs/python.md).
option(CRANELAB_BUILD_PYTHON "Build the Python module cranelab (pybind11, Debian's /usr/bin/python3)" ON)
if(CRANELAB_BUILD_PYTHON)
  add_subdirectory(python)
endif()
# Bitwise the arithmetic of SUNDIALS' own vector operations: no fused multiply-add contraction,
# whatever -march a build adds (src/integrators/compiled_serial_ops.h).
set_source_files_properties(src/integrators/compiled_serial_ops.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
