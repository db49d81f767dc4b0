# mocap_model: the body model (skeleton, anthropometrics, shape, skinning), kinematics and
# skinning templated on the scalar, rigs, the model file, mesh I/O.
add_library(mocap_model
  body_model.cc
  body_state.cc
  dual_quaternion_skinning.cc
  bvh.cc
  joint_names.cc
  joint_regressor.cc
  learning.cc
  makehuman.cc
  makehuman_assets.cc
  makehuman_subject.cc
  mesh_io.cc
  model_io.cc
  pose_io.cc
  retarget.cc
  rig.cc
  scan_corpus.cc
  scan_fit.cc
  synthetic_body.cc
)
target_link_libraries(mocap_model
  PUBLIC mocap_core
  PRIVATE mocap_warnings OpenMeshCore ZLIB::ZLIB)
