file(GLOB DIRCLUST_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(dirclust_cli ${DIRCLUST_CLI_SOURCES})
set_target_properties(dirclust_cli PROPERTIES OUTPUT_NAME dirclust)
target_link_libraries(dirclust_cli PRIVATE dirclust dirclust_importers dirclust_exporters
  dirclust_validate CLI11::CLI11 nlohmann_json::nlohmann_json TBB::tbb dirclust_warnings)
# The commit `dirclust --version` and report.json name (cmake/version.cmake).
target_sources(dirclust_cli PRIVATE ${DIRCLUST_BUILD_COMMIT_SOURCE})
add_dependencies(dirclust_cli dirclust_build_commit)
