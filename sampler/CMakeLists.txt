add_library(saa_sampler sampler.cc model.cc estimate.cc falsify.cc)
add_library(saa::sampler ALIAS saa_sampler)
target_link_libraries(saa_sampler PUBLIC saa::engine PRIVATE Boost::headers NLopt::nlopt OpenMP::OpenMP_CXX saa_warnings)
