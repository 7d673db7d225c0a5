file(GLOB DIRCLUST_VALIDATE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(dirclust_validate ${DIRCLUST_VALIDATE_SOURCES})
add_library(dirclust::validate ALIAS dirclust_validate)
target_include_directories(dirclust_validate PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(dirclust_validate PUBLIC dirclust dirclust_importers dirclust_exporters
  PRIVATE nlohmann_json::nlohmann_json embree TBB::tbb $<BUILD_INTERFACE:dirclust_warnings>)
