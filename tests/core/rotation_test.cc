#include "core/rotation.h"

#include <random>

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include "core/rigid_transform.h"

namespace mocap {
namespace {

Eigen::Vector3d RandomAxisAngle(std::mt19937* random, double max_angle_rad) {
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> angle(0.0, max_angle_rad);
  return Eigen::Vector3d(normal(*random), normal(*random), normal(*random)).normalized() *
         angle(*random);
}

TEST(RotationTest, ConversionsAgreeWithEigenAngleAxis) {
  std::mt19937 random(1);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d axis_angle = RandomAxisAngle(&random, M_PI - 1e-3);
    const Eigen::Matrix3d expected =
        Eigen::AngleAxisd(axis_angle.norm(), axis_angle.normalized()).toRotationMatrix();
    EXPECT_LT((AxisAngleToMatrix(axis_angle) - expected).norm(), 1e-12);
    EXPECT_LT((AxisAngleToQuaternion(axis_angle).toRotationMatrix() - expected).norm(), 1e-12);
    EXPECT_LT((MatrixToAxisAngle(expected) - axis_angle).norm(), 1e-9);
    EXPECT_LT((QuaternionToAxisAngle(AxisAngleToQuaternion(axis_angle)) - axis_angle).norm(), 1e-12);
    const Eigen::Vector3d point(0.3, -1.2, 2.0);
    EXPECT_LT((RotateByAxisAngle(axis_angle, point) - expected * point).norm(), 1e-12);
  }
}

TEST(RotationTest, QuaternionsUseEigenOrder) {
  // A quarter turn about z: Eigen stores (x, y, z, w) = (0, 0, sin 45°, cos 45°).
  const Eigen::Quaterniond rotation = AxisAngleToQuaternion(Eigen::Vector3d(0, 0, M_PI / 2));
  EXPECT_NEAR(rotation.coeffs()[2], std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(rotation.coeffs()[3], std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(rotation.w(), std::sqrt(0.5), 1e-15);
}

TEST(RotationTest, DerivativeAtZeroAngleIsTheCrossProductMatrix) {
  // d(R(ω) p)/dω at ω = 0 is −[p]×; autodiff must get it right exactly at zero.
  using Jet = ceres::Jet<double, 3>;
  const Vector3<Jet> axis_angle(Jet(0.0, 0), Jet(0.0, 1), Jet(0.0, 2));
  const Eigen::Vector3d point(0.5, -0.25, 2.0);
  const Vector3<Jet> rotated = AxisAngleToMatrix(axis_angle) * point.cast<Jet>();
  Eigen::Matrix3d jacobian;
  for (int row = 0; row < 3; ++row) jacobian.row(row) = rotated[row].v.transpose();
  Eigen::Matrix3d expected;
  expected << 0, point.z(), -point.y(), -point.z(), 0, point.x(), point.y(), -point.x(), 0;
  EXPECT_LT((jacobian - expected).norm(), 1e-15);
}

TEST(RigidTransformTest, ComposeAndInvert) {
  std::mt19937 random(2);
  for (int i = 0; i < 100; ++i) {
    const RigidTransformd a_from_b = RigidTransformd::FromAxisAngle(
        RandomAxisAngle(&random, 3.0), Eigen::Vector3d(1.0, -2.0, 0.5) * (i % 7));
    const RigidTransformd b_from_c = RigidTransformd::FromAxisAngle(
        RandomAxisAngle(&random, 3.0), Eigen::Vector3d(-0.3, 0.2, 4.0));
    const Eigen::Vector3d point_in_c(0.1 * i, 1.0, -2.0);
    const RigidTransformd a_from_c = a_from_b * b_from_c;
    EXPECT_LT((a_from_c * point_in_c - a_from_b * (b_from_c * point_in_c)).norm(), 1e-12);
    EXPECT_LT((a_from_b.Inverse() * (a_from_b * point_in_c) - point_in_c).norm(), 1e-12);
    const Eigen::Matrix<double, 3, 4> matrix = a_from_c.ToMatrix3x4();
    EXPECT_LT((matrix.leftCols<3>() * point_in_c + matrix.col(3) - a_from_c * point_in_c).norm(),
              1e-12);
  }
}

}  // namespace
}  // namespace mocap
