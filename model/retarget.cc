#include "model/retarget.h"

#include <algorithm>
#include <limits>

#include <Eigen/SVD>

#include "core/error.h"
#include "model/body_state.h"
#include "model/joint_names.h"
#include "model/skinning.h"

namespace mocap {
namespace {

// The rotation R minimising Σ |R a_i − b_i|² (Kabsch), proper (det +1).
Eigen::Matrix3d BestRotation(const std::vector<Eigen::Vector3d>& from, const std::vector<Eigen::Vector3d>& to) {
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < from.size(); ++i) covariance += to[i] * from[i].transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d correction = Eigen::Matrix3d::Identity();
  correction(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  return svd.matrixU() * correction * svd.matrixV().transpose();
}

// How far the lowest point of a skeleton lies below its root along `up`.
double LegLength(const Eigen::Vector3d& root, const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& up) {
  double lowest = root.dot(up);
  for (const Eigen::Vector3d& point : points) lowest = std::min(lowest, point.dot(up));
  return root.dot(up) - lowest;
}

}  // namespace

Eigen::Matrix3d WorldFromYUp() {
  Eigen::Matrix3d rotation;
  rotation << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  return rotation;
}

RetargetSkeleton RetargetSkeletonOf(const BodyModel& model, const BodyShape& shape) {
  RetargetSkeleton skeleton;
  std::vector<RigidTransformd> rest(model.NumBones());
  RestSkeleton(model, shape.bone_lengths_m.data(), rest.data());
  skeleton.bone_names = model.Tree().Names();
  skeleton.parents = model.Tree().Parents();
  skeleton.source_joints = skeleton.bone_names;
  // The hip offsets are rigid parts of the pelvis: aligning them with the source's (CMU's point
  // steeply down) would move the subject's hip joints 2-3 cm inwards and bend the pelvis skin.
  for (std::string& joint : skeleton.source_joints) {
    if (joint == "LHipJoint" || joint == "RHipJoint") joint.clear();
  }
  skeleton.heads_m.resize(3, model.NumBones());
  skeleton.tails_m.resize(3, model.NumBones());
  for (int bone = 0; bone < model.NumBones(); ++bone) {
    skeleton.heads_m.col(bone) = rest[bone].translation;
    skeleton.tails_m.col(bone) =
        rest[bone].translation + rest[bone].rotation * Eigen::Vector3d::UnitY() * shape.bone_lengths_m[bone];
  }
  return skeleton;
}

RetargetedMotion Retarget(const BvhMotion& source, const RetargetSkeleton& target,
                          const Eigen::Matrix3d& world_from_source) {
  const int num_bones = static_cast<int>(target.bone_names.size());
  const int num_joints = static_cast<int>(source.joints.size());
  std::vector<int> joint_of_bone(num_bones, -1);
  int root = -1;
  for (int bone = 0; bone < num_bones; ++bone) {
    if (target.parents[bone] < 0) root = bone;
    if (target.source_joints[bone].empty()) continue;
    const std::optional<int> joint = source.FindJoint(target.source_joints[bone]);
    if (!joint) throw InputError("retarget: the motion has no joint '" + target.source_joints[bone] + "'");
    joint_of_bone[bone] = *joint;
  }
  if (root < 0 || joint_of_bone[root] < 0) throw InputError("retarget: the target's root follows no source joint");

  // Source rest pose: offsets only.
  std::vector<Eigen::Vector3d> rest_positions(num_joints);
  std::vector<Eigen::Vector3d> rest_points;
  for (int j = 0; j < num_joints; ++j) {
    const int parent = source.joints[j].parent;
    rest_positions[j] = (parent < 0 ? Eigen::Vector3d::Zero() : rest_positions[parent]) + source.joints[j].offset;
    rest_points.push_back(rest_positions[j]);
    if (source.joints[j].has_end_site) rest_points.push_back(rest_positions[j] + source.joints[j].end_site_offset);
  }

  // The source bone direction of a target bone: towards the source joint of the target child at
  // its tail, else the joint's end site, else its first child away from it.
  auto source_direction = [&](int bone) -> Eigen::Vector3d {
    const int joint = joint_of_bone[bone];
    for (int child = 0; child < num_bones; ++child) {
      if (target.parents[child] != bone || joint_of_bone[child] < 0 || joint_of_bone[child] == joint) continue;
      if ((target.heads_m.col(child) - target.tails_m.col(bone)).norm() > 1e-3) continue;
      const Eigen::Vector3d direction = rest_positions[joint_of_bone[child]] - rest_positions[joint];
      if (direction.norm() > 1e-9) return direction;
    }
    if (source.joints[joint].has_end_site && source.joints[joint].end_site_offset.norm() > 1e-9) {
      return source.joints[joint].end_site_offset;
    }
    for (int j = 0; j < num_joints; ++j) {
      if (source.joints[j].parent == joint && source.joints[j].offset.norm() > 1e-9) return source.joints[j].offset;
    }
    return Eigen::Vector3d::Zero();
  };

  // Rest alignments A_b.
  std::vector<Eigen::Matrix3d> alignments(num_bones, Eigen::Matrix3d::Identity());
  for (int bone = 0; bone < num_bones; ++bone) {
    if (joint_of_bone[bone] < 0 || bone == root) continue;
    const Eigen::Vector3d to = source_direction(bone);
    const Eigen::Vector3d from = target.tails_m.col(bone) - target.heads_m.col(bone);
    if (to.norm() > 1e-9 && from.norm() > 1e-9) {
      alignments[bone] = Eigen::Quaterniond::FromTwoVectors(from, to).toRotationMatrix();
    }
  }
  {
    // The root: best rotation of the vectors to its followed descendants two levels down.
    std::vector<Eigen::Vector3d> from, to;
    for (int bone = 0; bone < num_bones; ++bone) {
      const int parent = target.parents[bone];
      const bool near = parent == root || (parent >= 0 && target.parents[parent] == root);
      if (!near || joint_of_bone[bone] < 0 || joint_of_bone[bone] == joint_of_bone[root]) continue;
      const Eigen::Vector3d target_vector = target.heads_m.col(bone) - target.heads_m.col(root);
      const Eigen::Vector3d source_vector = rest_positions[joint_of_bone[bone]] - rest_positions[joint_of_bone[root]];
      if (target_vector.norm() < 1e-6 || source_vector.norm() < 1e-9) continue;
      from.push_back(target_vector.normalized());
      to.push_back(source_vector.normalized());
    }
    if (from.size() >= 2) alignments[root] = BestRotation(from, to);
  }

  RetargetedMotion motion;
  motion.fps = FrameRateHz(source);
  const double target_leg = LegLength(target.heads_m.col(root),
                                      [&] {
                                        std::vector<Eigen::Vector3d> points;
                                        for (int b = 0; b < num_bones; ++b) {
                                          points.push_back(target.heads_m.col(b));
                                          points.push_back(target.tails_m.col(b));
                                        }
                                        return points;
                                      }(),
                                      Eigen::Vector3d::UnitY());
  const Eigen::Vector3d source_up = world_from_source.transpose() * Eigen::Vector3d::UnitZ();
  const double source_leg = LegLength(rest_positions[joint_of_bone[root]], rest_points, source_up);
  if (!(source_leg > 0) || !(target_leg > 0)) throw InputError("retarget: a skeleton has no legs below its root");
  motion.root_scale = target_leg / source_leg;

  for (int frame = 0; frame < source.NumFrames(); ++frame) {
    const std::vector<RigidTransformd> world_from_joint = GlobalJointTransforms(source, frame);
    // world_from_rest of each bone: C · G_j(t) · A_b; the parent's for a bone that follows no
    // joint or the same joint as its parent (twist and split bones of one source bone move
    // as one piece). Parents come first.
    std::vector<Eigen::Quaterniond> rotations(num_bones);
    for (int bone = 0; bone < num_bones; ++bone) {
      const int parent = target.parents[bone];
      const bool chain = parent >= 0 && joint_of_bone[bone] == joint_of_bone[parent];
      if (joint_of_bone[bone] >= 0 && !chain) {
        rotations[bone] = Eigen::Quaterniond(
            world_from_source * world_from_joint[joint_of_bone[bone]].RotationMatrix() * alignments[bone]).normalized();
      } else {
        rotations[bone] = rotations[target.parents[bone]];
      }
    }
    motion.bone_rotations.push_back(std::move(rotations));
    motion.root_positions_m.push_back(world_from_source * (motion.root_scale * world_from_joint[joint_of_bone[root]].translation));
  }
  return motion;
}

std::vector<RigidTransformd> RetargetedBoneTransforms(const RetargetSkeleton& target,
                                                      const RetargetedMotion& motion, int frame) {
  const int num_bones = static_cast<int>(target.bone_names.size());
  std::vector<Eigen::Vector3d> posed_heads(num_bones);
  std::vector<RigidTransformd> transforms(num_bones);
  for (int bone = 0; bone < num_bones; ++bone) {
    const int parent = target.parents[bone];
    const Eigen::Quaterniond& rotation = motion.bone_rotations[frame][bone];
    posed_heads[bone] = parent < 0 ? motion.root_positions_m[frame]
                                   : Eigen::Vector3d(posed_heads[parent] + motion.bone_rotations[frame][parent] *
                                                                               (target.heads_m.col(bone) - target.heads_m.col(parent)));
    transforms[bone] = RigidTransformd(rotation, posed_heads[bone] - rotation * target.heads_m.col(bone));
  }
  return transforms;
}

Pose RetargetedPose(const BodyModel& model, const RetargetedMotion& motion, int frame) {
  const KinematicTree& tree = model.Tree();
  const std::vector<Eigen::Quaterniond>& rotations = motion.bone_rotations[frame];
  if (static_cast<int>(rotations.size()) != model.NumBones()) {
    throw std::invalid_argument("RetargetedPose: the motion was retargeted onto another skeleton");
  }
  Pose pose = Pose::Rest(model);
  pose.root_translation_m = motion.root_positions_m[frame];
  // root: world_from_model = rotation change of the root (rest model axes are Y-up).
  pose.root_rotation_rad = QuaternionToAxisAngle(rotations[tree.Root()]);
  for (int bone = 0; bone < model.NumBones(); ++bone) {
    const int parent = tree.Parent(bone);
    if (parent < 0) continue;
    // Q_b = R̃_b⁻¹ · ΔW_parent⁻¹ · ΔW_b · R̃_b.
    const Eigen::Quaterniond& rest = model.RestRotation(bone);
    const Eigen::Quaterniond local = rest.conjugate() * rotations[parent].conjugate() * rotations[bone] * rest;
    pose.bone_rotations_rad.col(bone) = QuaternionToAxisAngle(local.normalized());
  }
  return pose;
}

std::vector<int> FootVertices(const BodyModel& model, const std::string& side) {
  std::vector<int> vertices;
  for (int v = 0; v < model.NumVertices(); ++v) {
    const std::string& bone = model.Tree().Name(model.MainBones()[v]);
    if (bone.rfind(side, 0) != 0) continue;
    if (bone.find("Foot") != std::string::npos || bone.find("Toe") != std::string::npos) vertices.push_back(v);
  }
  return vertices;
}

StanceFootCorrection FlattenStanceFeet(const RetargetSkeleton& target, RetargetedMotion* motion,
                                       const StanceOptions& options) {
  const int num_bones = static_cast<int>(target.bone_names.size());
  const int num_frames = motion->NumFrames();
  StanceFootCorrection result;
  if (num_frames < 3) return result;
  std::vector<std::vector<Eigen::Vector3d>> heads(num_frames, std::vector<Eigen::Vector3d>(num_bones));
  for (int frame = 0; frame < num_frames; ++frame) {
    const std::vector<RigidTransformd> transforms = RetargetedBoneTransforms(target, *motion, frame);
    for (int bone = 0; bone < num_bones; ++bone) heads[frame][bone] = transforms[bone] * target.heads_m.col(bone);
  }
  auto speed = [&](int bone, int frame) {
    const int before = std::max(0, frame - 1), after = std::min(num_frames - 1, frame + 1);
    return (heads[after][bone] - heads[before][bone]).norm() * motion->fps / (after - before);
  };
  auto descends_from = [&](int bone, int ancestor) {
    for (int b = bone; b >= 0; b = target.parents[b]) {
      if (b == ancestor) return true;
    }
    return false;
  };
  // A bone is corrected on its own unless it moves as one piece with its parent.
  auto follows_own_joint = [&](int bone) {
    const int parent = target.parents[bone];
    return !target.source_joints[bone].empty() &&
           (parent < 0 || target.source_joints[bone] != target.source_joints[parent]);
  };
  std::vector<Eigen::Quaterniond> corrections(num_bones, Eigen::Quaterniond::Identity());
  std::vector<bool> in_foot(num_bones, false);
  for (const auto& [side, report] : {std::pair{std::string("Left"), &result.left}, std::pair{std::string("Right"), &result.right}}) {
    const auto name_of = [&](int bone) -> const std::string& { return target.bone_names[bone]; };
    int foot = -1, ball = -1;
    for (int bone = 0; bone < num_bones; ++bone) {
      if (name_of(bone) == side + "Foot") foot = bone;
    }
    if (foot < 0) continue;
    for (int bone = 0; bone < num_bones; ++bone) {
      if (target.parents[bone] == foot && name_of(bone).find("Toe") != std::string::npos) ball = bone;
    }
    // Stance: ankle and ball both still, the ankle near its lowest over the clip.
    double lowest_ankle = std::numeric_limits<double>::infinity();
    for (int frame = 0; frame < num_frames; ++frame) lowest_ankle = std::min(lowest_ankle, heads[frame][foot].z());
    std::vector<int> stance;
    for (int frame = 0; frame < num_frames; ++frame) {
      if (heads[frame][foot].z() > lowest_ankle + options.height_above_lowest_m) continue;
      if (speed(foot, frame) > options.speed_m_s || (ball >= 0 && speed(ball, frame) > options.speed_m_s)) continue;
      stance.push_back(frame);
    }
    report->stance_frames = stance;
    if (static_cast<int>(stance.size()) < options.min_stance_frames) continue;
    for (int bone = 0; bone < num_bones; ++bone) {
      if (!descends_from(bone, foot)) continue;
      in_foot[bone] = true;
      if (!follows_own_joint(bone)) continue;
      // World up seen from the bone's rest frame, averaged over stance; the rest model stands
      // flat with up along +Y, so the correction turns +Y onto it.
      Eigen::Vector3d up_in_rest = Eigen::Vector3d::Zero();
      for (int frame : stance) up_in_rest += motion->bone_rotations[frame][bone].conjugate() * Eigen::Vector3d::UnitZ();
      if (up_in_rest.norm() < 1e-9) continue;
      corrections[bone] = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitY(), up_in_rest.normalized());
      if (bone == foot) report->tilt_rad = corrections[bone].angularDistance(Eigen::Quaterniond::Identity());
    }
  }
  for (int frame = 0; frame < num_frames; ++frame) {
    std::vector<Eigen::Quaterniond>& rotations = motion->bone_rotations[frame];
    const std::vector<Eigen::Quaterniond> original = rotations;
    for (int bone = 0; bone < num_bones; ++bone) {
      if (!in_foot[bone]) continue;
      const int parent = target.parents[bone];
      rotations[bone] = follows_own_joint(bone)
                            ? Eigen::Quaterniond(original[bone] * corrections[bone]).normalized()
                            : Eigen::Quaterniond(rotations[parent] * original[parent].conjugate() * original[bone]).normalized();
    }
  }
  return result;
}

double GroundRetargetedMotion(const BodyModel& model, const BodyShape& shape, RetargetedMotion* motion) {
  const std::vector<int> sole_vertices = FootVertices(model, "");
  if (sole_vertices.empty() || motion->NumFrames() == 0) return 0;
  BodyState<float> state(model);
  SetShape(model, shape, &state);
  std::vector<double> lowest(motion->NumFrames());
  for (int frame = 0; frame < motion->NumFrames(); ++frame) {
    SetPose(model, RetargetedPose(model, *motion, frame), &state);
    lowest[frame] = LowestHeight(state.posed_vertices, sole_vertices);
  }
  std::sort(lowest.begin(), lowest.end());
  const double level = lowest[static_cast<size_t>(0.25 * (lowest.size() - 1))];
  for (Eigen::Vector3d& root : motion->root_positions_m) root.z() -= level;
  return level;
}

RetargetedClip RetargetClipFile(const std::string& path, const BodyModel& model, const BodyShape& shape, double fps) {
  BvhMotion clip = ReadBvh(path);
  const std::vector<std::string> unmapped = RenameJointsToCmuMotionBuilder(DetectJointNaming(clip), &clip);
  if (!unmapped.empty()) throw InputError(path + ": joints without a cmu_mb name, e.g. " + unmapped.front());
  clip = ResampleBvh(clip, fps);
  const RetargetSkeleton target = RetargetSkeletonOf(model, shape);
  RetargetedMotion motion = Retarget(clip, target);
  RetargetedClip result;
  result.feet = FlattenStanceFeet(target, &motion);
  result.lowered_m = GroundRetargetedMotion(model, shape, &motion);
  BodyState<float> state(model);
  SetShape(model, shape, &state);
  for (const auto& [side, foot] : {std::pair{"Left", &result.feet.left}, std::pair{"Right", &result.feet.right}}) {
    const std::vector<int> vertices = FootVertices(model, side);
    std::vector<double> heights;
    for (int frame : foot->stance_frames) {
      SetPose(model, RetargetedPose(model, motion, frame), &state);
      heights.push_back(LowestHeight(state.posed_vertices, vertices));
    }
    if (heights.empty() || vertices.empty()) continue;
    std::nth_element(heights.begin(), heights.begin() + heights.size() / 2, heights.end());
    foot->floor_m = heights[heights.size() / 2];
  }
  result.root_scale = motion.root_scale;
  for (int frame = 0; frame < motion.NumFrames(); ++frame) result.poses.push_back(RetargetedPose(model, motion, frame));
  return result;
}

}  // namespace mocap
