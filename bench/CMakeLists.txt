# Benchmarks: Google Benchmark kernels (dirclust_bench) and the scene generator used by the
# size sweep (dirclust_make_scene). Not part of ctest. bench/run_all.sh runs everything.
file(GLOB _bench_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
if(_bench_srcs)
  add_executable(dirclust_bench ${_bench_srcs})
  # The kernels drive the solver's internals (detail::Impl in solver_impl.h) and build Embree
  # scenes directly for the ray-throughput ceiling.
  target_include_directories(dirclust_bench PRIVATE ${PROJECT_SOURCE_DIR}/libdirclust/src)
  target_compile_definitions(dirclust_bench PRIVATE DIRCLUST_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(dirclust_bench PRIVATE dirclust dirclust_importers embree TBB::tbb
    benchmark::benchmark benchmark::benchmark_main dirclust_warnings)
endif()
add_executable(dirclust_make_scene make_scene.cpp)
