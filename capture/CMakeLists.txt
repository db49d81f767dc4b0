# mocap_capture: frame sources, synchronisation, calibration import, silhouettes, the software
# rasteriser that draws meshes into images, and synthetic sequences rendered with it.
add_library(mocap_capture
  board_detection.cc
  board_render.cc
  bundle_adjustment.cc
  calibrate.cc
  camera_rig.cc
  contact_sheet.cc
  image_util.cc
  mask_noise.cc
  plot.cc
  rig_calibration.cc
  mesh_render.cc
  sequence.cc
  sequence_render.cc
  world_frame.cc
)
target_link_libraries(mocap_capture
  PUBLIC mocap_model opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio opencv_calib3d opencv_aruco
  PRIVATE mocap_warnings)
