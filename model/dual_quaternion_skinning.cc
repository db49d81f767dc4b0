#include "model/dual_quaternion_skinning.h"

#include <stdexcept>

namespace mocap {
namespace {

// A unit dual quaternion q_r + ε q_d with q_d = ½ (0, t) q_r, as two 4-vectors (x, y, z, w).
struct DualQuaternion {
  Eigen::Vector4d real;
  Eigen::Vector4d dual;
};

DualQuaternion FromRigid(const RigidTransformd& transform) {
  const Eigen::Quaterniond& rotation = transform.rotation;
  const Eigen::Quaterniond translation(0, transform.translation.x(), transform.translation.y(),
                                       transform.translation.z());
  const Eigen::Quaterniond dual = translation * rotation;
  return {rotation.coeffs(), 0.5 * dual.coeffs()};
}

}  // namespace

Eigen::Matrix3Xd DualQuaternionSkinning(const Eigen::Matrix3Xd& rest_vertices,
                                        const std::vector<std::vector<std::pair<int, double>>>& weights,
                                        const std::vector<RigidTransformd>& bone_transforms) {
  if (static_cast<Eigen::Index>(weights.size()) != rest_vertices.cols()) {
    throw std::invalid_argument("DualQuaternionSkinning: one weight list per vertex expected");
  }
  std::vector<DualQuaternion> dual_quaternions;
  dual_quaternions.reserve(bone_transforms.size());
  for (const RigidTransformd& transform : bone_transforms) dual_quaternions.push_back(FromRigid(transform));

  Eigen::Matrix3Xd skinned(3, rest_vertices.cols());
  for (Eigen::Index v = 0; v < rest_vertices.cols(); ++v) {
    const auto& list = weights[static_cast<size_t>(v)];
    if (list.empty()) throw std::invalid_argument("DualQuaternionSkinning: a vertex has no weight");
    // Blend with every quaternion on the same hemisphere as the first (antipodality).
    const Eigen::Vector4d& pivot = dual_quaternions.at(list.front().first).real;
    Eigen::Vector4d real = Eigen::Vector4d::Zero();
    Eigen::Vector4d dual = Eigen::Vector4d::Zero();
    for (const auto& [bone, weight] : list) {
      const DualQuaternion& q = dual_quaternions.at(bone);
      const double sign = q.real.dot(pivot) < 0 ? -1.0 : 1.0;
      real += sign * weight * q.real;
      dual += sign * weight * q.dual;
    }
    const double norm = real.norm();
    real /= norm;
    dual /= norm;
    const Eigen::Quaterniond rotation(real[3], real[0], real[1], real[2]);
    // Translation t = 2 q_d q_r*.
    const Eigen::Quaterniond dual_quaternion(dual[3], dual[0], dual[1], dual[2]);
    const Eigen::Vector3d translation = 2.0 * (dual_quaternion * rotation.conjugate()).vec();
    skinned.col(v) = rotation * rest_vertices.col(v) + translation;
  }
  return skinned;
}

}  // namespace mocap
