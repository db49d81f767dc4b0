// A multi-camera calibration and its file, calibration.toml (the Pose2Sim / Anipose layout):
//
//   [cam_01]                                  one section per camera, in file order
//   name = "cam01"                            matches the video / image folder name
//   size = [ 1088.0, 1920.0]                  width, height in pixels (integers accepted)
//   matrix = [ [ fx, 0.0, cx], [ 0.0, fy, cy], [ 0.0, 0.0, 1.0]]
//   distortions = [ k1, k2, p1, p2]           OpenCV model; a fifth value is k3
//   rotation = [ rx, ry, rz]                  Rodrigues vector (radians), world -> camera
//   translation = [ tx, ty, tz]               metres, world -> camera
//   fisheye = false                           optional; true is not supported yet
//
//   [metadata]                                optional
//   adjusted = false                          whether a bundle adjustment refined it
//   error = 0.0                               its reprojection error (pixels)
//
// Reading is strict: a missing key, an unknown key in a camera section (typos must not pass
// silently), a wrong type or length, a non-finite number, a skewed or non-pinhole matrix, a
// non-positive size or focal length, fisheye = true and a file without cameras are all
// InputErrors naming the file, the section, the key and what was expected. Unknown keys inside
// [metadata] are ignored: tools add their own bookkeeping there.
//
// Round trip: writing prints every double with the shortest text that reads back as the same
// double, and the rotation as the Rodrigues vector that was read (Camera::
// cam_from_world_axis_angle_rad), so read-write-read returns identical doubles.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/camera.h"

namespace mocap {

// The cameras of a rig and the bookkeeping of how they were calibrated.
struct Calibration {
  // The cameras, in file order.
  std::vector<Camera> cameras;
  // [metadata] adjusted: true when a bundle adjustment refined the calibration.
  bool adjusted = false;
  // [metadata] error: reprojection error of the calibration in pixels; 0 when unknown.
  double error = 0.0;

  // The camera called `name`, or nullptr when there is none.
  const Camera* Find(const std::string& name) const;
  // Mutable version of Find.
  Camera* Find(const std::string& name);

  // Logs each violated constraint (at least one camera, each camera's Check(), distinct names
  // and section keys) and returns false if there was any.
  bool Check() const;
};

// Reads calibration.toml; throws InputError naming the file, section and key of any problem.
// With `rejected_cameras`, a camera section with a problem (a NaN, a missing key, a bad size)
// is left out instead and its message appended there; the file must still parse and keep at
// least one camera.
Calibration ReadCalibrationToml(const std::filesystem::path& path,
                                std::vector<std::string>* rejected_cameras = nullptr);

// The calibration.toml text of a calibration. Throws std::invalid_argument when it does not
// pass Check() (e.g. duplicate section keys, non-finite values).
std::string CalibrationToTomlString(const Calibration& calibration);

// Writes calibration.toml atomically (temporary file, then rename). Sections are named by
// Camera::section, or "cam_NN" (1-based position) where that is empty. Throws
// std::invalid_argument as CalibrationToTomlString, InputError when the file cannot be written.
void WriteCalibrationToml(const Calibration& calibration, const std::filesystem::path& path);

}  // namespace mocap
