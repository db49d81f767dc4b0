#include "capture/sequence.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <initializer_list>

#include <nlohmann/json.hpp>

#include "core/config.h"
#include "core/error.h"
#include "core/file_util.h"

namespace mocap {

namespace fs = std::filesystem;

std::string FrameFileName(int frame, const std::string& extension) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06d.%s", frame, extension.c_str());
  return name;
}

fs::path MaskPath(const fs::path& sequence, const std::string& camera, int frame) {
  return MaskFile(sequence / "masks", camera, frame);
}

fs::path MaskFile(const fs::path& masks_dir, const std::string& camera, int frame) {
  return masks_dir / camera / FrameFileName(frame, "png");
}

fs::path VideoPath(const fs::path& sequence, const std::string& camera) { return sequence / "videos" / (camera + ".avi"); }

fs::path BackgroundPath(const fs::path& sequence, const std::string& camera) {
  return sequence / "background" / (camera + ".png");
}

namespace {

std::string Lowercase(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(), [](unsigned char c) { return std::tolower(c); });
  return text;
}

std::optional<fs::path> FindWithExtension(const fs::path& stem, std::initializer_list<const char*> extensions) {
  for (const char* extension : extensions) {
    fs::path path = stem;
    path += extension;
    if (fs::exists(path)) return path;
  }
  return std::nullopt;
}

}  // namespace

bool IsVideoExtension(const std::string& extension) {
  const std::string lower = Lowercase(extension);
  return lower == ".mp4" || lower == ".avi" || lower == ".mkv" || lower == ".mov";
}

std::optional<fs::path> FindVideo(const fs::path& sequence, const std::string& camera) {
  return FindWithExtension(sequence / "videos" / camera, {".mp4", ".avi", ".mkv", ".mov"});
}

std::optional<fs::path> FindBackground(const fs::path& sequence, const std::string& camera) {
  return FindWithExtension(sequence / "background" / camera, {".png", ".jpg", ".jpeg"});
}


SequenceInfo ReadSequenceInfo(const fs::path& sequence) {
  SequenceInfo info;
  const fs::path path = sequence / "sequence.json";
  if (!fs::exists(path)) return info;
  const nlohmann::json json = ReadJsonFile(path);
  JsonObjectReader reader(json, path.string());
  reader.Read("fps", &info.fps);
  reader.Read("frames", &info.num_frames);
  reader.Read("source", &info.source);
  if (reader.Has("world_up")) {
    info.world_up = ReadJsonPoint(json["world_up"], path.string() + ": world_up");
    if (info.world_up.norm() < 1e-9) throw InputError(path.string() + ": world_up is the zero vector");
    info.world_up.normalize();
  }
  if (!(info.fps > 0)) throw InputError(path.string() + ": fps must be positive");
  if (info.num_frames < 0) throw InputError(path.string() + ": frames must not be negative");
  return info;
}

void WriteSequenceInfo(const SequenceInfo& info, const fs::path& sequence) {
  const nlohmann::json json = {{"fps", info.fps},
                               {"world_up", {info.world_up.x(), info.world_up.y(), info.world_up.z()}},
                               {"frames", info.num_frames},
                               {"source", info.source}};
  WriteFileAtomically(sequence / "sequence.json", json.dump(1) + "\n");
}

GroundTruth ReadGroundTruth(const fs::path& sequence_or_file) {
  const fs::path path = fs::is_directory(sequence_or_file) ? sequence_or_file / "groundtruth" / "joints.json" : sequence_or_file;
  if (!fs::exists(path)) throw InputError(path.string() + ": no ground truth (file not found)");
  const nlohmann::json json = ReadJsonFile(path);
  const std::string where = path.string();
  JsonObjectReader reader(json, where);
  GroundTruth truth;
  reader.Read("fps", &truth.fps);
  reader.ReadRequired("joint_names", &truth.joint_names);
  reader.Read("contact_bones", &truth.contact_bones);
  if (!(truth.fps > 0)) throw InputError(where + ": fps must be positive");
  if (truth.joint_names.empty()) throw InputError(where + ": joint_names is empty");
  if (json.contains("bone_lengths")) {
    if (!json["bone_lengths"].is_object()) throw InputError(where + ": bone_lengths must be an object");
    for (const auto& [name, value] : json["bone_lengths"].items()) {
      if (!value.is_number() || !std::isfinite(value.get<double>())) {
        throw InputError(where + ": bone_lengths." + name + " must be a finite number");
      }
      truth.bone_lengths_m[name] = value.get<double>();
    }
  }
  if (!json.contains("frames") || !json["frames"].is_array()) throw InputError(where + ": missing array 'frames'");
  const Eigen::Index num_joints = static_cast<Eigen::Index>(truth.joint_names.size());
  for (size_t i = 0; i < json["frames"].size(); ++i) {
    const nlohmann::json& item = json["frames"][i];
    const std::string frame_where = where + ": frames[" + std::to_string(i) + "]";
    GroundTruthFrame frame;
    JsonObjectReader frame_reader(item, frame_where);
    frame_reader.ReadRequired("frame", &frame.frame);
    if (!item.contains("joints") || !item["joints"].is_array() ||
        static_cast<Eigen::Index>(item["joints"].size()) != num_joints) {
      throw InputError(frame_where + ": 'joints' must hold " + std::to_string(num_joints) + " points");
    }
    frame.joints_m.resize(3, num_joints);
    for (Eigen::Index j = 0; j < num_joints; ++j) {
      frame.joints_m.col(j) = ReadJsonPoint(item["joints"][j], frame_where + ".joints[" + std::to_string(j) + "]");
    }
    if (item.contains("contacts")) {
      if (!item["contacts"].is_object()) throw InputError(frame_where + ": contacts must be an object");
      for (const auto& [name, value] : item["contacts"].items()) {
        if (!value.is_boolean()) throw InputError(frame_where + ": contacts." + name + " must be true or false");
        frame.contacts[name] = value.get<bool>();
      }
    }
    truth.frames.push_back(std::move(frame));
  }
  return truth;
}

void WriteGroundTruth(const GroundTruth& truth, const fs::path& sequence) {
  nlohmann::json frames = nlohmann::json::array();
  for (const GroundTruthFrame& frame : truth.frames) {
    nlohmann::json joints = nlohmann::json::array();
    for (Eigen::Index j = 0; j < frame.joints_m.cols(); ++j) {
      joints.push_back({frame.joints_m(0, j), frame.joints_m(1, j), frame.joints_m(2, j)});
    }
    nlohmann::json item = {{"frame", frame.frame}, {"joints", joints}};
    if (!frame.contacts.empty()) item["contacts"] = frame.contacts;
    frames.push_back(item);
  }
  const nlohmann::json json = {{"units", "m"},
                               {"fps", truth.fps},
                               {"joint_names", truth.joint_names},
                               {"bone_lengths", truth.bone_lengths_m},
                               {"contact_bones", truth.contact_bones},
                               {"frames", frames}};
  WriteFileAtomically(sequence / "groundtruth" / "joints.json", json.dump() + "\n");
}

}  // namespace mocap
