# mocap_tracking: the tracker (silhouette views, the per-frame pose fit, the sequence loop) and
# the scoring of tracks against ground truth, and the exports and pictures of a track (BVH, glTF,
# TRC, analysis JSON, overlay videos, plots), and the physics prior (inertia from the mesh,
# inverse dynamics, MJCF export, contacts).
add_library(mocap_tracking
  body_fitter.cc
  contacts.cc
  evaluation.cc
  export_bvh.cc
  export_gltf.cc
  export_track.cc
  export_trc.cc
  inertia.cc
  inverse_dynamics.cc
  joint_fit.cc
  mjcf_export.cc
  overlay.cc
  physics_options.cc
  physics_prior.cc
  physics_refiner.cc
  refine_track.cc
  pose_fitter.cc
  silhouette_terms.cc
  silhouette_view.cc
  track_live.cc
  track_sequence.cc
  track_writer.cc
  tracker.cc
  tracker_options.cc
  track_plots.cc
)
target_link_libraries(mocap_tracking
  PUBLIC mocap_capture Ceres::ceres nlohmann_json::nlohmann_json
  PRIVATE mocap_warnings TinyGLTF::TinyGLTF)
