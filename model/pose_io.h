// A body's pose and shape as JSON, in the per-frame layout of DESIGN.md ("Tracker output"):
// joints (world positions of the bone heads), bone_lengths, shape, root, joint_rotations.
#pragma once

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "core/config.h"
#include "model/body_model.h"
#include "model/pose.h"

namespace mocap {

// One frame's body state, as written to <out>/poses/<frame>.json.
struct FramePose {
  int frame = 0;
  double time_s = 0;
  BodyShape shape;
  Pose pose;
};

// The frame as a JSON object (joints computed by forward kinematics), for writers that add
// their own keys (the tracker's "fit" and "contacts").
nlohmann::json FramePoseJson(const BodyModel& model, const FramePose& frame_pose);

// The frame as JSON text (joints computed by forward kinematics).
std::string FramePoseToJson(const BodyModel& model, const FramePose& frame_pose);

// Writes the frame atomically.
void WriteFramePose(const BodyModel& model, const FramePose& frame_pose,
                    const std::filesystem::path& path);

// Reads the "bone_lengths" (by bone name) and "shape" keys of a frame or summary object into
// `shape`; absent keys leave it as it is. Throws InputError naming the file and key for a bone
// the model does not have, a length that is negative or not finite, or a wrong number of scores.
void ReadBodyShapeKeys(const BodyModel& model, JsonObjectReader* reader, BodyShape* shape);

// Reads a frame written by WriteFramePose (or the tracker). Bones the file does not name keep
// the rest rotation and the mean length; a bone name the model does not have, a wrong number of
// shape scores or a malformed value is an InputError naming the file and key. Other keys
// ("fit", "contacts", ...) are accepted and ignored: they belong to the tracker.
FramePose ReadFramePose(const BodyModel& model, const std::filesystem::path& path);

// World positions of every bone's head (3 x B) for a shape and pose.
Eigen::Matrix3Xd JointPositions(const BodyModel& model, const BodyShape& shape, const Pose& pose);

}  // namespace mocap
