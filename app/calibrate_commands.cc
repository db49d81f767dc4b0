#include "app/calibrate_commands.h"

#include <cstdio>
#include <filesystem>
#include <memory>

#include "capture/image_util.h"
#include "capture/rig_calibration.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"

namespace mocap::app {

namespace fs = std::filesystem;

CommandRunner DefineCalibrate(CLI::App* command) {
  struct Options {
    RigCalibrationOptions calibration;
    std::string board = "checkerboard:4x7:0.060";
    std::string intrinsics, initial, extrinsics, world_points;
    std::string out, report, picture;
    bool force = false;
  };
  auto options = std::make_shared<Options>();
  RigCalibrationOptions& calibration = options->calibration;
  command->add_option("--intrinsics", options->intrinsics,
                      "Folder with one image folder or video per camera (its name is the camera's) for the intrinsics");
  command->add_option("--initial", options->initial, "Take the intrinsics from this calibration.toml instead");
  command->add_option("--extrinsics", options->extrinsics,
                      "Folder with synchronised views per camera (image folders or videos) of the board");
  command->add_option("--board", options->board,
                      "checkerboard:<rows>x<columns>:<square_m> (inner corners), "
                      "charuco:<rows>x<columns>:<square_m>:<marker_m>[:<dictionary>] (squares) or a board JSON file")
      ->capture_default_str();
  command->add_option("--floor-frame", calibration.floor_frame,
                      "Extrinsic frame (name as reported, or index) where the board lies on the floor: the world, Z up");
  command->add_option("--world-points", options->world_points,
                      "JSON of surveyed 3D points and their image positions that fix the world instead");
  command->add_option("--out", options->out, "calibration.toml to write")->required();
  command->add_option("--report", options->report, "Report JSON (default: <out>.report.json)");
  command->add_option("--picture", options->picture, "Top-view picture PNG (default: <out>.report.png)");
  command->add_flag("--force", options->force, "Write the calibration even when it fails the checks (marked so)");
  command->add_option("--video-step", calibration.read.video_step, "Of videos, search every N-th frame")
      ->capture_default_str();
  command->add_option("--max-views", calibration.intrinsics.max_views, "Intrinsics: most views used per camera")
      ->capture_default_str();
  command->add_flag("--k3", calibration.intrinsics.estimate_k3, "Intrinsics: estimate k3 too (needs many views)");
  command->add_option("--max-intrinsics-rms", calibration.max_intrinsics_rms_px,
                      "Intrinsics: largest RMS error that passes (px)")
      ->capture_default_str();
  command->add_option("--max-rms", calibration.checks.max_camera_rms_px,
                      "Extrinsics: largest per-camera RMS error that passes (px)")
      ->capture_default_str();
  command->add_option("--max-frame-rms", calibration.checks.max_frame_rms_px,
                      "Extrinsics: frames above this RMS error are named (px)")
      ->capture_default_str();
  command->add_option("--loss-scale", calibration.extrinsics.loss_scale_px, "Bundle adjustment Huber scale (px)")
      ->capture_default_str();
  command->add_option("--reference", calibration.extrinsics.reference_camera,
                      "Index (in name order) of the camera held fixed in the bundle adjustment")
      ->capture_default_str();
  command->footer(
      "Calibrates cameras from images or videos of a checkerboard or ChArUco board: intrinsics per camera (OpenCV model,\n"
      "RMS error), extrinsics by bundle adjustment of all cameras and board poses, a world frame from a\n"
      "board on the floor or surveyed points (Z up), and checks (cameras above the floor, no mirrored\n"
      "solution, every camera overlapping another, error thresholds). A calibration failing the checks\n"
      "is not written unless --force, and then marked so in its [metadata].\n"
      "Example: mocap calibrate --intrinsics data/pose2sim/calibration/intrinsics --board checkerboard:4x7:0.060 \\\n"
      "             --out out/calibration.toml\n"
      "         mocap calibrate --initial out/calibration.toml --extrinsics board_views --floor-frame 0 \\\n"
      "             --out out/rig.toml");
  return [options]() {
    RigCalibrationOptions& run_options = options->calibration;
    run_options.board = ParseBoardSpec(options->board);
    run_options.intrinsics_dir = options->intrinsics;
    run_options.initial_calibration = options->initial;
    run_options.extrinsics_dir = options->extrinsics;
    run_options.world_points = options->world_points;
    if (!options->intrinsics.empty() && !options->initial.empty()) {
      throw InputError("--intrinsics and --initial both give intrinsics; use one");
    }
    if (!run_options.Check()) throw InputError("calibrate: invalid options (see above)");

    const RigCalibrationResult result = CalibrateRig(run_options);
    const fs::path out = options->out;
    const fs::path report_path = options->report.empty() ? fs::path(out.string() + ".report.json") : fs::path(options->report);
    const fs::path picture_path =
        options->picture.empty() ? fs::path(out.string() + ".report.png") : fs::path(options->picture);

    // What was found, then the checks: problems always reported.
    for (const IntrinsicsResult& intrinsics : result.intrinsics) {
      std::string missed;
      for (const std::string& name : intrinsics.missed_frames) missed += " " + name;
      std::printf("%s: intrinsics from %zu views, RMS %.3f px, fx %.1f fy %.1f cx %.1f cy %.1f k1 %.4f k2 %.4f "
                  "p1 %.5f p2 %.5f; board not found in %zu frame(s)%s\n",
                  intrinsics.camera.c_str(), intrinsics.used_frames.size(), intrinsics.rms_px,
                  intrinsics.intrinsics.fx, intrinsics.intrinsics.fy, intrinsics.intrinsics.cx, intrinsics.intrinsics.cy,
                  intrinsics.intrinsics.k1, intrinsics.intrinsics.k2, intrinsics.intrinsics.p1, intrinsics.intrinsics.p2,
                  intrinsics.missed_frames.size(), missed.c_str());
    }
    if (result.adjusted) {
      for (size_t c = 0; c < result.observations.cameras.size(); ++c) {
        std::printf("%s: extrinsics RMS %.3f px (%.2f mm at the board), %d corners, worst frame %s\n",
                    result.observations.cameras[c].c_str(), result.adjusted->camera_rms_px[c],
                    result.adjusted->camera_rms_mm[c], result.adjusted->camera_corners[c],
                    result.adjusted->camera_worst_frame[c].c_str());
      }
    }
    std::printf("world: %s\n", result.world_source.c_str());
    for (const std::string& note : result.checks.notes) std::printf("note: %s\n", note.c_str());
    for (const std::string& problem : result.checks.problems) std::printf("CHECK FAILED: %s\n", problem.c_str());

    WriteFileAtomically(report_path, RigCalibrationReportJson(run_options, result, options->force).dump(1) + "\n");
    WritePng(DrawRigTopView(result), picture_path);
    spdlog::info("wrote {} and {}", report_path.string(), picture_path.string());
    if (!result.checks.Passed() && !options->force) {
      std::printf("%s not written: the calibration failed %zu check(s) (--force writes it, marked as failed)\n",
                  out.string().c_str(), result.checks.problems.size());
      return kExitFailure;
    }
    WriteFileAtomically(out, RigCalibrationToml(result, options->force));
    std::printf("wrote %s%s\n", out.string().c_str(), result.checks.Passed() ? "" : " (FORCED despite failed checks)");
    return kExitOk;
  };
}

}  // namespace mocap::app
