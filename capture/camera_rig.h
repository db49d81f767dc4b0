// Camera rigs for rendering and planning: a generated ring of cameras around a capture volume,
// a calibration scaled to another image size, and the point a rig looks at.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "core/calibration.h"

namespace mocap {

struct RingRigOptions {
  int num_cameras = 6;
  double radius_m = 4.0;
  // Height of the cameras and of the point they look at (the world is Z up, floor z = 0).
  double camera_height_m = 1.8;
  double target_height_m = 1.0;
  // Image size (portrait by default, as the Pose2Sim cameras) and horizontal field of view.
  int width_px = 540;
  int height_px = 960;
  double horizontal_fov_deg = 45.0;
  bool Check() const;  // logs each violated constraint and returns false
};

// N undistorted cameras evenly spaced on a circle around the Z axis, all looking at
// (0, 0, target_height), named cam_01 ... cam_NN.
Calibration RingRig(const RingRigOptions& options);

// The calibration for images scaled by `factor` (sizes rounded to whole pixels; focal lengths
// and principal points scaled so that a world point lands on the scaled pixel). Throws
// std::invalid_argument for a non-positive factor.
Calibration ScaleCalibration(const Calibration& calibration, double factor);

// The camera for its image resized to width_px × height_px, each axis by its own factor (the
// Pose2Sim recording's 1080-wide videos are its 1088-wide calibrated images scaled
// horizontally, not cropped: see data/pose2sim/README.md). Throws std::invalid_argument for a
// non-positive size.
Camera ResizeCameraImage(const Camera& camera, int width_px, int height_px);

// The point closest (least squares) to lines through `origins` along unit `directions`.
Eigen::Vector3d ClosestPointToLines(const std::vector<Eigen::Vector3d>& origins,
                                    const std::vector<Eigen::Vector3d>& directions);

// The point closest (least squares) to every camera's optical axis: where the rig looks.
Eigen::Vector3d RigFocus(const Calibration& calibration);

// cam_from_world of a camera at `centre_m` looking at `target_m`, image rows pointing down
// along −up as far as possible.
RigidTransformd LookAt(const Eigen::Vector3d& centre_m, const Eigen::Vector3d& target_m, const Eigen::Vector3d& up);

}  // namespace mocap
