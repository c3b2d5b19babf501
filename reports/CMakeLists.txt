# The commit saa is built from, refreshed at every build.
add_custom_target(saa_git_commit
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/git_commit.cc
          -P ${PROJECT_SOURCE_DIR}/cmake/GitCommit.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/git_commit.cc
  COMMENT "Reading the git commit")
add_library(saa_reports output_file.cc journal.cc merge.cc report_reader.cc config_doc.cc campaign.cc estimate.cc falsify.cc replay.cc statistics.cc
  versions.cc ${CMAKE_CURRENT_BINARY_DIR}/git_commit.cc)
add_dependencies(saa_reports saa_git_commit)
add_library(saa::reports ALIAS saa_reports)
target_link_libraries(saa_reports PUBLIC saa::engine saa::avoiders saa::sampler nlohmann_json::nlohmann_json
  PRIVATE Boost::headers OpenMP::OpenMP_CXX $<BUILD_INTERFACE:saa_warnings>)
target_sources(saa_reports PUBLIC FILE_SET HEADERS BASE_DIRS ${PROJECT_SOURCE_DIR}
  FILES campaign.h config_doc.h estimate.h falsify.h journal.h merge.h output_file.h replay.h report_reader.h statistics.h versions.h)
set_target_properties(saa_reports PROPERTIES EXPORT_NAME reports)
target_compile_definitions(saa_reports PRIVATE SAA_VERSION="${PROJECT_VERSION}")
