// A rigid transform (rotation then translation) named by the frames it maps between.
//
// Name variables target_from_source: `cam_from_world * point_in_world` is `point_in_cam`, and
// `cam_from_world * world_from_bone` is `cam_from_bone`. Templated on the scalar for Ceres.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/rotation.h"

namespace mocap {

template <typename T>
struct RigidTransform {
  // Rotation part, a unit quaternion.
  Eigen::Quaternion<T> rotation = Eigen::Quaternion<T>::Identity();
  // Translation part: the source frame's origin expressed in the target frame.
  Vector3<T> translation = Vector3<T>::Zero();

  RigidTransform() = default;
  RigidTransform(const Eigen::Quaternion<T>& rotation_in, const Vector3<T>& translation_in)
      : rotation(rotation_in), translation(translation_in) {}

  static RigidTransform Identity() { return RigidTransform(); }

  // From an axis-angle vector (radians) and a translation.
  static RigidTransform FromAxisAngle(const Vector3<T>& axis_angle_rad,
                                      const Vector3<T>& translation_in) {
    return RigidTransform(AxisAngleToQuaternion(axis_angle_rad), translation_in);
  }

  // From a rotation matrix and a translation.
  static RigidTransform FromMatrix(const Matrix3<T>& rotation_matrix,
                                   const Vector3<T>& translation_in) {
    return RigidTransform(Eigen::Quaternion<T>(rotation_matrix), translation_in);
  }

  Vector3<T> AxisAngle() const { return QuaternionToAxisAngle(rotation); }
  Matrix3<T> RotationMatrix() const { return rotation.toRotationMatrix(); }

  // The 3x4 matrix [R | t].
  Eigen::Matrix<T, 3, 4> ToMatrix3x4() const {
    Eigen::Matrix<T, 3, 4> matrix;
    matrix.template leftCols<3>() = RotationMatrix();
    matrix.col(3) = translation;
    return matrix;
  }

  // source_from_target.
  RigidTransform Inverse() const {
    const Eigen::Quaternion<T> inverse_rotation = rotation.conjugate();
    return RigidTransform(inverse_rotation, -(inverse_rotation * translation));
  }

  // Maps a point of the source frame into the target frame.
  Vector3<T> operator*(const Vector3<T>& point_in_source) const {
    return rotation * point_in_source + translation;
  }

  // Composition: (a_from_b * b_from_c) is a_from_c.
  RigidTransform operator*(const RigidTransform& other) const {
    return RigidTransform(rotation * other.rotation, rotation * other.translation + translation);
  }

  // The same transform in another scalar type (e.g. double to ceres::Jet).
  template <typename U>
  RigidTransform<U> Cast() const {
    return RigidTransform<U>(rotation.template cast<U>(), translation.template cast<U>());
  }
};

using RigidTransformd = RigidTransform<double>;

}  // namespace mocap
