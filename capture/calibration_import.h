// Import of calibrations made by other tools into our Calibration (exported as calibration.toml,
// see core/calibration.h):
//
// EasyMocap: intri.yml + extri.yml, OpenCV FileStorage YAML.
//   intri.yml: names (list of camera names), and per camera K_<name> (3x3), dist_<name> (1x5 or
//              1x4: k1 k2 p1 p2 [k3]), and H_<name> / W_<name> (image height / width, pixels)
//              where the tool wrote them.
//   extri.yml: per camera R_<name> (Rodrigues 3x1) and/or Rot_<name> (3x3), T_<name> (3x1,
//              metres); both world -> camera, as OpenCV. When both rotations are present they
//              must agree (1e-6); Rot is used.
//
// Qualisys: <file>.qca.txt (XML). Per <camera>: serial (our name), <fov_video> (the video image
// as a window of the sensor, inclusive pixel bounds), <transform> (pose), <intrinsic> (lens).
// How its numbers become ours (Pose2Sim's calib_qca_to_toml, which made the laboratory's
// Calib_qualisys.toml from the same numbers, does the same; see ImportQualisys):
//   - focal lengths and principal point are in sub-pixel units of 1/64 px on the sensor: divided
//     by 64, minus the fov_video left/top for the principal point;
//   - size = right - left + 1 by bottom - top + 1;
//   - the distortion coefficients are plain numbers (Pose2Sim divides them by 64 too: see
//     QualisysImportOptions);
//   - the transform is the camera position in the world (x, y, z, millimetres) and a rotation
//     matrix r11..r33 whose rows are the Qualisys camera axes in the world (camera_from_world),
//     with the Qualisys camera frame looking along -Z with +Y up. OpenCV's frame looks along +Z
//     with +Y down: a rotation by pi about X. Hence
//       cam_from_world.rotation    = diag(1, -1, -1) * R
//       cam_from_world.translation = -diag(1, -1, -1) * R * position_mm / 1000.
// Cameras whose model is not a video camera ("Miqus Video", "Miqus Video UnderWater", "none")
// are left out (marker-only cameras have no images), and the cameras are sorted by serial in
// natural order ("cam2" before "cam10"), both as Pose2Sim does. A viewrotation other than 0
// (portrait-mounted camera whose video is rotated) and a non-zero skew are rejected: no file
// at hand shows which way Qualisys rotates, so guessing would silently give wrong cameras.
//
// Every malformed input (unreadable file, malformed XML/YAML, a camera missing K or T, wrong
// matrix sizes, non-finite values, ...) is an InputError naming the file, the camera and what
// was wrong.
#pragma once

#include <filesystem>

#include "core/calibration.h"

namespace mocap {

// Options of the EasyMocap import.
struct EasyMocapImportOptions {
  // Image size used for cameras whose intri.yml has no W_/H_; 0 makes a missing size an error.
  int width_px_when_missing = 0;
  int height_px_when_missing = 0;
};

// Options of the Qualisys import.
struct QualisysImportOptions {
  // Divide the distortion coefficients by 64, like the intrinsics, as Pose2Sim's converters do
  // (calib_qca_to_toml divides, calib_toml_to_qca multiplies); true reproduces the laboratory's
  // Calib_qualisys.toml from the shipped Calib.qca.txt. Off by default: the coefficients are
  // plain numbers. Evidence: calibrating the four cameras from the recording's own checkerboard
  // images (mocap calibrate) gives k1 = -0.057, -0.052, -0.037, -0.049 and k2 = 0.157, 0.149,
  // 0.059, 0.135, the .qca's plain values (k1 about -0.047, k2 about 0.138), not the toml's
  // (k1 about -0.0007), which leaves 2 px of distortion on average and 7 px at the corners out.
  bool distortion_in_sub_pixel_units = false;
};

// Reads EasyMocap's intri.yml and extri.yml. Cameras in the order of intri.yml's `names`;
// sections cam_01, cam_02, ... by position.
Calibration ImportEasyMocap(const std::filesystem::path& intri_path,
                            const std::filesystem::path& extri_path,
                            const EasyMocapImportOptions& options = {});

// Reads a Qualisys .qca.txt calibration (see the file comment for the conversion).
Calibration ImportQualisys(const std::filesystem::path& path,
                           const QualisysImportOptions& options = {});

// Options of ImportCalibration: those of each format.
struct CalibrationImportOptions {
  EasyMocapImportOptions easymocap;
  QualisysImportOptions qualisys;
};

// Reads a calibration, choosing the format by the path: a folder holding intri.yml and
// extri.yml, or either of those files, is EasyMocap; a name ending in .qca.txt or .qca is
// Qualisys; .toml is our calibration.toml. Anything else is an InputError listing these.
Calibration ImportCalibration(const std::filesystem::path& path,
                              const CalibrationImportOptions& options = {});

}  // namespace mocap
