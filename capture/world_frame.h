// The world frame of a calibrated rig, so that Z is up: from a board laid flat on the floor
// (printed face up), or from surveyed 3D points and their image positions (a small JSON file).
// Also the checks that judge a calibrated rig before it is written (never skipped, always
// reported): cameras above the floor, a proper (unmirrored) world, every camera overlapping
// another, and reprojection errors under a threshold, naming the frames that exceed it.
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "capture/bundle_adjustment.h"
#include "core/calibration.h"

namespace mocap {

// world_from_rig for a board lying on the floor at pose rig_from_board: origin at its corner 0,
// X along its rows, Y along its columns mirrored into a right-handed frame, Z up out of the
// printed face (the board frame's z points into the board, see capture/board_detection.h).
RigidTransformd WorldFromFloorBoard(const RigidTransformd& rig_from_board);

// A surveyed point: its world position and where it appears in some cameras' images.
struct WorldPoint {
  std::string name;
  // Metres, in the world frame the calibration is to use (Z up).
  Eigen::Vector3d point_in_world = Eigen::Vector3d::Zero();
  // Pixel position per camera name.
  std::map<std::string, Eigen::Vector2d> point_in_image;
};

// Reads {"units": "m", "points": [{"name": "A", "world": [x, y, z], "image": {"cam01": [u, v],
// ...}}, ...]}. Throws InputError naming the file and the point of any problem.
std::vector<WorldPoint> ReadWorldPoints(const std::filesystem::path& path);

// The rigid transform from the rig frame onto the surveyed world.
struct WorldAlignment {
  RigidTransformd world_from_rig;
  // True when the surveyed points are a mirror image of the reconstruction: the best fit needs a
  // reflection, which no camera pose can express (the calibration must not be used).
  bool mirrored = false;
  // RMS distance (mm) of the triangulated points from their surveyed positions after the fit.
  double rms_mm = 0.0;
  // Points seen by at least two posed cameras.
  int points_used = 0;
};

// Triangulates each point seen by two or more of `cameras_in_rig` (cam_from_world is cam_from_rig
// here) and fits the rotation and translation onto the surveyed positions (Kabsch). nullopt when
// fewer than 3 points can be triangulated or they are collinear.
std::optional<WorldAlignment> AlignToWorldPoints(const std::vector<Camera>& cameras_in_rig,
                                                 const std::vector<WorldPoint>& points);

// Thresholds of the rig checks.
struct RigCheckOptions {
  // A camera whose RMS reprojection error exceeds this fails (pixels).
  double max_camera_rms_px = 1.0;
  // Frames above this RMS error (pixels) are named in the failure.
  double max_frame_rms_px = 2.0;
  bool Check() const;
};

// What the checks found; a calibration with problems is written only when forced.
struct RigCheckResult {
  // One sentence per problem, naming the cameras and frames involved.
  std::vector<std::string> problems;
  // Notes that do not fail the calibration (e.g. no floor known, so "above the floor" is not
  // decidable).
  std::vector<std::string> notes;
  bool Passed() const { return problems.empty(); }
};

// Checks a calibrated rig (`calibration` holds the posed cameras in the world frame, in the order
// of `observations` with unposed cameras left out). `world_has_floor`: the world's z = 0 is the
// floor with Z up (from a floor board or surveyed points). `alignment`: the surveyed-point fit,
// if one made the world.
RigCheckResult CheckRig(const Calibration& calibration, const BoardSpec& board, const RigBoardObservations& observations,
                        const RigSolution& solution, bool world_has_floor, const std::optional<WorldAlignment>& alignment,
                        const RigCheckOptions& options = {});

}  // namespace mocap
