// The pinhole camera with OpenCV's radial-tangential distortion, and its inverse.
//
// Projection is exactly cv::projectPoints with five coefficients (k1, k2, p1, p2, k3):
//   x = X / Z, y = Y / Z, r2 = x^2 + y^2, radial = 1 + k1 r2 + k2 r2^2 + k3 r2^3
//   x_d = x radial + 2 p1 x y + p2 (r2 + 2 x^2)
//   y_d = y radial + p1 (r2 + 2 y^2) + 2 p2 x y
//   u = fx x_d + cx, v = fy y_d + cy
// Pixel coordinates follow OpenCV: (0, 0) is the centre of the top-left pixel, u to the right,
// v down; the camera looks along +Z with +X right and +Y down.
//
// The projection functions are templated on the scalar so that Ceres can differentiate them,
// either with constant intrinsics (CameraIntrinsics) or with intrinsics being optimised
// (ProjectWithParameters, a plain T array).
#pragma once

#include <ceres/jet.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/rigid_transform.h"
#include "core/rotation.h"

namespace mocap {

// Number of entries of an intrinsic parameter array: fx fy cx cy k1 k2 p1 p2 k3.
inline constexpr int kNumIntrinsicParameters = 9;

// Focal lengths and principal point (pixels), OpenCV distortion coefficients and image size.
struct CameraIntrinsics {
  // Focal lengths in pixels.
  double fx = 0.0;
  double fy = 0.0;
  // Principal point in pixels (OpenCV convention: pixel centres at integer coordinates).
  double cx = 0.0;
  double cy = 0.0;
  // Radial (k1, k2, k3) and tangential (p1, p2) distortion coefficients; all 0 is no distortion.
  double k1 = 0.0;
  double k2 = 0.0;
  double p1 = 0.0;
  double p2 = 0.0;
  double k3 = 0.0;
  // Image size in pixels.
  int width_px = 0;
  int height_px = 0;

  // Logs each violated constraint (positive finite focal lengths and size, finite values) and
  // returns false if there was any.
  bool Check() const;
};

// One calibrated camera: intrinsics plus its pose in the world.
struct Camera {
  // Name of the camera; matches the video file or image folder of its recording.
  std::string name;
  // Key of the camera's section in calibration.toml ("cam_01"); empty means "cam_NN" by position.
  std::string section;
  // Projection from camera coordinates to pixels.
  CameraIntrinsics intrinsics;
  // World to camera transform, translation in metres.
  RigidTransformd cam_from_world;
  // The Rodrigues vector (radians) cam_from_world.rotation was made from when read from a file.
  // The writer writes it verbatim while it still encodes cam_from_world.rotation (to rounding),
  // which keeps read-then-write exact; after cam_from_world changes, the writer recomputes it.
  Eigen::Vector3d cam_from_world_axis_angle_rad = Eigen::Vector3d::Zero();
  // Fisheye (equidistant) lens model; not supported yet, always false for loaded cameras.
  bool fisheye = false;

  // Logs each violated constraint (intrinsics, unit rotation, finite translation, not fisheye)
  // and returns false if there was any.
  bool Check() const;
};

// The intrinsics as a parameter array in the order fx fy cx cy k1 k2 p1 p2 k3.
inline std::array<double, kNumIntrinsicParameters> IntrinsicParameters(
    const CameraIntrinsics& intrinsics) {
  return {intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy, intrinsics.k1,
          intrinsics.k2, intrinsics.p1, intrinsics.p2, intrinsics.k3};
}

// Intrinsics from a parameter array (fx fy cx cy k1 k2 p1 p2 k3) and an image size in pixels.
inline CameraIntrinsics IntrinsicsFromParameters(const double* intrinsic_params, int width_px,
                                                 int height_px) {
  CameraIntrinsics intrinsics;
  intrinsics.fx = intrinsic_params[0];
  intrinsics.fy = intrinsic_params[1];
  intrinsics.cx = intrinsic_params[2];
  intrinsics.cy = intrinsic_params[3];
  intrinsics.k1 = intrinsic_params[4];
  intrinsics.k2 = intrinsic_params[5];
  intrinsics.p1 = intrinsic_params[6];
  intrinsics.p2 = intrinsic_params[7];
  intrinsics.k3 = intrinsic_params[8];
  intrinsics.width_px = width_px;
  intrinsics.height_px = height_px;
  return intrinsics;
}

namespace internal {

// The distortion formula with coefficients of scalar type `Param` (double, or T when the
// intrinsics are optimised) applied to a normalized point of scalar type T.
template <typename T, typename Param>
Eigen::Matrix<T, 2, 1> Distort(const Param& k1, const Param& k2, const Param& p1, const Param& p2,
                               const Param& k3, const Eigen::Matrix<T, 2, 1>& point_normalized) {
  const T& x = point_normalized(0);
  const T& y = point_normalized(1);
  const T x2 = x * x;
  const T y2 = y * y;
  const T xy = x * y;
  const T r2 = x2 + y2;
  // Evaluated in the order of OpenCV's cvProjectPoints2 so that the results agree to rounding.
  const T radial = T(1.0) + k1 * r2 + k2 * (r2 * r2) + k3 * (r2 * r2 * r2);
  Eigen::Matrix<T, 2, 1> distorted;
  distorted(0) = x * radial + T(2.0) * p1 * xy + p2 * (r2 + T(2.0) * x2);
  distorted(1) = y * radial + p1 * (r2 + T(2.0) * y2) + T(2.0) * p2 * xy;
  return distorted;
}

}  // namespace internal

// Applies the lens distortion to a normalized image point (x/z, y/z); result still normalized.
template <typename T>
Eigen::Matrix<T, 2, 1> DistortNormalized(const CameraIntrinsics& intrinsics,
                                         const Eigen::Matrix<T, 2, 1>& point_normalized) {
  return internal::Distort(intrinsics.k1, intrinsics.k2, intrinsics.p1, intrinsics.p2,
                           intrinsics.k3, point_normalized);
}

// Pixel coordinates of a point in camera coordinates. The point must be in front of the camera
// (z > 0, see IsInFront); other points give meaningless pixels.
template <typename T>
Eigen::Matrix<T, 2, 1> ProjectToImage(const CameraIntrinsics& intrinsics,
                                      const Vector3<T>& point_in_cam) {
  const Eigen::Matrix<T, 2, 1> point_normalized(point_in_cam(0) / point_in_cam(2),
                                                point_in_cam(1) / point_in_cam(2));
  const Eigen::Matrix<T, 2, 1> distorted = DistortNormalized(intrinsics, point_normalized);
  return Eigen::Matrix<T, 2, 1>(intrinsics.fx * distorted(0) + intrinsics.cx,
                                intrinsics.fy * distorted(1) + intrinsics.cy);
}

// Like ProjectToImage, with the intrinsics as a parameter array fx fy cx cy k1 k2 p1 p2 k3 of
// the same scalar type, so that Ceres can optimise them.
template <typename T>
Eigen::Matrix<T, 2, 1> ProjectWithParameters(const T* intrinsic_params,
                                             const Vector3<T>& point_in_cam) {
  const Eigen::Matrix<T, 2, 1> point_normalized(point_in_cam(0) / point_in_cam(2),
                                                point_in_cam(1) / point_in_cam(2));
  const Eigen::Matrix<T, 2, 1> distorted =
      internal::Distort(intrinsic_params[4], intrinsic_params[5], intrinsic_params[6],
                        intrinsic_params[7], intrinsic_params[8], point_normalized);
  return Eigen::Matrix<T, 2, 1>(intrinsic_params[0] * distorted(0) + intrinsic_params[2],
                                intrinsic_params[1] * distorted(1) + intrinsic_params[3]);
}

// Pixel coordinates of a world point seen by a camera with these intrinsics at pose
// cam_from_world (e.g. a pose being optimised). The point must be in front of the camera.
template <typename T>
Eigen::Matrix<T, 2, 1> ProjectWorldPoint(const CameraIntrinsics& intrinsics,
                                         const RigidTransform<T>& cam_from_world,
                                         const Vector3<T>& point_in_world) {
  return ProjectToImage(intrinsics, Vector3<T>(cam_from_world * point_in_world));
}

// Pixel coordinates of a world point seen by `camera`. The point must be in front of it.
inline Eigen::Vector2d ProjectWorldPoint(const Camera& camera,
                                         const Eigen::Vector3d& point_in_world) {
  return ProjectWorldPoint(camera.intrinsics, camera.cam_from_world, point_in_world);
}

// Options of the iterative undistortion.
struct UndistortOptions {
  // Most Gauss-Newton iterations; converging points need 3 to 6.
  int max_iterations = 50;
  // Converged when the distorted estimate is this close to the target (normalized units, times
  // max(1, |target|); 1e-14 is about 2e-11 px at a focal length of 2000 px).
  double tolerance_normalized = 1e-14;
};

// The undistorted normalized point (x/z, y/z) whose projection is `point_in_image` (pixels):
// Gauss-Newton on DistortNormalized, started at the distorted point, with step halving.
// `converged` (optional) is set to false where the distortion cannot be inverted to tolerance
// (far outside the calibrated field of view); the best estimate is returned then.
inline Eigen::Vector2d UndistortToNormalized(const CameraIntrinsics& intrinsics,
                                             const Eigen::Vector2d& point_in_image,
                                             bool* converged = nullptr,
                                             const UndistortOptions& options = {}) {
  using Jet2 = ceres::Jet<double, 2>;
  const Eigen::Vector2d target_normalized((point_in_image(0) - intrinsics.cx) / intrinsics.fx,
                                          (point_in_image(1) - intrinsics.cy) / intrinsics.fy);
  // Residual DistortNormalized(x) - target and its 2x2 Jacobian, by forward-mode autodiff.
  const auto residual_and_jacobian = [&](const Eigen::Vector2d& point_normalized,
                                         Eigen::Matrix2d* jacobian) {
    const Eigen::Matrix<Jet2, 2, 1> point_jet(Jet2(point_normalized(0), 0),
                                              Jet2(point_normalized(1), 1));
    const Eigen::Matrix<Jet2, 2, 1> distorted = DistortNormalized(intrinsics, point_jet);
    if (jacobian != nullptr) {
      jacobian->row(0) = distorted(0).v.transpose();
      jacobian->row(1) = distorted(1).v.transpose();
    }
    return Eigen::Vector2d(distorted(0).a - target_normalized(0),
                           distorted(1).a - target_normalized(1));
  };

  Eigen::Vector2d estimate = target_normalized;
  Eigen::Matrix2d jacobian;
  Eigen::Vector2d residual = residual_and_jacobian(estimate, &jacobian);
  // Relative to the target's size, since rounding limits the residual to about 1e-16 |x|.
  const double tolerance = options.tolerance_normalized * std::max(1.0, target_normalized.norm());
  bool is_converged = residual.norm() <= tolerance;
  for (int iteration = 0; iteration < options.max_iterations && !is_converged; ++iteration) {
    // Gauss-Newton step; a singular Jacobian means the estimate left the invertible region.
    const Eigen::FullPivLU<Eigen::Matrix2d> lu(jacobian);
    if (!lu.isInvertible()) break;
    const Eigen::Vector2d step = lu.solve(residual);
    if (!step.allFinite()) break;
    // A step below rounding of the estimate cannot improve it: that is convergence too.
    if (step.norm() <= 1e-16 * std::max(1.0, estimate.norm())) {
      is_converged = true;
      break;
    }
    // Halve the step until the residual decreases (it does at once near the solution).
    double step_scale = 1.0;
    Eigen::Vector2d candidate = estimate - step;
    Eigen::Vector2d candidate_residual = residual_and_jacobian(candidate, nullptr);
    while (!(candidate_residual.norm() < residual.norm()) && step_scale > 1e-6) {
      step_scale *= 0.5;
      candidate = estimate - step_scale * step;
      candidate_residual = residual_and_jacobian(candidate, nullptr);
    }
    if (!(candidate_residual.norm() < residual.norm())) break;
    estimate = candidate;
    residual = residual_and_jacobian(estimate, &jacobian);
    is_converged = residual.norm() <= tolerance;
  }
  if (converged != nullptr) *converged = is_converged;
  return estimate;
}

// Unit direction, in camera coordinates, of the ray through pixel `point_in_image`.
inline Eigen::Vector3d BackProjectRay(const CameraIntrinsics& intrinsics,
                                      const Eigen::Vector2d& point_in_image,
                                      bool* converged = nullptr) {
  const Eigen::Vector2d point_normalized =
      UndistortToNormalized(intrinsics, point_in_image, converged);
  return Eigen::Vector3d(point_normalized(0), point_normalized(1), 1.0).normalized();
}

// Unit direction, in world coordinates, of the ray from the camera centre through a pixel.
inline Eigen::Vector3d BackProjectRayInWorld(const Camera& camera,
                                             const Eigen::Vector2d& point_in_image,
                                             bool* converged = nullptr) {
  return camera.cam_from_world.rotation.conjugate() *
         BackProjectRay(camera.intrinsics, point_in_image, converged);
}

// Position of the camera's optical centre in world coordinates (metres).
inline Eigen::Vector3d CameraCenterInWorld(const Camera& camera) {
  return camera.cam_from_world.Inverse().translation;
}

// True when a point in camera coordinates lies in front of the camera (z > 0).
template <typename T>
bool IsInFront(const Vector3<T>& point_in_cam) {
  return point_in_cam(2) > T(0.0);
}

// True when a world point lies in front of `camera`.
inline bool IsInFront(const Camera& camera, const Eigen::Vector3d& point_in_world) {
  return IsInFront(Eigen::Vector3d(camera.cam_from_world * point_in_world));
}

// True when a pixel position lies on the image: [-0.5, width - 0.5) x [-0.5, height - 0.5),
// the area covered by the pixels whose centres are at integer coordinates.
inline bool IsInImage(const CameraIntrinsics& intrinsics, const Eigen::Vector2d& point_in_image) {
  return point_in_image(0) >= -0.5 && point_in_image(0) < intrinsics.width_px - 0.5 &&
         point_in_image(1) >= -0.5 && point_in_image(1) < intrinsics.height_px - 0.5;
}

inline bool CameraIntrinsics::Check() const {
  bool ok = true;
  if (!(std::isfinite(fx) && fx > 0.0) || !(std::isfinite(fy) && fy > 0.0)) {
    spdlog::error("camera intrinsics: focal lengths must be positive and finite, got fx={} fy={}",
                  fx, fy);
    ok = false;
  }
  if (!std::isfinite(cx) || !std::isfinite(cy)) {
    spdlog::error("camera intrinsics: principal point must be finite, got cx={} cy={}", cx, cy);
    ok = false;
  }
  if (!std::isfinite(k1) || !std::isfinite(k2) || !std::isfinite(p1) || !std::isfinite(p2) ||
      !std::isfinite(k3)) {
    spdlog::error("camera intrinsics: distortion coefficients must be finite");
    ok = false;
  }
  if (width_px <= 0 || height_px <= 0) {
    spdlog::error("camera intrinsics: image size must be positive, got {}x{} px", width_px,
                  height_px);
    ok = false;
  }
  return ok;
}

inline bool Camera::Check() const {
  bool ok = intrinsics.Check();
  if (!ok) spdlog::error("camera '{}': invalid intrinsics (above)", name);
  if (!cam_from_world.rotation.coeffs().allFinite() ||
      std::abs(cam_from_world.rotation.norm() - 1.0) > 1e-9) {
    spdlog::error("camera '{}': cam_from_world.rotation must be a unit quaternion", name);
    ok = false;
  }
  if (!cam_from_world.translation.allFinite()) {
    spdlog::error("camera '{}': cam_from_world.translation must be finite", name);
    ok = false;
  }
  if (fisheye) {
    spdlog::error("camera '{}': the fisheye model is not supported yet", name);
    ok = false;
  }
  return ok;
}

}  // namespace mocap
