// A rig: which way each bone may turn (its degrees of freedom) and how far (its limits), read
// from a rig config (configs/rigs/*.json), and the map between a flat parameter vector (what an
// optimiser sees) and a Pose.
//
// Parameters: root translation (3, metres), root rotation (3, axis-angle), then per non-root
// bone in index order: 3 for a ball joint (axis-angle in the bone's rest frame), 1 for a hinge
// (angle about its axis), none for a fixed bone.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "model/body_model.h"
#include "model/pose.h"

namespace mocap {

enum class JointType { kBall, kHinge, kFixed };

// One bone's degrees of freedom and limits.
struct JointSpec {
  JointType type = JointType::kBall;
  // Hinge axis in the bone's rest frame (unit); used by kHinge only.
  Eigen::Vector3d hinge_axis = Eigen::Vector3d::UnitX();
  // Hinges only ("axis": "rest_bend" in a rig config): the axis is the one about which the rest
  // skeleton bends this bone away from its parent (normal to both bones' rest directions), found
  // by the Rig for its model. The config's limits then count from the bone lined up with its
  // parent (straight), positive further into the rest bend, and the Rig shifts them to angles
  // from the rest pose. A model's rest elbow may be bent by tens of degrees, so limits written
  // for a straight rest would keep its arms from straightening.
  bool axis_from_rest_bend = false;
  // The hinge angle (from the rest pose) at which the bone lines up with its parent: set by the
  // Rig for an axis from the rest bend, 0 otherwise.
  double straight_rad = 0;
  // Limits per parameter in radians: 3 for a ball (a box on the axis-angle components), 1 for a
  // hinge; empty means unlimited.
  std::vector<double> min_rad;
  std::vector<double> max_rad;
  // Ball joints only: the tracker keeps this joint's turn about its own bone (the y component)
  // near zero with a soft prior (TrackerOptions::twist_prior_weight). Silhouettes hardly see a
  // thigh or the spine twist, so without it the pelvis can turn away from the chest while the
  // thighs twist back.
  bool twist_prior = false;
  // Hinges only: the tracker keeps this joint near straight (straight_rad) with a soft prior
  // (TrackerOptions::bend_prior_weight). An elbow folded in front of the chest hides its forearm
  // inside the torso's silhouette, where it costs nothing, so without a pull the other way a
  // fit that loses an arm folds it there.
  bool bend_prior = false;
  // Hinges only: the angle the bend prior holds the joint near, from straight ("relaxed_deg");
  // a relaxed elbow is bent by some 20-30 degrees.
  double relaxed_rad = 0;

  int NumParameters() const;
  bool Check() const;  // logs each violated constraint and returns false
};

// A rig config as read: specs by bone name, and the spec of bones it does not name.
struct RigConfig {
  std::string description;
  JointSpec default_joint;
  std::map<std::string, JointSpec> joints;
  // The file it came from (for messages); empty when built in code.
  std::string source;
};

// Reads a rig config; throws InputError naming the file and key of any problem (unknown keys,
// bad types, a limit whose minimum exceeds its maximum, an unknown joint type).
RigConfig ReadRigConfig(const std::filesystem::path& path);

class Rig {
 public:
  // Resolves `config` against `model`'s bones; throws InputError when the config names a bone
  // the model does not have, or asks for the rest bend's axis where the rest skeleton is straight.
  Rig(const BodyModel& model, const RigConfig& config);

  int NumParameters() const { return num_parameters_; }
  const JointSpec& Joint(int bone) const { return joints_[bone]; }
  // Index of bone b's first parameter, -1 when it has none.
  int ParameterOffset(int bone) const { return offsets_[bone]; }

  // Expands parameters into root translation (3), root rotation (3) and bone rotations (3 per
  // bone, bone-major), as ForwardKinematics() takes them.
  template <typename T>
  void ExpandParameters(const T* parameters, T* root_translation_m, T* root_rotation_rad,
                        T* bone_rotations_rad) const {
    for (int i = 0; i < 3; ++i) {
      root_translation_m[i] = parameters[i];
      root_rotation_rad[i] = parameters[3 + i];
    }
    for (int bone = 0; bone < static_cast<int>(joints_.size()); ++bone) {
      T* rotation = bone_rotations_rad + 3 * bone;
      rotation[0] = rotation[1] = rotation[2] = T(0);
      const int offset = offsets_[bone];
      if (offset < 0) continue;
      const JointSpec& joint = joints_[bone];
      if (joint.type == JointType::kBall) {
        for (int i = 0; i < 3; ++i) rotation[i] = parameters[offset + i];
      } else {
        for (int i = 0; i < 3; ++i) rotation[i] = T(joint.hinge_axis[i]) * parameters[offset];
      }
    }
  }

  // The pose of a parameter vector.
  Pose ToPose(const Eigen::VectorXd& parameters) const;
  // The parameters closest to `pose` the rig allows: hinges keep the component of the rotation
  // along their axis, fixed bones drop theirs; values are clamped to the limits.
  Eigen::VectorXd FromPose(const Pose& pose) const;
  // Lower and upper bounds of every parameter (±infinity where unlimited).
  void Bounds(Eigen::VectorXd* lower, Eigen::VectorXd* upper) const;
  // Indices of the parameters the twist prior holds: the y component of every ball joint with
  // twist_prior.
  std::vector<int> TwistParameters() const;
  // Indices of the parameters the bend prior holds: the angle of every hinge with bend_prior.
  std::vector<int> BendParameters() const;
  // The parameters of the neutral pose the joint priors hold the joints near: the rest pose's
  // zeros, but straight_rad for every hinge whose axis comes from the rest bend.
  Eigen::VectorXd NeutralParameters() const;

 private:
  // Resolves a hinge's "rest_bend" axis against the model and shifts its limits (JointSpec).
  void SetAxisFromRestBend(const BodyModel& model, int bone, const RigConfig& config);

  std::vector<JointSpec> joints_;
  std::vector<int> offsets_;
  int root_ = 0;
  int num_parameters_ = 6;
};

}  // namespace mocap
