add_library(saa_sampler sampler.cc model.cc estimate.cc falsify.cc sweep.cc)
add_library(saa::sampler ALIAS saa_sampler)
target_link_libraries(saa_sampler PUBLIC saa::engine PRIVATE Boost::headers NLopt::nlopt OpenMP::OpenMP_CXX
  $<BUILD_INTERFACE:saa_warnings>)
target_sources(saa_sampler PUBLIC FILE_SET HEADERS BASE_DIRS ${PROJECT_SOURCE_DIR}
  FILES estimate.h falsify.h model.h sampler.h sweep.h)
set_target_properties(saa_sampler PROPERTIES EXPORT_NAME sampler)
