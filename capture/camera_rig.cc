#include "capture/camera_rig.h"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <Eigen/Dense>

#include "core/log.h"
#include "core/rotation.h"

namespace mocap {

bool RingRigOptions::Check() const {
  bool ok = true;
  auto fail = [&ok](const char* what) {
    spdlog::error("ring rig: {}", what);
    ok = false;
  };
  if (num_cameras < 1) fail("at least one camera is needed");
  if (!(radius_m > 0)) fail("the radius must be positive");
  if (!std::isfinite(camera_height_m) || !std::isfinite(target_height_m)) fail("heights must be finite");
  if (width_px < 16 || height_px < 16) fail("images must be at least 16 x 16 pixels");
  if (!(horizontal_fov_deg > 1 && horizontal_fov_deg < 170)) fail("the field of view must be in (1, 170) degrees");
  return ok;
}

RigidTransformd LookAt(const Eigen::Vector3d& centre_m, const Eigen::Vector3d& target_m, const Eigen::Vector3d& up) {
  const Eigen::Vector3d forward = (target_m - centre_m).normalized();
  Eigen::Vector3d right = forward.cross(up);
  if (right.norm() < 1e-9) right = forward.unitOrthogonal();
  right.normalize();
  const Eigen::Vector3d down = forward.cross(right);
  // Rows of world_from_cam's rotation transposed: camera x right, y down, z forward.
  Eigen::Matrix3d cam_from_world_rotation;
  cam_from_world_rotation.row(0) = right.transpose();
  cam_from_world_rotation.row(1) = down.transpose();
  cam_from_world_rotation.row(2) = forward.transpose();
  return RigidTransformd::FromMatrix(cam_from_world_rotation, -cam_from_world_rotation * centre_m);
}

Calibration RingRig(const RingRigOptions& options) {
  if (!options.Check()) throw std::invalid_argument("RingRig: invalid options (see above)");
  Calibration calibration;
  const double focal = 0.5 * options.width_px / std::tan(0.5 * options.horizontal_fov_deg * M_PI / 180);
  for (int i = 0; i < options.num_cameras; ++i) {
    const double angle = 2 * M_PI * i / options.num_cameras;
    Camera camera;
    char name[16];
    std::snprintf(name, sizeof(name), "cam_%02d", i + 1);
    camera.name = name;
    camera.section = name;
    camera.intrinsics.fx = camera.intrinsics.fy = focal;
    camera.intrinsics.cx = 0.5 * (options.width_px - 1);
    camera.intrinsics.cy = 0.5 * (options.height_px - 1);
    camera.intrinsics.width_px = options.width_px;
    camera.intrinsics.height_px = options.height_px;
    const Eigen::Vector3d centre(options.radius_m * std::cos(angle), options.radius_m * std::sin(angle),
                                 options.camera_height_m);
    camera.cam_from_world = LookAt(centre, Eigen::Vector3d(0, 0, options.target_height_m), Eigen::Vector3d::UnitZ());
    camera.cam_from_world_axis_angle_rad = QuaternionToAxisAngle(camera.cam_from_world.rotation);
    calibration.cameras.push_back(camera);
  }
  return calibration;
}

namespace {

// Pixel centres at integers: a pixel x maps to (x + 0.5)·factor − 0.5.
void ScaleIntrinsics(double x_factor, double y_factor, CameraIntrinsics* k) {
  k->fx *= x_factor;
  k->fy *= y_factor;
  k->cx = (k->cx + 0.5) * x_factor - 0.5;
  k->cy = (k->cy + 0.5) * y_factor - 0.5;
}

}  // namespace

Camera ResizeCameraImage(const Camera& camera, int width_px, int height_px) {
  if (width_px <= 0 || height_px <= 0) throw std::invalid_argument("ResizeCameraImage: the size must be positive");
  Camera resized = camera;
  CameraIntrinsics& k = resized.intrinsics;
  ScaleIntrinsics(static_cast<double>(width_px) / k.width_px, static_cast<double>(height_px) / k.height_px, &k);
  k.width_px = width_px;
  k.height_px = height_px;
  return resized;
}

Calibration ScaleCalibration(const Calibration& calibration, double factor) {
  if (!(factor > 0) || !std::isfinite(factor)) throw std::invalid_argument("ScaleCalibration: the factor must be positive");
  Calibration scaled = calibration;
  for (Camera& camera : scaled.cameras) {
    CameraIntrinsics& k = camera.intrinsics;
    ScaleIntrinsics(factor, factor, &k);
    k.width_px = static_cast<int>(std::lround(k.width_px * factor));
    k.height_px = static_cast<int>(std::lround(k.height_px * factor));
  }
  return scaled;
}

Eigen::Vector3d ClosestPointToLines(const std::vector<Eigen::Vector3d>& origins,
                                    const std::vector<Eigen::Vector3d>& directions) {
  // Σ (I − d dᵀ)(p − o) = 0 over the lines through o along d.
  Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();
  Eigen::Vector3d right = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < origins.size(); ++i) {
    const Eigen::Matrix3d projector = Eigen::Matrix3d::Identity() - directions[i] * directions[i].transpose();
    normal += projector;
    right += projector * origins[i];
  }
  return Eigen::JacobiSVD<Eigen::Matrix3d>(normal, Eigen::ComputeFullU | Eigen::ComputeFullV).solve(right);
}

Eigen::Vector3d RigFocus(const Calibration& calibration) {
  std::vector<Eigen::Vector3d> centres, axes;
  for (const Camera& camera : calibration.cameras) {
    centres.push_back(CameraCenterInWorld(camera));
    axes.push_back(camera.cam_from_world.rotation.conjugate() * Eigen::Vector3d::UnitZ());
  }
  return ClosestPointToLines(centres, axes);
}

}  // namespace mocap
