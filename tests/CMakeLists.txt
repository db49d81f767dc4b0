find_package(GTest REQUIRED)
include(GoogleTest)

# mocap_add_test(<module> <name> LIBS ...): builds tests/<module>/<name>.cc and registers its
# cases as <module>/<name>.<case>, so `ctest -R core/` runs one module.
function(mocap_add_test module name)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  set(target ${module}_${name})
  add_executable(${target} ${module}/${name}.cc)
  target_link_libraries(${target} PRIVATE ${ARG_LIBS} mocap_warnings GTest::gtest_main GTest::gmock)
  target_compile_definitions(${target} PRIVATE
    MOCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    MOCAP_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${target} TEST_PREFIX "${module}/${name}." DISCOVERY_TIMEOUT 60)
endfunction()

mocap_add_test(core rotation_test LIBS mocap_core)
mocap_add_test(core camera_test LIBS mocap_core opencv_core opencv_calib3d)
mocap_add_test(core calibration_test LIBS mocap_core)
mocap_add_test(core kinematic_tree_test LIBS mocap_core)
mocap_add_test(core config_test LIBS mocap_core nlohmann_json::nlohmann_json)
mocap_add_test(core file_util_test LIBS mocap_core)
mocap_add_test(core worker_pool_test LIBS mocap_core)

mocap_add_test(model skinning_test LIBS mocap_model)
mocap_add_test(model synthetic_body_test LIBS mocap_model)
mocap_add_test(model model_io_test LIBS mocap_model)
mocap_add_test(model mesh_io_test LIBS mocap_model)
mocap_add_test(model rig_test LIBS mocap_model)
mocap_add_test(model pose_io_test LIBS mocap_model)
mocap_add_test(model makehuman_test LIBS mocap_model)
mocap_add_test(model bvh_test LIBS mocap_model)
mocap_add_test(model retarget_test LIBS mocap_model)
mocap_add_test(model scan_corpus_test LIBS mocap_model)
mocap_add_test(model scan_fit_test LIBS mocap_model)
mocap_add_test(model learning_test LIBS mocap_model)

mocap_add_test(capture sequence_render_test LIBS mocap_capture opencv_videoio)
mocap_add_test(capture frame_source_test LIBS mocap_capture)
mocap_add_test(capture silhouette_test LIBS mocap_capture)
mocap_add_test(capture calibration_import_test LIBS mocap_capture)
mocap_add_test(capture calibration_check_test LIBS mocap_capture)
mocap_add_test(capture calibrate_test LIBS mocap_capture)
mocap_add_test(capture bundle_adjustment_test LIBS mocap_capture)

mocap_add_test(tracking evaluation_test LIBS mocap_tracking)
mocap_add_test(tracking track_plots_test LIBS mocap_tracking)
mocap_add_test(tracking tracker_test LIBS mocap_tracking)
mocap_add_test(tracking track_bad_input_test LIBS mocap_tracking)
mocap_add_test(tracking track_live_test LIBS mocap_tracking opencv_videoio)
mocap_add_test(tracking body_fitter_test LIBS mocap_tracking)
mocap_add_test(tracking joint_fit_test LIBS mocap_tracking)
mocap_add_test(tracking inertia_test LIBS mocap_tracking)
mocap_add_test(tracking inverse_dynamics_test LIBS mocap_tracking)
mocap_add_test(tracking mjcf_export_test LIBS mocap_tracking mujoco::mujoco)
mocap_add_test(tracking contacts_test LIBS mocap_tracking)
mocap_add_test(tracking physics_prior_test LIBS mocap_tracking)
mocap_add_test(tracking physics_refiner_test LIBS mocap_tracking)
mocap_add_test(tracking refine_track_test LIBS mocap_tracking)
mocap_add_test(tracking export_test LIBS mocap_tracking TinyGLTF::TinyGLTF opencv_videoio)

mocap_add_test(e2e configs_test LIBS mocap_tracking)
mocap_add_test(e2e cli_test LIBS mocap_capture)
target_compile_definitions(e2e_cli_test PRIVATE MOCAP_BINARY="$<TARGET_FILE:mocap>")
add_dependencies(e2e_cli_test mocap)

# The evaluation scripts (Python, as scripts/ has them).
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME scripts/limb_directions_test
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/scripts/limb_directions_test.py
                   ${PROJECT_SOURCE_DIR}/scripts/limb_directions.py)
endif()
