# Benchmarks (Google Benchmark): figures to read, never timed assertions.
find_package(benchmark REQUIRED)
add_executable(skinning_bench skinning_bench.cc)
target_link_libraries(skinning_bench PRIVATE mocap_model mocap_warnings benchmark::benchmark)
