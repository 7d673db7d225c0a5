file(GLOB DIRCLUST_EXPORTER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
find_package(ZLIB REQUIRED)  # PNG checksums (zlib1g-dev comes with libopenexr-dev)
add_library(dirclust_exporters ${DIRCLUST_EXPORTER_SOURCES})
add_library(dirclust::exporters ALIAS dirclust_exporters)
target_include_directories(dirclust_exporters PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(dirclust_exporters PUBLIC dirclust
  PRIVATE nlohmann_json::nlohmann_json OpenMeshCore OpenEXR::OpenEXR OpenColorIO::OpenColorIO
          embree TBB::tbb ZLIB::ZLIB $<BUILD_INTERFACE:dirclust_warnings>)
target_compile_definitions(dirclust_exporters PRIVATE
  DIRCLUST_OCIO_CONFIG_DIR="${CMAKE_SOURCE_DIR}/exporters/ocio")
