// A body pose: where the root is and how every bone is turned.
#pragma once

#include <Eigen/Core>

namespace mocap {

class BodyModel;

// The root transform plus one rotation per bone.
//
// root_translation_m is the world position of the root bone's head; root_rotation_rad turns the
// whole model (world_from_model, axis-angle). bone_rotations_rad.col(b) is bone b's rotation
// relative to its rest orientation, axis-angle in bone b's own rest frame (for the root this
// column is unused and kept at zero: root_rotation_rad turns it). All zero is the rest pose.
struct Pose {
  Eigen::Vector3d root_translation_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d root_rotation_rad = Eigen::Vector3d::Zero();
  Eigen::Matrix3Xd bone_rotations_rad;

  // The rest pose of `model` at the origin.
  static Pose Rest(const BodyModel& model);
  // Throws std::invalid_argument unless there is one finite rotation per bone of `model`.
  void CheckFor(const BodyModel& model) const;
};

}  // namespace mocap
