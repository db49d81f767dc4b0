// The whole `mocap calibrate` pipeline on folders of board images or videos: per-camera
// intrinsics, extrinsics by bundle adjustment, the world frame, the rig checks, and the report
// (JSON, and a picture of the cameras and board poses seen from above with per-camera errors).
//
// Input layout: <intrinsics>/<camera>/ (images) or <intrinsics>/<camera>.<mp4|avi|mkv|mov>, the
// same for <extrinsics>, whose frames are synchronised across cameras (matched by position in
// name order, or by frame number of the videos).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "capture/bundle_adjustment.h"
#include "capture/calibrate.h"
#include "capture/world_frame.h"
#include "core/calibration.h"

namespace mocap {

// What to calibrate from, and how.
struct RigCalibrationOptions {
  BoardSpec board;
  // Folder with one image folder or video per camera for the intrinsics; empty takes the
  // intrinsics from `initial_calibration`.
  std::filesystem::path intrinsics_dir;
  // Existing calibration.toml whose intrinsics are used when intrinsics_dir is empty.
  std::filesystem::path initial_calibration;
  // Folder of synchronised views per camera for the extrinsics; empty calibrates intrinsics only
  // (the written poses are then identities, and the report says so).
  std::filesystem::path extrinsics_dir;
  // Name (as reported, e.g. the first camera's file name) or 0-based index of the extrinsic frame
  // in which the board lies on the floor, printed face up; it becomes the world (Z up).
  std::string floor_frame;
  // Surveyed points that fix the world instead (capture/world_frame.h format).
  std::filesystem::path world_points;
  FrameReadOptions read;
  BoardDetectionOptions detection;
  IntrinsicsOptions intrinsics;
  ExtrinsicsOptions extrinsics;
  RigCheckOptions checks;
  // Largest intrinsic RMS error (pixels) that passes.
  double max_intrinsics_rms_px = 1.0;
  bool Check() const;
};

// Everything the pipeline found.
struct RigCalibrationResult {
  // The board that was used.
  BoardSpec board;
  // The cameras in the world frame (posed ones only when extrinsics were calibrated).
  Calibration calibration;
  // Per camera of the intrinsic calibration (empty when intrinsics came from a file).
  std::vector<IntrinsicsResult> intrinsics;
  // Board detections of the extrinsic frames, and the adjusted rig; empty without extrinsics.
  RigBoardObservations observations;
  std::optional<RigSolution> initial;
  std::optional<RigSolution> adjusted;
  std::optional<WorldAlignment> alignment;
  // "floor board in frame ...", "surveyed points (file)", "reference camera <name>" or
  // "none (intrinsics only)".
  std::string world_source;
  // Up direction in the world frame; nullopt when not known (world is a camera frame).
  std::optional<Eigen::Vector3d> world_up;
  // The checks; intrinsic-error failures are in here too.
  RigCheckResult checks;
};

// Runs the pipeline. Throws InputError for input that cannot be calibrated at all (missing or
// unreadable folders, no camera, too few views, cameras that do not match, mixed image sizes);
// results that can be computed but fail the checks come back with checks.problems set.
RigCalibrationResult CalibrateRig(const RigCalibrationOptions& options);

// calibration.toml text of the result (core/calibration.h) with our bookkeeping added to its
// [metadata] section (readers ignore it there): world_source, world_up when known, checks_passed,
// and, when written despite failed checks, forced = true and the failed checks.
std::string RigCalibrationToml(const RigCalibrationResult& result, bool forced);

// The report: options, per camera intrinsics, RMS errors (px and mm), used and missed frames,
// the rig, the world, the checks and whether the result was forced.
nlohmann::json RigCalibrationReportJson(const RigCalibrationOptions& options, const RigCalibrationResult& result,
                                        bool forced);

// The cameras (with viewing directions and per-camera errors) and board poses seen from above,
// on a CV_8UC3 image of `size_px` x `size_px`.
cv::Mat DrawRigTopView(const RigCalibrationResult& result, int size_px = 900);

}  // namespace mocap
