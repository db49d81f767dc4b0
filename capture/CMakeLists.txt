# mocap_capture: frame sources, synchronisation, calibration import, silhouettes, and the
# software rasteriser that draws meshes into images.
add_library(mocap_capture
  image_util.cc
  mesh_render.cc
)
target_link_libraries(mocap_capture
  PUBLIC mocap_model opencv_core opencv_imgproc opencv_imgcodecs
  PRIVATE mocap_warnings)
