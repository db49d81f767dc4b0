#include "model/pose_io.h"

#include <cmath>
#include <vector>

#include "core/config.h"
#include "core/file_util.h"
#include "model/skinning.h"

namespace mocap {
namespace {

nlohmann::json Vector3Json(const Eigen::Vector3d& vector) {
  return nlohmann::json::array({vector.x(), vector.y(), vector.z()});
}

Eigen::Vector3d ReadVector3(JsonObjectReader* reader, const std::string& key) {
  std::vector<double> values;
  reader->Read(key, &values);
  CheckValue(values.size() == 3, *reader, key, "expected 3 numbers");
  return Eigen::Vector3d(values[0], values[1], values[2]);
}

}  // namespace

Eigen::Matrix3Xd JointPositions(const BodyModel& model, const BodyShape& shape, const Pose& pose) {
  shape.CheckFor(model);
  pose.CheckFor(model);
  std::vector<RigidTransformd> model_from_bone_rest(model.NumBones());
  std::vector<RigidTransformd> world_from_bone(model.NumBones());
  RestSkeleton(model, shape.bone_lengths_m.data(), model_from_bone_rest.data());
  ForwardKinematics(model, model_from_bone_rest.data(), pose.root_translation_m.data(),
                    pose.root_rotation_rad.data(), pose.bone_rotations_rad.data(),
                    world_from_bone.data());
  Eigen::Matrix3Xd joints(3, model.NumBones());
  for (int bone = 0; bone < model.NumBones(); ++bone) joints.col(bone) = world_from_bone[bone].translation;
  return joints;
}

nlohmann::json FramePoseJson(const BodyModel& model, const FramePose& frame_pose) {
  const Eigen::Matrix3Xd joints = JointPositions(model, frame_pose.shape, frame_pose.pose);
  const KinematicTree& tree = model.Tree();
  nlohmann::json json;
  json["frame"] = frame_pose.frame;
  json["time_s"] = frame_pose.time_s;
  json["units"] = "m";
  nlohmann::json joints_json = nlohmann::json::object();
  nlohmann::json lengths_json = nlohmann::json::object();
  nlohmann::json rotations_json = nlohmann::json::object();
  for (int bone = 0; bone < model.NumBones(); ++bone) {
    joints_json[tree.Name(bone)] = Vector3Json(joints.col(bone));
    lengths_json[tree.Name(bone)] = frame_pose.shape.bone_lengths_m[bone];
    if (bone != tree.Root()) {
      rotations_json[tree.Name(bone)] = Vector3Json(frame_pose.pose.bone_rotations_rad.col(bone));
    }
  }
  json["joints"] = joints_json;
  json["bone_lengths"] = lengths_json;
  json["shape"] = std::vector<double>(frame_pose.shape.shape.data(),
                                      frame_pose.shape.shape.data() + frame_pose.shape.shape.size());
  json["root"] = {{"translation", Vector3Json(frame_pose.pose.root_translation_m)},
                  {"rotation", Vector3Json(frame_pose.pose.root_rotation_rad)}};
  json["joint_rotations"] = rotations_json;
  return json;
}

std::string FramePoseToJson(const BodyModel& model, const FramePose& frame_pose) {
  return FramePoseJson(model, frame_pose).dump(1) + "\n";
}

void WriteFramePose(const BodyModel& model, const FramePose& frame_pose,
                    const std::filesystem::path& path) {
  WriteFileAtomically(path, FramePoseToJson(model, frame_pose));
}

void ReadBodyShapeKeys(const BodyModel& model, JsonObjectReader* reader, BodyShape* shape) {
  if (reader->Has("bone_lengths")) {
    JsonObjectReader lengths = reader->Child("bone_lengths");
    for (const std::string& name : lengths.Keys()) {
      const std::optional<int> bone = model.Tree().Find(name);
      if (!bone) throw InputError(lengths.Where(name) + ": not a bone of model '" + model.Name() + "'");
      double length = 0;
      lengths.Read(name, &length);
      CheckValue(std::isfinite(length) && length >= 0, lengths, name, "a bone length must be >= 0");
      shape->bone_lengths_m[*bone] = length;
    }
  }
  if (reader->Has("shape")) {
    std::vector<double> scores;
    reader->Read("shape", &scores);
    CheckValue(static_cast<int>(scores.size()) == model.NumShapeComponents(), *reader, "shape",
               "expected " + std::to_string(model.NumShapeComponents()) + " shape scores");
    shape->shape = Eigen::Map<const Eigen::VectorXd>(scores.data(), model.NumShapeComponents());
  }
}

FramePose ReadFramePose(const BodyModel& model, const std::filesystem::path& path) {
  const nlohmann::json json = ReadJsonFile(path);
  JsonObjectReader reader(json, path.string());
  const KinematicTree& tree = model.Tree();
  FramePose frame_pose;
  frame_pose.shape = BodyShape::Mean(model);
  frame_pose.pose = Pose::Rest(model);
  reader.Read("frame", &frame_pose.frame);
  reader.Read("time_s", &frame_pose.time_s);
  std::string units = "m";
  reader.Read("units", &units);
  CheckValue(units == "m", reader, "units", "must be \"m\"");

  auto bone_index = [&](const JsonObjectReader& section, const std::string& name) {
    const std::optional<int> bone = tree.Find(name);
    if (!bone) throw InputError(section.Where(name) + ": not a bone of model '" + model.Name() + "'");
    return *bone;
  };
  ReadBodyShapeKeys(model, &reader, &frame_pose.shape);
  if (reader.Has("root")) {
    JsonObjectReader root = reader.Child("root");
    if (root.Has("translation")) frame_pose.pose.root_translation_m = ReadVector3(&root, "translation");
    if (root.Has("rotation")) frame_pose.pose.root_rotation_rad = ReadVector3(&root, "rotation");
    root.Finish();
  }
  if (reader.Has("joint_rotations")) {
    JsonObjectReader rotations = reader.Child("joint_rotations");
    for (const std::string& name : rotations.Keys()) {
      const int bone = bone_index(rotations, name);
      CheckValue(bone != tree.Root(), rotations, name, "the root turns through root.rotation");
      frame_pose.pose.bone_rotations_rad.col(bone) = ReadVector3(&rotations, name);
    }
  }
  // Everything else in a tracker frame (joints, fit, contacts, ...) is derived or the tracker's.
  for (const std::string& key : reader.Keys()) reader.Raw(key);
  return frame_pose;
}

}  // namespace mocap
