# mocap_tracking: the tracker (silhouette views, the per-frame pose fit, the sequence loop) and
# the scoring of tracks against ground truth, and the exports and pictures of a track (BVH, glTF,
# TRC, analysis JSON, overlay videos, plots).
add_library(mocap_tracking
  evaluation.cc
  export_bvh.cc
  export_gltf.cc
  export_track.cc
  export_trc.cc
  overlay.cc
  body_fitter.cc
  pose_fitter.cc
  silhouette_terms.cc
  silhouette_view.cc
  track_sequence.cc
  tracker.cc
  tracker_options.cc
  track_plots.cc
)
target_link_libraries(mocap_tracking
  PUBLIC mocap_capture Ceres::ceres nlohmann_json::nlohmann_json
  PRIVATE mocap_warnings TinyGLTF::TinyGLTF)
