#include "core/camera.h"

#include <ceres/autodiff_cost_function.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

namespace mocap {
namespace {

// A camera with realistic (non-fisheye) lens distortion and a random pose looking at the origin
// region from 2 to 6 m away.
Camera RandomCamera(std::mt19937* random) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_real_distribution<double> focal_px(800.0, 2000.0);
  Camera camera;
  camera.name = "random";
  CameraIntrinsics& intrinsics = camera.intrinsics;
  intrinsics.width_px = 1920;
  intrinsics.height_px = 1080;
  intrinsics.fx = focal_px(*random);
  intrinsics.fy = intrinsics.fx * (1.0 + 0.02 * unit(*random));
  intrinsics.cx = 960.0 + 40.0 * unit(*random);
  intrinsics.cy = 540.0 + 40.0 * unit(*random);
  intrinsics.k1 = -0.075 + 0.175 * unit(*random);  // [-0.25, 0.1]
  intrinsics.k2 = 0.05 * unit(*random);
  intrinsics.p1 = 1e-3 * unit(*random);
  intrinsics.p2 = 1e-3 * unit(*random);
  intrinsics.k3 = 0.01 * unit(*random);
  // Any orientation (angle up to pi), origin of the world 2 to 6 m in front of the camera.
  Eigen::Vector3d axis_angle_rad(unit(*random), unit(*random), unit(*random));
  axis_angle_rad *= 3.14159265358979323846 / std::sqrt(3.0);
  const Eigen::Vector3d translation_m(0.5 * unit(*random), 0.5 * unit(*random),
                                      4.0 + 2.0 * unit(*random));
  camera.cam_from_world = RigidTransformd::FromAxisAngle(axis_angle_rad, translation_m);
  camera.cam_from_world_axis_angle_rad = axis_angle_rad;
  return camera;
}

// A world point in front of `camera` within its field of view (|x/z|, |y/z| < 0.5).
Eigen::Vector3d RandomPointInView(const Camera& camera, std::mt19937* random) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const double depth_m = 3.5 + 2.5 * unit(*random);
  const Eigen::Vector3d point_in_cam(0.5 * unit(*random) * depth_m, 0.5 * unit(*random) * depth_m,
                                     depth_m);
  return camera.cam_from_world.Inverse() * point_in_cam;
}

cv::Mat CameraMatrix(const CameraIntrinsics& intrinsics) {
  return (cv::Mat_<double>(3, 3) << intrinsics.fx, 0.0, intrinsics.cx, 0.0, intrinsics.fy,
          intrinsics.cy, 0.0, 0.0, 1.0);
}

cv::Mat DistortionCoefficients(const CameraIntrinsics& intrinsics) {
  return (cv::Mat_<double>(1, 5) << intrinsics.k1, intrinsics.k2, intrinsics.p1, intrinsics.p2,
          intrinsics.k3);
}

TEST(CameraTest, ProjectionAgreesWithOpenCv) {
  std::mt19937 random(20240611);
  constexpr int kNumCameras = 20;
  constexpr int kPointsPerCamera = 50;
  double max_difference_px = 0.0;
  for (int camera_index = 0; camera_index < kNumCameras; ++camera_index) {
    const Camera camera = RandomCamera(&random);
    std::vector<cv::Point3d> points_in_world;
    for (int i = 0; i < kPointsPerCamera; ++i) {
      const Eigen::Vector3d point = RandomPointInView(camera, &random);
      points_in_world.emplace_back(point.x(), point.y(), point.z());
    }
    const Eigen::Vector3d& axis_angle_rad = camera.cam_from_world_axis_angle_rad;
    const Eigen::Vector3d& translation_m = camera.cam_from_world.translation;
    const cv::Mat rvec = (cv::Mat_<double>(3, 1) << axis_angle_rad.x(), axis_angle_rad.y(),
                          axis_angle_rad.z());
    const cv::Mat tvec =
        (cv::Mat_<double>(3, 1) << translation_m.x(), translation_m.y(), translation_m.z());
    std::vector<cv::Point2d> points_in_image_opencv;
    cv::projectPoints(points_in_world, rvec, tvec, CameraMatrix(camera.intrinsics),
                      DistortionCoefficients(camera.intrinsics), points_in_image_opencv);
    for (int i = 0; i < kPointsPerCamera; ++i) {
      const cv::Point3d& point = points_in_world[i];
      const Eigen::Vector3d point_in_world(point.x, point.y, point.z);
      ASSERT_TRUE(IsInFront(camera, point_in_world));
      const Eigen::Vector2d point_in_image = ProjectWorldPoint(camera, point_in_world);
      const Eigen::Vector2d expected(points_in_image_opencv[i].x, points_in_image_opencv[i].y);
      max_difference_px = std::max(max_difference_px, (point_in_image - expected).norm());
      EXPECT_NEAR(point_in_image.x(), expected.x(), 1e-9) << "camera " << camera_index;
      EXPECT_NEAR(point_in_image.y(), expected.y(), 1e-9) << "camera " << camera_index;
    }
  }
  // Distinct rounding only (rotation matrix vs. quaternion, 1/z vs. division).
  EXPECT_LT(max_difference_px, 1e-9);
}

TEST(CameraTest, ProjectWithParametersEqualsProjectToImage) {
  std::mt19937 random(7);
  for (int i = 0; i < 100; ++i) {
    const Camera camera = RandomCamera(&random);
    const Eigen::Vector3d point_in_cam = camera.cam_from_world * RandomPointInView(camera, &random);
    const std::array<double, kNumIntrinsicParameters> params =
        IntrinsicParameters(camera.intrinsics);
    const Eigen::Vector2d from_struct = ProjectToImage(camera.intrinsics, point_in_cam);
    const Eigen::Vector2d from_params = ProjectWithParameters(params.data(), point_in_cam);
    EXPECT_NEAR(from_struct.x(), from_params.x(), 1e-9);
    EXPECT_NEAR(from_struct.y(), from_params.y(), 1e-9);
    const CameraIntrinsics round_trip = IntrinsicsFromParameters(
        params.data(), camera.intrinsics.width_px, camera.intrinsics.height_px);
    EXPECT_EQ(IntrinsicParameters(round_trip), params);
  }
}

TEST(CameraTest, ProjectThenBackProjectReturnsTheRay) {
  std::mt19937 random(12345);
  double max_ray_error = 0.0;
  for (int camera_index = 0; camera_index < 20; ++camera_index) {
    const Camera camera = RandomCamera(&random);
    const Eigen::Vector3d center_in_world = CameraCenterInWorld(camera);
    for (int i = 0; i < 50; ++i) {
      const Eigen::Vector3d point_in_world = RandomPointInView(camera, &random);
      const Eigen::Vector3d point_in_cam = camera.cam_from_world * point_in_world;
      const Eigen::Vector2d point_in_image = ProjectToImage(camera.intrinsics, point_in_cam);

      bool converged = false;
      const Eigen::Vector2d point_normalized =
          UndistortToNormalized(camera.intrinsics, point_in_image, &converged);
      EXPECT_TRUE(converged);
      EXPECT_NEAR(point_normalized.x(), point_in_cam.x() / point_in_cam.z(), 1e-9);
      EXPECT_NEAR(point_normalized.y(), point_in_cam.y() / point_in_cam.z(), 1e-9);

      const Eigen::Vector3d ray_in_cam = BackProjectRay(camera.intrinsics, point_in_image);
      EXPECT_NEAR(ray_in_cam.norm(), 1.0, 1e-12);
      const double ray_error = (ray_in_cam - point_in_cam.normalized()).norm();
      max_ray_error = std::max(max_ray_error, ray_error);
      EXPECT_LT(ray_error, 1e-9);

      // The world ray from the camera centre points at the world point.
      const Eigen::Vector3d ray_in_world = BackProjectRayInWorld(camera, point_in_image);
      EXPECT_LT((ray_in_world - (point_in_world - center_in_world).normalized()).norm(), 1e-9);
    }
  }
  // Gauss-Newton converges to rounding, far below the 1e-9 asked for.
  EXPECT_LT(max_ray_error, 1e-12);
}

TEST(CameraTest, UndistortWithoutDistortionIsThePinholeInverse) {
  CameraIntrinsics intrinsics;
  intrinsics.fx = 1000.0;
  intrinsics.fy = 1100.0;
  intrinsics.cx = 320.0;
  intrinsics.cy = 240.0;
  intrinsics.width_px = 640;
  intrinsics.height_px = 480;
  bool converged = false;
  const Eigen::Vector2d point_normalized =
      UndistortToNormalized(intrinsics, Eigen::Vector2d(820.0, 20.0), &converged);
  EXPECT_TRUE(converged);
  EXPECT_DOUBLE_EQ(point_normalized.x(), 0.5);
  EXPECT_DOUBLE_EQ(point_normalized.y(), -0.2);
}

TEST(CameraTest, UndistortReportsPixelsOutsideTheInvertibleRegion) {
  // With k1 = -0.5 the distorted radius r (1 - 0.5 r^2) never exceeds 0.544, so a pixel at a
  // normalized radius of 2 has no undistorted preimage.
  CameraIntrinsics intrinsics;
  intrinsics.fx = 1000.0;
  intrinsics.fy = 1000.0;
  intrinsics.k1 = -0.5;
  intrinsics.width_px = 640;
  intrinsics.height_px = 480;
  bool converged = true;
  const Eigen::Vector2d point_normalized =
      UndistortToNormalized(intrinsics, Eigen::Vector2d(2000.0, 0.0), &converged);
  EXPECT_FALSE(converged);
  EXPECT_TRUE(point_normalized.allFinite());
}

// Residual of ProjectWithParameters for autodiff: parameters are the 9 intrinsics and the point.
struct ProjectionWithIntrinsicsFunctor {
  template <typename T>
  bool operator()(const T* const intrinsic_params, const T* const point, T* residual) const {
    const Eigen::Matrix<T, 2, 1> point_in_image =
        ProjectWithParameters(intrinsic_params, Vector3<T>(point[0], point[1], point[2]));
    residual[0] = point_in_image(0);
    residual[1] = point_in_image(1);
    return true;
  }
};

// Residual of ProjectWorldPoint with constant intrinsics; parameters are the pose (axis-angle,
// translation) and the world point.
struct ProjectionWithPoseFunctor {
  CameraIntrinsics intrinsics;
  template <typename T>
  bool operator()(const T* const pose, const T* const point, T* residual) const {
    const RigidTransform<T> cam_from_world = RigidTransform<T>::FromAxisAngle(
        Vector3<T>(pose[0], pose[1], pose[2]), Vector3<T>(pose[3], pose[4], pose[5]));
    const Eigen::Matrix<T, 2, 1> point_in_image =
        ProjectWorldPoint(intrinsics, cam_from_world, Vector3<T>(point[0], point[1], point[2]));
    residual[0] = point_in_image(0);
    residual[1] = point_in_image(1);
    return true;
  }
};

// Compares the autodiff Jacobians of a two-block cost function with central differences.
// Step h = 1e-6 max(1, |x|): the truncation error (h^2 f''' / 6) is then below 1e-9 px per unit
// and the rounding error (eps |f| / h, f ~ 2000 px) about 2e-7 px per unit of the parameter, so
// a tolerance of 1e-5 max(1, |J|) leaves a wide margin yet catches any wrong derivative term
// (those are off by at least 1e-3 relative for these cameras).
template <int kBlock0, int kBlock1, typename Functor>
void ExpectJacobiansMatchFiniteDifferences(const Functor& functor, std::vector<double> block0,
                                           std::vector<double> block1) {
  ceres::AutoDiffCostFunction<Functor, 2, kBlock0, kBlock1> cost(new Functor(functor));
  double* parameters[2] = {block0.data(), block1.data()};
  double residual[2];
  double jacobian0[2 * kBlock0];
  double jacobian1[2 * kBlock1];
  double* jacobians[2] = {jacobian0, jacobian1};
  ASSERT_TRUE(cost.Evaluate(parameters, residual, jacobians));

  // The Jet's value part is the double computation.
  double residual_double[2];
  ASSERT_TRUE(functor(block0.data(), block1.data(), residual_double));
  EXPECT_NEAR(residual[0], residual_double[0], 1e-9);
  EXPECT_NEAR(residual[1], residual_double[1], 1e-9);

  const auto check_block = [&](std::vector<double>* block, const double* jacobian, int size) {
    for (int j = 0; j < size; ++j) {
      const double original = (*block)[j];
      const double step = 1e-6 * std::max(1.0, std::abs(original));
      double plus[2], minus[2];
      (*block)[j] = original + step;
      functor(block0.data(), block1.data(), plus);
      (*block)[j] = original - step;
      functor(block0.data(), block1.data(), minus);
      (*block)[j] = original;
      for (int r = 0; r < 2; ++r) {
        const double finite_difference = (plus[r] - minus[r]) / (2.0 * step);
        const double autodiff = jacobian[r * size + j];
        EXPECT_NEAR(autodiff, finite_difference, 1e-5 * std::max(1.0, std::abs(autodiff)))
            << "residual " << r << " parameter " << j;
      }
    }
  };
  check_block(&block0, jacobian0, kBlock0);
  check_block(&block1, jacobian1, kBlock1);
}

TEST(CameraTest, AutodiffOfProjectWithParametersMatchesFiniteDifferences) {
  std::mt19937 random(99);
  for (int i = 0; i < 10; ++i) {
    const Camera camera = RandomCamera(&random);
    const Eigen::Vector3d point_in_cam = camera.cam_from_world * RandomPointInView(camera, &random);
    const std::array<double, kNumIntrinsicParameters> params =
        IntrinsicParameters(camera.intrinsics);
    ExpectJacobiansMatchFiniteDifferences<kNumIntrinsicParameters, 3>(
        ProjectionWithIntrinsicsFunctor{}, std::vector<double>(params.begin(), params.end()),
        {point_in_cam.x(), point_in_cam.y(), point_in_cam.z()});
  }
}

TEST(CameraTest, AutodiffOfProjectWorldPointMatchesFiniteDifferences) {
  std::mt19937 random(100);
  for (int i = 0; i < 10; ++i) {
    const Camera camera = RandomCamera(&random);
    const Eigen::Vector3d point_in_world = RandomPointInView(camera, &random);
    const Eigen::Vector3d& axis_angle_rad = camera.cam_from_world_axis_angle_rad;
    const Eigen::Vector3d& translation_m = camera.cam_from_world.translation;
    ExpectJacobiansMatchFiniteDifferences<6, 3>(
        ProjectionWithPoseFunctor{camera.intrinsics},
        {axis_angle_rad.x(), axis_angle_rad.y(), axis_angle_rad.z(), translation_m.x(),
         translation_m.y(), translation_m.z()},
        {point_in_world.x(), point_in_world.y(), point_in_world.z()});
  }
}

TEST(CameraTest, CentreAndInFront) {
  std::mt19937 random(5);
  const Camera camera = RandomCamera(&random);
  const Eigen::Vector3d center_in_world = CameraCenterInWorld(camera);
  EXPECT_LT((camera.cam_from_world * center_in_world).norm(), 1e-12);
  // A point 1 m along the optical axis is in front, its mirror image behind.
  const Eigen::Vector3d ahead_in_world = camera.cam_from_world.Inverse() * Eigen::Vector3d(0, 0, 1);
  const Eigen::Vector3d behind_in_world =
      camera.cam_from_world.Inverse() * Eigen::Vector3d(0, 0, -1);
  EXPECT_TRUE(IsInFront(camera, ahead_in_world));
  EXPECT_FALSE(IsInFront(camera, behind_in_world));
  // The optical axis hits the principal point.
  const Eigen::Vector2d principal_point = ProjectWorldPoint(camera, ahead_in_world);
  EXPECT_NEAR(principal_point.x(), camera.intrinsics.cx, 1e-9);
  EXPECT_NEAR(principal_point.y(), camera.intrinsics.cy, 1e-9);
  EXPECT_TRUE(IsInImage(camera.intrinsics, principal_point));
  EXPECT_TRUE(IsInImage(camera.intrinsics, Eigen::Vector2d(-0.5, 1079.4)));
  EXPECT_FALSE(IsInImage(camera.intrinsics, Eigen::Vector2d(1919.5, 10.0)));
}

TEST(CameraTest, CheckRejectsBadIntrinsics) {
  std::mt19937 random(3);
  const Camera good = RandomCamera(&random);
  EXPECT_TRUE(good.intrinsics.Check());
  EXPECT_TRUE(good.Check());

  CameraIntrinsics zero_focal = good.intrinsics;
  zero_focal.fx = 0.0;
  EXPECT_FALSE(zero_focal.Check());
  CameraIntrinsics negative_focal = good.intrinsics;
  negative_focal.fy = -1000.0;
  EXPECT_FALSE(negative_focal.Check());
  CameraIntrinsics nan_focal = good.intrinsics;
  nan_focal.fx = std::nan("");
  EXPECT_FALSE(nan_focal.Check());
  CameraIntrinsics no_width = good.intrinsics;
  no_width.width_px = 0;
  EXPECT_FALSE(no_width.Check());
  CameraIntrinsics infinite_distortion = good.intrinsics;
  infinite_distortion.k3 = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(infinite_distortion.Check());

  Camera fisheye = good;
  fisheye.fisheye = true;
  EXPECT_FALSE(fisheye.Check());
  Camera bad_focal = good;
  bad_focal.intrinsics.fx = -1.0;
  EXPECT_FALSE(bad_focal.Check());
}

}  // namespace
}  // namespace mocap
