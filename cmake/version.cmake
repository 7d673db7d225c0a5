# The version header dirclust/version.h (from the project version, at configure time) and
# the commit that `dirclust --version` and report.json name (from git, at every build: a
# custom target reruns cmake/build_commit.cmake, which rewrites its source only when the
# commit changes, so a build after a new commit never keeps the old one).
set(DIRCLUST_GENERATED_INCLUDE_DIR ${PROJECT_BINARY_DIR}/generated/include)
configure_file(${CMAKE_CURRENT_LIST_DIR}/version.h.in ${DIRCLUST_GENERATED_INCLUDE_DIR}/dirclust/version.h @ONLY)

find_package(Git QUIET)
set(DIRCLUST_BUILD_COMMIT_SOURCE ${PROJECT_BINARY_DIR}/generated/build_commit.cpp)
set(_dirclust_commit_command ${CMAKE_COMMAND} -DGIT=${GIT_EXECUTABLE} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
    -DOUT=${DIRCLUST_BUILD_COMMIT_SOURCE} -P ${CMAKE_CURRENT_LIST_DIR}/build_commit.cmake)
execute_process(COMMAND ${_dirclust_commit_command})
add_custom_target(dirclust_build_commit COMMAND ${_dirclust_commit_command}
  BYPRODUCTS ${DIRCLUST_BUILD_COMMIT_SOURCE} VERBATIM)
