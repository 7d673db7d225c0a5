# The core library: math, SH, scene model, hierarchy, solver. It knows no file format;
# Embree is its one engine dependency, behind visibility.h.
# The solver's parts live in src/hierarchy, src/links, src/refine and src/sweeps; their
# headers are included by path from src/ ("hierarchy/hierarchy.h").
file(GLOB_RECURSE DIRCLUST_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(dirclust ${DIRCLUST_CORE_SOURCES})
add_library(dirclust::dirclust ALIAS dirclust)
target_include_directories(dirclust PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<BUILD_INTERFACE:${DIRCLUST_GENERATED_INCLUDE_DIR}>
  $<INSTALL_INTERFACE:include>)
target_include_directories(dirclust PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(dirclust PRIVATE embree TBB::tbb $<BUILD_INTERFACE:dirclust_warnings>)
