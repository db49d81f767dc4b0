# mocap_tracking: the tracker (its issue fills it in) and the scoring of tracks against ground
# truth.
add_library(mocap_tracking
  evaluation.cc
)
target_link_libraries(mocap_tracking
  PUBLIC mocap_capture nlohmann_json::nlohmann_json
  PRIVATE mocap_warnings)
