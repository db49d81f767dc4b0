#include "tracking/export_bvh.h"

#include <vector>

#include "core/rigid_transform.h"
#include "model/retarget.h"
#include "model/skinning.h"

namespace mocap {

Eigen::Matrix3d YUpFromWorld() { return WorldFromYUp().transpose(); }

Eigen::Matrix3d YUpFromModel(const BodyModel& model) {
  const Eigen::Vector3d& up = model.Data().up_in_model;
  const Eigen::Vector3d& forward = model.Data().forward_in_model;
  Eigen::Matrix3d yup_from_model;
  yup_from_model.row(0) = up.cross(forward).transpose();
  yup_from_model.row(1) = up.transpose();
  yup_from_model.row(2) = forward.transpose();
  return yup_from_model;
}

BvhMotion BvhOfClip(const BodyModel& model, const PoseClip& clip) {
  clip.shape.CheckFor(model);
  const KinematicTree& tree = model.Tree();
  const int num_bones = model.NumBones();
  std::vector<RigidTransformd> model_from_bone_rest(num_bones);
  RestSkeleton(model, clip.shape.bone_lengths_m.data(), model_from_bone_rest.data());
  const Eigen::Matrix3d file_from_model = YUpFromModel(model);
  const Eigen::Matrix3d file_from_world = YUpFromWorld();

  // The hierarchy: joints depth-first so the written file keeps our joint order.
  BvhMotion motion;
  motion.frame_time_s = 1.0 / clip.fps;
  std::vector<int> joint_of_bone(num_bones, -1);
  std::vector<int> bone_of_joint;
  std::vector<int> stack = {tree.Root()};
  while (!stack.empty()) {
    const int bone = stack.back();
    stack.pop_back();
    BvhJoint joint;
    joint.name = tree.Name(bone);
    const int parent = tree.Parent(bone);
    joint.parent = parent < 0 ? -1 : joint_of_bone[parent];
    if (parent >= 0) {
      joint.offset = file_from_model * (model_from_bone_rest[bone].translation - model_from_bone_rest[parent].translation);
      joint.channels = {BvhChannel::kZrotation, BvhChannel::kXrotation, BvhChannel::kYrotation};
    } else {
      joint.channels = {BvhChannel::kXposition, BvhChannel::kYposition, BvhChannel::kZposition,
                        BvhChannel::kZrotation, BvhChannel::kXrotation, BvhChannel::kYrotation};
    }
    if (tree.Children(bone).empty()) {
      joint.has_end_site = true;
      joint.end_site_offset = file_from_model * (model.RestRotation(bone) *
                                                 Eigen::Vector3d(0, clip.shape.bone_lengths_m[bone], 0));
    }
    joint_of_bone[bone] = static_cast<int>(motion.joints.size());
    bone_of_joint.push_back(bone);
    motion.joints.push_back(joint);
    const std::vector<int>& children = tree.Children(bone);
    for (auto child = children.rbegin(); child != children.rend(); ++child) stack.push_back(*child);
  }

  // The frames: each joint's world rotation is its bone's skinning rotation in file axes.
  motion.values = Eigen::MatrixXd::Zero(static_cast<int>(clip.poses.size()), motion.NumChannels());
  std::vector<RigidTransformd> world_from_bone(num_bones);
  std::vector<Eigen::Matrix3d> file_from_joint(motion.joints.size());
  for (int frame = 0; frame < static_cast<int>(clip.poses.size()); ++frame) {
    const Pose& pose = clip.poses[frame];
    pose.CheckFor(model);
    ForwardKinematics(model, model_from_bone_rest.data(), pose.root_translation_m.data(), pose.root_rotation_rad.data(),
                      pose.bone_rotations_rad.data(), world_from_bone.data());
    if (frame > 0) motion.values.row(frame) = motion.values.row(frame - 1);  // continuity of the Euler angles
    for (size_t joint = 0; joint < motion.joints.size(); ++joint) {
      const int bone = bone_of_joint[joint];
      const Eigen::Matrix3d world_from_model_rest =
          (world_from_bone[bone].rotation * model_from_bone_rest[bone].rotation.conjugate()).toRotationMatrix();
      file_from_joint[joint] = file_from_world * world_from_model_rest * file_from_model.transpose();
      const int parent = motion.joints[joint].parent;
      const Eigen::Matrix3d parent_from_joint =
          parent < 0 ? file_from_joint[joint] : Eigen::Matrix3d(file_from_joint[parent].transpose() * file_from_joint[joint]);
      SetJointRotation(&motion, frame, static_cast<int>(joint), parent_from_joint);
      if (parent < 0) {
        motion.values.block<1, 3>(frame, motion.ChannelOffset(static_cast<int>(joint))) =
            (file_from_world * world_from_bone[bone].translation).transpose();
      }
    }
  }
  return motion;
}

}  // namespace mocap
