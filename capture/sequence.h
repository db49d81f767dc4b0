// A sequence folder in the DESIGN.md layout, and the files in it that are not images:
//
//   <sequence>/calibration.toml
//   <sequence>/videos/<camera>.<mp4|avi|mkv|mov>  or  images/<camera>/<frame:06d>.<png|jpg>
//   <sequence>/masks/<camera>/<frame:06d>.png     8-bit, > 127 is the person
//   <sequence>/background/<camera>.<png|jpg>
//   <sequence>/sequence.json                      {"fps": 60, "world_up": [0, 0, 1], ...}
//   <sequence>/groundtruth/joints.json            synthetic sequences
//
// groundtruth/joints.json: {"units": "m", "fps": 30, "joint_names": [...],
//   "bone_lengths": {"LeftLeg": 0.43, ...}, "contact_bones": ["LeftFoot", "RightFoot"],
//   "frames": [{"frame": 0, "joints": [[x, y, z], ...], "contacts": {"LeftFoot": true, ...}}]}
// Joints are world positions (metres) of the bone heads in joint_names order; "contacts" (our
// addition) says per foot whether it stands on the floor in that frame.
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace mocap {

std::filesystem::path MaskPath(const std::filesystem::path& sequence, const std::string& camera, int frame);
// <masks_dir>/<camera>/<frame:06d>.png: a mask outside a sequence's own masks/ folder.
std::filesystem::path MaskFile(const std::filesystem::path& masks_dir, const std::string& camera, int frame);
std::filesystem::path VideoPath(const std::filesystem::path& sequence, const std::string& camera);
std::filesystem::path BackgroundPath(const std::filesystem::path& sequence, const std::string& camera);
// The existing videos/<camera>.<mp4|avi|mkv|mov> of a camera, if any.
std::optional<std::filesystem::path> FindVideo(const std::filesystem::path& sequence, const std::string& camera);
// The existing background/<camera>.<png|jpg> plate of a camera, if any.
std::optional<std::filesystem::path> FindBackground(const std::filesystem::path& sequence, const std::string& camera);
// Whether a file extension (with its dot, any case) is one of the video containers above.
bool IsVideoExtension(const std::string& extension);
// "000012.png" style name of a frame's image.
std::string FrameFileName(int frame, const std::string& extension);

struct SequenceInfo {
  double fps = 30;
  // Unit vector; +Z when the file does not say.
  Eigen::Vector3d world_up = Eigen::Vector3d::UnitZ();
  // Frame count when known (0: unknown).
  int num_frames = 0;
  // Free text on where the sequence came from.
  std::string source;
};

// Reads sequence.json; a missing file gives the defaults. Malformed values are InputErrors
// naming the file and key.
SequenceInfo ReadSequenceInfo(const std::filesystem::path& sequence);
void WriteSequenceInfo(const SequenceInfo& info, const std::filesystem::path& sequence);

struct GroundTruthFrame {
  int frame = 0;
  Eigen::Matrix3Xd joints_m;  // 3 x joints, in GroundTruth::joint_names order
  std::map<std::string, bool> contacts;
};

struct GroundTruth {
  double fps = 30;
  std::vector<std::string> joint_names;
  std::map<std::string, double> bone_lengths_m;
  std::vector<std::string> contact_bones;
  std::vector<GroundTruthFrame> frames;
};

// groundtruth/joints.json of a sequence folder (or the file itself). Throws InputError naming the
// file and what is wrong (missing key, a frame with the wrong number of joints, non-finite values).
GroundTruth ReadGroundTruth(const std::filesystem::path& sequence_or_file);
// Writes <sequence>/groundtruth/joints.json atomically.
void WriteGroundTruth(const GroundTruth& truth, const std::filesystem::path& sequence);

}  // namespace mocap
