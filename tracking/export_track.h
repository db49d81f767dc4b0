// A tracker output folder (DESIGN.md "Tracker output": <out>/poses/<frame>.json and
// <out>/summary.json) or a ground-truth sequence, read for export: the subject's body, one pose
// per frame, the reported joint centres, contacts and fit quality; and the JSON summary for
// analysis that `mocap export --format json` writes.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "capture/sequence.h"
#include "model/body_model.h"
#include "model/pose.h"

namespace mocap {

// One frame of a track as the tracker wrote it.
struct ExportFrame {
  int frame = 0;
  double time_s = 0;
  // False for frames written without a body ("no silhouette"): pose and joints are then unset.
  bool has_pose = false;
  Pose pose;
  // The frame's own bone lengths and shape (the tracker's body at that frame).
  BodyShape shape;
  // World positions of the bone heads (3 x bones, model order) as the file's "joints" gives
  // them (NaN columns for bones it does not name), else by forward kinematics of the pose; all
  // NaN without either. Trackers that write joints only are exported as joint centres.
  Eigen::Matrix3Xd joints_m;
  // fit.status; "ok" when the file has no fit section.
  std::string status = "ok";
  // Mean of fit.silhouette_iou (NaN when absent) and fit.cost (NaN when absent).
  double mean_silhouette_iou = 0;
  double cost = 0;
  std::map<std::string, bool> contacts;
};

struct ExportTrack {
  // Frames per second (summary.json "fps"; 30 when absent).
  double fps = 30;
  // The subject: summary.json's final bone lengths and shape, else the first posed frame's.
  BodyShape shape;
  // By increasing frame number.
  std::vector<ExportFrame> frames;
};

// Reads <folder>/poses/*.json (and summary.json when present). Throws InputError naming the file
// for malformed JSON or values, and when there is no frame at all.
ExportTrack ReadExportTrack(const BodyModel& model, const std::filesystem::path& folder);

// One pose per frame from the first to the last frame of the track, for formats that need a
// pose in every frame (BVH, glTF): a frame without a pose holds the nearest earlier posed frame
// (the first posed frame before it). Throws InputError when no frame has a pose.
struct PoseClip {
  double fps = 30;
  int first_frame = 0;
  BodyShape shape;
  std::vector<Pose> poses;
  // Frames that held another frame's pose (no pose in the file).
  std::vector<int> held_frames;
};
PoseClip PoseClipOf(const ExportTrack& track);

// Joint centres over time, the common ground of a track and a ground-truth sequence for the
// formats of joint centres (TRC, the analysis JSON).
struct JointSeries {
  double fps = 30;
  std::vector<std::string> joint_names;
  std::vector<int> frames;
  // Per frame, 3 x joints world positions (metres); NaN columns where a frame has no pose.
  std::vector<Eigen::Matrix3Xd> joints_m;
  // Per frame: fit status ("ok", "lost", ...; "groundtruth" for truth), mean silhouette IoU
  // (NaN where unknown) and contacts by bone name.
  std::vector<std::string> status;
  std::vector<double> mean_silhouette_iou;
  std::vector<std::map<std::string, bool>> contacts;
  // The subject's bone lengths by name.
  std::map<std::string, double> bone_lengths_m;
  // "track" or "groundtruth".
  std::string source_kind;
};

// The joints of a track (ExportFrame::joints_m).
JointSeries JointSeriesOfTrack(const BodyModel& model, const ExportTrack& track);
// The joints of a ground-truth sequence (groundtruth/joints.json holds joint positions only).
JointSeries JointSeriesOfGroundTruth(const GroundTruth& truth);

// The analysis summary: frame rate, units, joint names, per frame time, status, IoU, contacts
// and joint positions, and per joint and bone the statistics a user checks first (bone lengths,
// the spread of the distance between a joint and its parent over frames when `parents` is
// given, path length).
nlohmann::json AnalysisJson(const JointSeries& series, const std::vector<int>& parents);

}  // namespace mocap
