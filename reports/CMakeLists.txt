# What runs sum to: aggregates, statistics, the report documents and their one typed reader,
# merging, sweeps, the gate and compare verdicts, replays' summaries and the generated config reference.
add_library(saa_reports aggregate.cc failures.cc histogram.cc sensitivity.cc campaign.cc config_doc.cc estimate.cc falsify.cc merge.cc replay.cc report.cc
  statistics.cc sweep.cc text.cc verdict.cc)
add_library(saa::reports ALIAS saa_reports)
target_link_libraries(saa_reports PUBLIC saa::runner saa::sampler saa::engine nlohmann_json::nlohmann_json
  PRIVATE saa::avoiders Boost::headers $<BUILD_INTERFACE:saa_warnings>)
target_sources(saa_reports PUBLIC FILE_SET HEADERS BASE_DIRS ${PROJECT_SOURCE_DIR}
  FILES aggregate.h failures.h histogram.h sensitivity.h campaign.h config_doc.h estimate.h falsify.h merge.h replay.h report.h statistics.h sweep.h text.h verdict.h)
set_target_properties(saa_reports PROPERTIES EXPORT_NAME reports)
