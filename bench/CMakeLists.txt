# Benchmarks (Google Benchmark): figures to read, never timed assertions.
find_package(benchmark REQUIRED)
add_executable(skinning_bench skinning_bench.cc)
target_link_libraries(skinning_bench PRIVATE mocap_model mocap_warnings benchmark::benchmark)
add_executable(render_bench render_bench.cc)
target_link_libraries(render_bench PRIVATE mocap_capture mocap_warnings benchmark::benchmark)
target_compile_definitions(render_bench PRIVATE MOCAP_DATA_DIR="${MOCAP_DATA_DIR}")
add_executable(silhouette_bench silhouette_bench.cc)
target_link_libraries(silhouette_bench PRIVATE mocap_capture mocap_warnings benchmark::benchmark)
target_compile_definitions(silhouette_bench PRIVATE MOCAP_DATA_DIR="${MOCAP_DATA_DIR}")
add_executable(tracker_bench tracker_bench.cc)
target_link_libraries(tracker_bench PRIVATE mocap_tracking mocap_warnings benchmark::benchmark)
target_compile_definitions(tracker_bench PRIVATE MOCAP_DATA_DIR="${MOCAP_DATA_DIR}"
  MOCAP_CONFIG_DIR="${PROJECT_SOURCE_DIR}/configs")
# Not a Google Benchmark: an evaluation that prints figures (bench/fit_floor.cc says which).
add_executable(fit_floor fit_floor.cc)
target_link_libraries(fit_floor PRIVATE mocap_tracking mocap_warnings CLI11::CLI11)
target_compile_definitions(fit_floor PRIVATE MOCAP_DATA_DIR="${MOCAP_DATA_DIR}" MOCAP_CONFIG_DIR="${PROJECT_SOURCE_DIR}/configs")
# Its tests, here since the program is built only with the benchmarks: it runs on two frames and
# prints its table; frames beyond the clip are refused by name.
if(MOCAP_BUILD_TESTS)
add_test(NAME bench/fit_floor_runs COMMAND fit_floor --frames 2)
set_tests_properties(bench/fit_floor_runs PROPERTIES PASS_REGULAR_EXPRESSION "MPJPE +[0-9]+\\.[0-9] +[0-9]+\\.[0-9]")
add_test(NAME bench/fit_floor_refuses_frames_beyond_the_clip COMMAND fit_floor --first 100000)
set_tests_properties(bench/fit_floor_refuses_frames_beyond_the_clip PROPERTIES PASS_REGULAR_EXPRESSION "fit_floor: frames 100000 to .*: the clip has [0-9]+")
endif()
