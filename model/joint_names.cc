#include "model/joint_names.h"

#include <algorithm>
#include <map>
#include <utility>

namespace mocap {
namespace {

using NameMap = std::map<std::string, std::string>;

// Joint name in the file -> cmu_mb name, MotionBuilder conversion (identity plus the finger-tip
// spelling of the CMU files).
const NameMap& MotionBuilderMap() {
  static const NameMap map = [] {
    NameMap names;
    for (const std::string& name : CmuMotionBuilderNames()) names.emplace(name, name);
    names.emplace("LeftHandIndex1", "LeftHandFinger1");
    names.emplace("RightHandIndex1", "RightHandFinger1");
    return names;
  }();
  return map;
}

// Joint name in the file -> cmu_mb name, 3ds Max conversion; matched by position in the
// hierarchy (the parent of each mapped joint maps to the parent of its cmu_mb bone).
const NameMap& Max3dsMap() {
  static const NameMap map = {
      {"Hips", "Hips"},
      {"LHipJoint", "LHipJoint"},
      {"LeftHip", "LeftUpLeg"},
      {"LeftKnee", "LeftLeg"},
      {"LeftAnkle", "LeftFoot"},
      {"LeftToe", "LeftToeBase"},
      {"RHipJoint", "RHipJoint"},
      {"RightHip", "RightUpLeg"},
      {"RightKnee", "RightLeg"},
      {"RightAnkle", "RightFoot"},
      {"RightToe", "RightToeBase"},
      {"lowerback", "LowerBack"},
      {"Chest", "Spine"},
      {"Chest2", "Spine1"},
      {"lowerneck", "Neck"},
      {"Neck", "Neck1"},
      {"Head", "Head"},
      {"LeftCollar", "LeftShoulder"},
      {"LeftShoulder", "LeftArm"},
      {"LeftElbow", "LeftForeArm"},
      {"LeftWrist", "LeftHand"},
      {"lhand", "LeftFingerBase"},
      {"LFingers", "LeftHandFinger1"},
      {"LThumb", "LThumb"},
      {"RightCollar", "RightShoulder"},
      {"RightShoulder", "RightArm"},
      {"RightElbow", "RightForeArm"},
      {"RightWrist", "RightHand"},
      {"rhand", "RightFingerBase"},
      {"RFingers", "RightHandFinger1"},
      {"RThumb", "RThumb"},
  };
  return map;
}

const NameMap* MapOf(JointNaming naming) {
  switch (naming) {
    case JointNaming::kCmuMotionBuilder: return &MotionBuilderMap();
    case JointNaming::kCmu3dsMax: return &Max3dsMap();
    case JointNaming::kUnknown: return nullptr;
  }
  return nullptr;
}

// How many of the motion's joint names are in `names` but not in `other`.
int CountDistinctive(const BvhMotion& motion, const NameMap& names, const NameMap& other) {
  int count = 0;
  for (const BvhJoint& joint : motion.joints) {
    if (names.count(joint.name) > 0 && other.count(joint.name) == 0) ++count;
  }
  return count;
}

}  // namespace

const char* JointNamingName(JointNaming naming) {
  switch (naming) {
    case JointNaming::kCmuMotionBuilder: return "cmu_mb";
    case JointNaming::kCmu3dsMax: return "cmu_3dsmax";
    case JointNaming::kUnknown: return "unknown";
  }
  return "unknown";
}

const std::vector<std::string>& CmuMotionBuilderNames() {
  static const std::vector<std::string> names = {
      "Hips",         "LHipJoint",     "LeftUpLeg",       "LeftLeg",         "LeftFoot",
      "LeftToeBase",  "RHipJoint",     "RightUpLeg",      "RightLeg",        "RightFoot",
      "RightToeBase", "LowerBack",     "Spine",           "Spine1",          "Neck",
      "Neck1",        "Head",          "LeftShoulder",    "LeftArm",         "LeftForeArm",
      "LeftHand",     "LeftFingerBase", "LeftHandFinger1", "LThumb",          "RightShoulder",
      "RightArm",     "RightForeArm",  "RightHand",       "RightFingerBase", "RightHandFinger1",
      "RThumb"};
  return names;
}

JointNaming DetectJointNaming(const BvhMotion& motion) {
  const int motion_builder = CountDistinctive(motion, MotionBuilderMap(), Max3dsMap());
  const int max_3ds = CountDistinctive(motion, Max3dsMap(), MotionBuilderMap());
  if (motion_builder > max_3ds) return JointNaming::kCmuMotionBuilder;
  if (max_3ds > motion_builder) return JointNaming::kCmu3dsMax;
  return JointNaming::kUnknown;
}

std::optional<std::string> ToCmuMotionBuilderName(JointNaming naming, const std::string& name) {
  const NameMap* map = MapOf(naming);
  if (map == nullptr) return std::nullopt;
  const auto found = map->find(name);
  if (found == map->end()) return std::nullopt;
  return found->second;
}

std::vector<std::string> RenameJointsToCmuMotionBuilder(JointNaming naming, BvhMotion* motion) {
  const int num_joints = static_cast<int>(motion->joints.size());
  // New name of each joint; unmapped joints keep theirs.
  std::vector<std::string> new_names(num_joints);
  std::vector<bool> mapped(num_joints, false);
  for (int joint = 0; joint < num_joints; ++joint) {
    const std::optional<std::string> name = ToCmuMotionBuilderName(naming, motion->joints[joint].name);
    mapped[joint] = name.has_value();
    new_names[joint] = name.value_or(motion->joints[joint].name);
  }
  // A renamed joint whose new name another joint also has falls back to its own name (a joint
  // whose name is already the cmu_mb one keeps it). Repeat, since a fallback can collide with
  // another renamed joint; the original names are unique, so this ends.
  bool changed = true;
  while (changed) {
    changed = false;
    std::map<std::string, int> uses;
    for (const std::string& name : new_names) ++uses[name];
    for (int joint = 0; joint < num_joints; ++joint) {
      if (mapped[joint] && uses[new_names[joint]] > 1 && new_names[joint] != motion->joints[joint].name) {
        mapped[joint] = false;
        new_names[joint] = motion->joints[joint].name;
        changed = true;
      }
    }
  }
  std::vector<std::string> unmapped;
  for (int joint = 0; joint < num_joints; ++joint) {
    if (!mapped[joint]) unmapped.push_back(motion->joints[joint].name);
    motion->joints[joint].name = std::move(new_names[joint]);
  }
  return unmapped;
}

}  // namespace mocap
