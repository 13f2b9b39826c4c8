# Benchmarks (docs/performance.md): Google Benchmark kernels of the equations of motion and a
# whole-run harness. Run both, and the SciPy reference, with `make bench`.
find_package(benchmark 1.7 REQUIRED)

add_executable(bench_dynamics bench_dynamics.cpp)
target_link_libraries(bench_dynamics PRIVATE cranelab benchmark::benchmark fmt::fmt)
target_compile_options(bench_dynamics PRIVATE -Wall -Wextra -Wpedantic)

add_executable(bench_controllers bench_controllers.cpp)
target_link_libraries(bench_controllers PRIVATE cranelab benchmark::benchmark fmt::fmt)
target_compile_options(bench_controllers PRIVATE -Wall -Wextra -Wpedantic)

add_executable(whole_run whole_run.cpp)
target_link_libraries(whole_run PRIVATE cranelab fmt::fmt CLI11::CLI11)
target_compile_options(whole_run PRIVATE -Wall -Wextra -Wpedantic)

# Smoke tests only (a few milliseconds each), so the benchmarks cannot rot; they time nothing.
if(CRANELAB_BUILD_TESTS)
  add_test(NAME bench_dynamics_smoke
           COMMAND bench_dynamics --benchmark_min_time=0.0001 --benchmark_repetitions=1)
  add_test(NAME whole_run_smoke
           COMMAND whole_run --repeats 1 --rk4-step 0.01 ${PROJECT_SOURCE_DIR}/scenarios/rigid_free_swing.toml)
  add_test(NAME bench_controllers_smoke
           COMMAND bench_controllers ${PROJECT_SOURCE_DIR} --benchmark_min_time=0.0001)
  # The alternated two-build harness, here with one build as both.
  add_test(NAME ab_compare_smoke
           COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/bench/ab_compare.py $<TARGET_FILE:cranelab_cli>
                   $<TARGET_FILE:cranelab_cli> ${PROJECT_SOURCE_DIR}/scenarios/rigid_free_swing.toml --repeats 1)
  set_tests_properties(bench_dynamics_smoke whole_run_smoke bench_controllers_smoke ab_compare_smoke
                       PROPERTIES LABELS bench)
endif()

add_executable(sweep_throughput sweep_throughput.cpp)
target_link_libraries(sweep_throughput PRIVATE cranelab fmt::fmt CLI11::CLI11)
target_compile_options(sweep_throughput PRIVATE -Wall -Wextra -Wpedantic)
if(CRANELAB_BUILD_TESTS)
  add_test(NAME sweep_throughput_smoke
           COMMAND sweep_throughput --runs 3 --repeats 1 ${PROJECT_SOURCE_DIR}/scenarios/sweeps/asmc_payload.toml)
  set_tests_properties(sweep_throughput_smoke PROPERTIES LABELS bench)
endif()
