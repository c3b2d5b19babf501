add_library(saa_engine
  avoidance.cc
  config.cc
  config_reader.cc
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
target_include_directories(saa_engine PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(saa_engine PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json Random123::Random123 PRIVATE saa_warnings)
