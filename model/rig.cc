#include "model/rig.h"

#include <cmath>
#include <limits>

#include "core/config.h"
#include "core/log.h"

namespace mocap {
namespace {

constexpr double kRadiansPerDegree = M_PI / 180.0;

// {"type": "ball"|"hinge"|"fixed", "axis": [x, y, z] | "rest_bend", "limits_deg": [[min, max], ...], "twist_prior": bool, "bend_prior": bool}
JointSpec ReadJointSpec(JsonObjectReader reader) {
  JointSpec joint;
  reader.ReadEnum<JointType>(
      "type", {{"ball", JointType::kBall}, {"hinge", JointType::kHinge}, {"fixed", JointType::kFixed}},
      &joint.type);
  if (reader.Has("axis") && reader.Raw("axis").is_string()) {
    std::string axis;
    reader.Read("axis", &axis);
    CheckValue(axis == "rest_bend", reader, "axis", "expected [x, y, z] or \"rest_bend\", got \"" + axis + "\"");
    CheckValue(joint.type == JointType::kHinge, reader, "axis", "only a hinge has an axis");
    joint.axis_from_rest_bend = true;
  } else if (reader.Has("axis")) {
    std::vector<double> axis;
    reader.Read("axis", &axis);
    CheckValue(axis.size() == 3, reader, "axis", "expected 3 numbers");
    joint.hinge_axis = Eigen::Vector3d(axis[0], axis[1], axis[2]);
    CheckValue(joint.hinge_axis.norm() > 1e-9, reader, "axis", "must not be zero");
    joint.hinge_axis.normalize();
    CheckValue(joint.type == JointType::kHinge, reader, "axis", "only a hinge has an axis");
  }
  if (reader.Has("limits_deg")) {
    const nlohmann::json& limits = reader.Raw("limits_deg");
    const size_t expected = static_cast<size_t>(joint.NumParameters());
    CheckValue(limits.is_array() && limits.size() == expected, reader, "limits_deg",
               "expected " + std::to_string(expected) + " [min, max] pairs for this joint type");
    for (size_t i = 0; i < limits.size(); ++i) {
      const nlohmann::json& pair = limits[i];
      const bool numbers = pair.is_array() && pair.size() == 2 && pair[0].is_number() &&
                           pair[1].is_number();
      CheckValue(numbers, reader, "limits_deg", "entry " + std::to_string(i) +
                                                    " must be [min, max] in degrees");
      const double min_deg = pair[0].get<double>();
      const double max_deg = pair[1].get<double>();
      CheckValue(min_deg <= max_deg, reader, "limits_deg",
                 "entry " + std::to_string(i) + ": minimum exceeds maximum");
      joint.min_rad.push_back(min_deg * kRadiansPerDegree);
      joint.max_rad.push_back(max_deg * kRadiansPerDegree);
    }
  }
  if (reader.Has("twist_prior")) {
    reader.Read("twist_prior", &joint.twist_prior);
    CheckValue(!joint.twist_prior || joint.type == JointType::kBall, reader, "twist_prior", "only a ball joint has a twist prior");
  }
  if (reader.Has("bend_prior")) {
    reader.Read("bend_prior", &joint.bend_prior);
    CheckValue(!joint.bend_prior || joint.type == JointType::kHinge, reader, "bend_prior", "only a hinge has a bend prior");
  }
  if (reader.Has("relaxed_deg")) {
    reader.Read("relaxed_deg", &joint.relaxed_rad);
    CheckValue(joint.type == JointType::kHinge, reader, "relaxed_deg", "only a hinge has a relaxed angle");
    joint.relaxed_rad *= kRadiansPerDegree;
  }
  reader.Finish();
  return joint;
}

}  // namespace

int JointSpec::NumParameters() const {
  switch (type) {
    case JointType::kBall:
      return 3;
    case JointType::kHinge:
      return 1;
    case JointType::kFixed:
      return 0;
  }
  return 0;
}

bool JointSpec::Check() const {
  bool ok = true;
  if (type == JointType::kHinge && std::abs(hinge_axis.norm() - 1.0) > 1e-6) {
    spdlog::error("joint: hinge axis must be a unit vector");
    ok = false;
  }
  if (twist_prior && type != JointType::kBall) {
    spdlog::error("joint: only a ball joint has a twist prior");
    ok = false;
  }
  if (bend_prior && type != JointType::kHinge) {
    spdlog::error("joint: only a hinge has a bend prior");
    ok = false;
  }
  const size_t expected = static_cast<size_t>(NumParameters());
  if (!min_rad.empty() && (min_rad.size() != expected || max_rad.size() != expected)) {
    spdlog::error("joint: expected {} limits, got {}", expected, min_rad.size());
    ok = false;
  }
  for (size_t i = 0; i < min_rad.size() && i < max_rad.size(); ++i) {
    if (!(min_rad[i] <= max_rad[i])) {
      spdlog::error("joint: limit {} has minimum above maximum", i);
      ok = false;
    }
  }
  return ok;
}

RigConfig ReadRigConfig(const std::filesystem::path& path) {
  const nlohmann::json json = ReadJsonFile(path);
  JsonObjectReader reader(json, path.string());
  RigConfig config;
  config.source = path.string();
  reader.Read("description", &config.description);
  if (reader.Has("default")) config.default_joint = ReadJointSpec(reader.Child("default"));
  if (reader.Has("bones")) {
    JsonObjectReader bones = reader.Child("bones");
    for (const std::string& name : bones.Keys()) {
      config.joints[name] = ReadJointSpec(bones.Child(name));
    }
    bones.Finish();
  }
  reader.Finish();
  return config;
}

Rig::Rig(const BodyModel& model, const RigConfig& config) {
  const KinematicTree& tree = model.Tree();
  for (const auto& [name, joint] : config.joints) {
    if (!tree.Find(name)) {
      throw InputError((config.source.empty() ? std::string("rig") : config.source) +
                       ": bones: '" + name + "' is not a bone of model '" + model.Name() + "'");
    }
    if (!joint.Check()) throw InputError(config.source + ": bones: " + name + ": invalid joint");
  }
  root_ = tree.Root();
  joints_.resize(model.NumBones());
  offsets_.assign(model.NumBones(), -1);
  num_parameters_ = 6;
  for (int bone = 0; bone < model.NumBones(); ++bone) {
    const auto it = config.joints.find(tree.Name(bone));
    joints_[bone] = it != config.joints.end() ? it->second : config.default_joint;
    if (bone == root_) {
      joints_[bone] = JointSpec();
      joints_[bone].type = JointType::kFixed;
      continue;  // the root turns through the root rotation
    }
    if (joints_[bone].axis_from_rest_bend) SetAxisFromRestBend(model, bone, config);
    if (joints_[bone].NumParameters() > 0) {
      offsets_[bone] = num_parameters_;
      num_parameters_ += joints_[bone].NumParameters();
    }
  }
}

void Rig::SetAxisFromRestBend(const BodyModel& model, int bone, const RigConfig& config) {
  JointSpec& joint = joints_[bone];
  const Eigen::Matrix3d model_from_bone = model.RestRotation(bone).toRotationMatrix();
  const Eigen::Vector3d parent_direction = model.RestRotation(model.Tree().Parent(bone)).toRotationMatrix().col(1);
  const Eigen::Vector3d direction = model_from_bone.col(1);
  const Eigen::Vector3d normal = parent_direction.cross(direction);
  // Below a degree of rest bend the plane of the bend is not defined.
  if (normal.norm() < std::sin(kRadiansPerDegree)) {
    throw InputError((config.source.empty() ? std::string("rig") : config.source) + ": bones: " +
                     model.Tree().Name(bone) + ": axis \"rest_bend\": model '" + model.Name() +
                     "' is straight there at rest; give the axis as [x, y, z]");
  }
  // A positive turn about parent × bone carries the bone further from its parent's direction.
  joint.hinge_axis = model_from_bone.transpose() * normal.normalized();
  joint.straight_rad = -std::atan2(normal.norm(), parent_direction.dot(direction));
  for (double& limit : joint.min_rad) limit += joint.straight_rad;
  for (double& limit : joint.max_rad) limit += joint.straight_rad;
}

std::vector<int> Rig::TwistParameters() const {
  std::vector<int> indices;
  for (size_t bone = 0; bone < joints_.size(); ++bone) {
    if (joints_[bone].type == JointType::kBall && joints_[bone].twist_prior && offsets_[bone] >= 0) indices.push_back(offsets_[bone] + 1);
  }
  return indices;
}

std::vector<int> Rig::BendParameters() const {
  std::vector<int> indices;
  for (size_t bone = 0; bone < joints_.size(); ++bone) {
    if (joints_[bone].type == JointType::kHinge && joints_[bone].bend_prior && offsets_[bone] >= 0) indices.push_back(offsets_[bone]);
  }
  return indices;
}

Eigen::VectorXd Rig::NeutralParameters() const {
  Eigen::VectorXd parameters = Eigen::VectorXd::Zero(num_parameters_);
  for (size_t bone = 0; bone < joints_.size(); ++bone) {
    if (joints_[bone].type == JointType::kHinge && offsets_[bone] >= 0) parameters[offsets_[bone]] = joints_[bone].straight_rad + joints_[bone].relaxed_rad;
  }
  return parameters;
}

Pose Rig::ToPose(const Eigen::VectorXd& parameters) const {
  if (parameters.size() != num_parameters_) {
    throw std::invalid_argument("Rig::ToPose: expected " + std::to_string(num_parameters_) +
                                " parameters, got " + std::to_string(parameters.size()));
  }
  Pose pose;
  pose.bone_rotations_rad.resize(3, static_cast<Eigen::Index>(joints_.size()));
  ExpandParameters(parameters.data(), pose.root_translation_m.data(),
                   pose.root_rotation_rad.data(), pose.bone_rotations_rad.data());
  return pose;
}

Eigen::VectorXd Rig::FromPose(const Pose& pose) const {
  Eigen::VectorXd parameters = Eigen::VectorXd::Zero(num_parameters_);
  parameters.head<3>() = pose.root_translation_m;
  parameters.segment<3>(3) = pose.root_rotation_rad;
  for (int bone = 0; bone < static_cast<int>(joints_.size()); ++bone) {
    const int offset = offsets_[bone];
    if (offset < 0) continue;
    const JointSpec& joint = joints_[bone];
    if (joint.type == JointType::kBall) {
      parameters.segment<3>(offset) = pose.bone_rotations_rad.col(bone);
    } else {
      parameters[offset] = joint.hinge_axis.dot(pose.bone_rotations_rad.col(bone));
    }
  }
  Eigen::VectorXd lower, upper;
  Bounds(&lower, &upper);
  return parameters.cwiseMax(lower).cwiseMin(upper);
}

void Rig::Bounds(Eigen::VectorXd* lower, Eigen::VectorXd* upper) const {
  constexpr double kInfinity = std::numeric_limits<double>::infinity();
  *lower = Eigen::VectorXd::Constant(num_parameters_, -kInfinity);
  *upper = Eigen::VectorXd::Constant(num_parameters_, kInfinity);
  for (int bone = 0; bone < static_cast<int>(joints_.size()); ++bone) {
    const JointSpec& joint = joints_[bone];
    if (offsets_[bone] < 0 || joint.min_rad.empty()) continue;
    for (int i = 0; i < joint.NumParameters(); ++i) {
      (*lower)[offsets_[bone] + i] = joint.min_rad[i];
      (*upper)[offsets_[bone] + i] = joint.max_rad[i];
    }
  }
}

}  // namespace mocap
