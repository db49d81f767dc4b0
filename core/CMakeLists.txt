# mocap_core: math, geometry, camera model, kinematic tree, configuration, logging, progress.
add_library(mocap_core
  binary_container.cc
  calibration.cc
  config.cc
  error.cc
  file_util.cc
  kinematic_tree.cc
  log.cc
  progress.cc
  worker_pool.cc
)
target_include_directories(mocap_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(mocap_core
  PUBLIC Eigen3::Eigen Ceres::ceres spdlog::spdlog nlohmann_json::nlohmann_json
  PRIVATE mocap_warnings tomlplusplus::tomlplusplus)
