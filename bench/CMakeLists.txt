# Benchmarks: Google Benchmark kernels (dirclust_bench) and the scene generator used by the
# size sweep (dirclust_make_scene). Not part of ctest.
file(GLOB _bench_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
if(_bench_srcs)
  add_executable(dirclust_bench ${_bench_srcs})
  target_link_libraries(dirclust_bench PRIVATE dirclust dirclust_importers benchmark::benchmark
    benchmark::benchmark_main dirclust_warnings)
endif()
add_executable(dirclust_make_scene make_scene.cpp)
