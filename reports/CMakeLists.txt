add_library(saa_reports output_file.cc journal.cc report_reader.cc campaign.cc replay.cc statistics.cc)
add_library(saa::reports ALIAS saa_reports)
target_link_libraries(saa_reports PUBLIC saa::engine saa::avoiders saa::sampler nlohmann_json::nlohmann_json
  PRIVATE Boost::headers OpenMP::OpenMP_CXX saa_warnings)
target_compile_definitions(saa_reports PRIVATE SAA_VERSION="${PROJECT_VERSION}")
