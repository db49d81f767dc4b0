# mocap_capture: frame sources, synchronisation, calibration import, silhouettes, the software
# rasteriser that draws meshes into images, and synthetic sequences rendered with it.
add_library(mocap_capture
  background_model.cc
  board_detection.cc
  board_render.cc
  bundle_adjustment.cc
  calibrate.cc
  calibration_check.cc
  calibration_import.cc
  camera_rig.cc
  contact_sheet.cc
  frame_source.cc
  image_util.cc
  mask_noise.cc
  plot.cc
  recording.cc
  rig_calibration.cc
  mesh_render.cc
  multi_camera_reader.cc
  sequence.cc
  sequence_render.cc
  frame_silhouettes.cc
  sequence_silhouettes.cc
  silhouette.cc
  visual_hull.cc
  world_frame.cc
)
target_link_libraries(mocap_capture
  PUBLIC mocap_model opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio opencv_video opencv_calib3d
         opencv_aruco
  PRIVATE mocap_warnings LibXml2::LibXml2)
