# mocap_capture: see DESIGN.md. Holds no code yet; its issue fills it in.
add_library(mocap_capture INTERFACE)
target_link_libraries(mocap_capture INTERFACE mocap_model)
