add_library(saa_engine
  avoidance.cc
  config.cc
  settings.cc
  controller.cc
  detection.cc
  evaluation.cc
  json_input.cc
  lidar.cc
  mixer.cc
  perception.cc
  pilot.cc
  rng.cc
  simulation.cc
  supervisor.cc
  tracker.cc
  vehicle.cc
  world.cc)
add_library(saa::engine ALIAS saa_engine)
# The public headers, installed under include/saa: every engine header is part of its API.
file(GLOB saa_engine_headers CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.h)
target_sources(saa_engine PUBLIC FILE_SET HEADERS BASE_DIRS ${PROJECT_SOURCE_DIR} FILES ${saa_engine_headers}
  PUBLIC FILE_SET generated_headers TYPE HEADERS BASE_DIRS ${PROJECT_BINARY_DIR}/include
  FILES ${PROJECT_BINARY_DIR}/include/engine/version.h)
target_link_libraries(saa_engine PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Random123::Random123
  PRIVATE $<BUILD_INTERFACE:saa_warnings>)
set_target_properties(saa_engine PROPERTIES EXPORT_NAME engine)
