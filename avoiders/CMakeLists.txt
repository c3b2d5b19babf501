add_library(saa_avoiders field.cc guidance.cc mpc.cc registry.cc velocity_limit.cc vo.cc)
add_library(saa::avoiders ALIAS saa_avoiders)
target_link_libraries(saa_avoiders PUBLIC saa::engine PRIVATE NLopt::nlopt PkgConfig::IPOPT saa_warnings)
