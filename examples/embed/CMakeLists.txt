# Using an installed dirclust from another CMake project:
#
#   cmake -S examples/embed -B build-embed -DCMAKE_PREFIX_PATH=<dirclust's install prefix>
#   cmake --build build-embed && build-embed/embed
#
# `embed` needs only the core library; `embed_files` (built when the importers, exporters
# and validate components were installed) reads a scene file and writes faces.csv.
cmake_minimum_required(VERSION 3.20)
project(dirclust_embed LANGUAGES CXX)

find_package(dirclust CONFIG REQUIRED OPTIONAL_COMPONENTS importers exporters validate)

add_executable(embed embed.cpp)
target_link_libraries(embed PRIVATE dirclust::dirclust)

if(TARGET dirclust::importers AND TARGET dirclust::exporters AND TARGET dirclust::validate)
  add_executable(embed_files embed_files.cpp)
  target_link_libraries(embed_files PRIVATE dirclust::importers dirclust::exporters dirclust::validate)
endif()
