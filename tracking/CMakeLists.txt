# mocap_tracking: see DESIGN.md. Holds no code yet; its issue fills it in.
add_library(mocap_tracking INTERFACE)
target_link_libraries(mocap_tracking INTERFACE mocap_capture)
