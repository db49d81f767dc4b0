// Rotation conversions between axis-angle vectors, rotation matrices and quaternions.
//
// Everything is templated on the scalar so that Ceres can differentiate through it; the
// axis-angle maps use Ceres' implementations, which stay exact and differentiable at zero angle.
// Quaternions are Eigen::Quaternion everywhere (storage order x, y, z, w); Ceres' own w-first
// arrays never leave this file.
#pragma once

#include <ceres/rotation.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace mocap {

template <typename T>
using Vector3 = Eigen::Matrix<T, 3, 1>;
template <typename T>
using Matrix3 = Eigen::Matrix<T, 3, 3>;

// Rotation matrix of an axis-angle vector (axis times angle in radians).
template <typename T>
Matrix3<T> AxisAngleToMatrix(const Vector3<T>& axis_angle_rad) {
  Matrix3<T> rotation;
  ceres::AngleAxisToRotationMatrix(axis_angle_rad.data(),
                                   ceres::ColumnMajorAdapter3x3(rotation.data()));
  return rotation;
}

// Axis-angle vector (radians, angle in [0, pi]) of a rotation matrix.
template <typename T>
Vector3<T> MatrixToAxisAngle(const Matrix3<T>& rotation) {
  Vector3<T> axis_angle_rad;
  ceres::RotationMatrixToAngleAxis(ceres::ColumnMajorAdapter3x3(rotation.data()),
                                   axis_angle_rad.data());
  return axis_angle_rad;
}

// Unit quaternion of an axis-angle vector.
template <typename T>
Eigen::Quaternion<T> AxisAngleToQuaternion(const Vector3<T>& axis_angle_rad) {
  T w_first[4];
  ceres::AngleAxisToQuaternion(axis_angle_rad.data(), w_first);
  return Eigen::Quaternion<T>(w_first[0], w_first[1], w_first[2], w_first[3]);
}

// Axis-angle vector of a unit quaternion (either sign of the quaternion gives the same rotation).
template <typename T>
Vector3<T> QuaternionToAxisAngle(const Eigen::Quaternion<T>& rotation) {
  const T w_first[4] = {rotation.w(), rotation.x(), rotation.y(), rotation.z()};
  Vector3<T> axis_angle_rad;
  ceres::QuaternionToAngleAxis(w_first, axis_angle_rad.data());
  return axis_angle_rad;
}

// Rotates a point by an axis-angle vector without forming the matrix.
template <typename T>
Vector3<T> RotateByAxisAngle(const Vector3<T>& axis_angle_rad, const Vector3<T>& point) {
  Vector3<T> rotated;
  ceres::AngleAxisRotatePoint(axis_angle_rad.data(), point.data(), rotated.data());
  return rotated;
}

// Angle in radians of the rotation that takes `a` to `b`.
template <typename T>
T AngleBetween(const Eigen::Quaternion<T>& a, const Eigen::Quaternion<T>& b) {
  return a.angularDistance(b);
}

}  // namespace mocap
