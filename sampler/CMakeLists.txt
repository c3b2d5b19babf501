add_library(saa_sampler sampler.cc model.cc estimate.cc)
add_library(saa::sampler ALIAS saa_sampler)
target_link_libraries(saa_sampler PUBLIC saa::engine PRIVATE saa_warnings)
target_link_libraries(saa_sampler PRIVATE Boost::headers)
