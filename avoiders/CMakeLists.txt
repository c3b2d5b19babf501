add_library(saa_avoiders field.cc guidance.cc registry.cc)
add_library(saa::avoiders ALIAS saa_avoiders)
target_link_libraries(saa_avoiders PUBLIC saa::engine PRIVATE NLopt::nlopt saa_warnings)
