add_library(saa_reports atomic_file.cc replay.cc)
add_library(saa::reports ALIAS saa_reports)
target_link_libraries(saa_reports PUBLIC saa::engine saa::avoiders nlohmann_json::nlohmann_json PRIVATE saa_warnings)
target_compile_definitions(saa_reports PRIVATE SAA_VERSION="${PROJECT_VERSION}")
