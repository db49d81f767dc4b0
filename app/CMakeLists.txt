# The single `mocap` binary: parsing, validation and wiring of the libraries.
add_executable(mocap
  calib_commands.cc
  capture_commands.cc
  calibrate_commands.cc
  commands.cc
  corpus_commands.cc
  export_commands.cc
  learn_commands.cc
  main.cc
  makehuman_commands.cc
  model_commands.cc
  physics_commands.cc
  render_commands.cc
  track_commands.cc
)
target_link_libraries(mocap PRIVATE mocap_tracking mocap_capture mocap_model mocap_core
                      mocap_warnings CLI11::CLI11)
target_compile_definitions(mocap PRIVATE
  MOCAP_VERSION="${PROJECT_VERSION}"
  MOCAP_DEFAULT_DATA_DIR="${MOCAP_DATA_DIR}"
  MOCAP_DEFAULT_CONFIG_DIR="${MOCAP_CONFIG_DIR}")
