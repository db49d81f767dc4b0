#include "tracking/export_track.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/config.h"
#include "core/error.h"
#include "model/pose_io.h"

namespace mocap {

namespace fs = std::filesystem;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Reads "fit" and "contacts" of a frame file (ReadFramePose ignores them).
void ReadFitAndContacts(const nlohmann::json& json, const fs::path& path, ExportFrame* frame) {
  frame->mean_silhouette_iou = kNaN;
  frame->cost = kNaN;
  try {
    if (json.contains("fit")) {
      const nlohmann::json& fit = json.at("fit");
      if (fit.contains("status")) frame->status = fit.at("status").get<std::string>();
      if (fit.contains("cost")) frame->cost = fit.at("cost").get<double>();
      if (fit.contains("silhouette_iou")) {
        const std::vector<double> iou = fit.at("silhouette_iou").get<std::vector<double>>();
        if (!iou.empty()) {
          frame->mean_silhouette_iou = 0;
          for (double value : iou) frame->mean_silhouette_iou += value / static_cast<double>(iou.size());
        }
      }
    }
    if (json.contains("contacts")) {
      for (const auto& [name, value] : json.at("contacts").items()) frame->contacts[name] = value.get<bool>();
    }
  } catch (const nlohmann::json::exception& error) {
    throw InputError(path.string() + ": fit or contacts: " + error.what());
  }
}

}  // namespace

ExportTrack ReadExportTrack(const BodyModel& model, const fs::path& folder) {
  const fs::path poses = folder / "poses";
  if (!fs::is_directory(poses)) throw InputError(folder.string() + ": no poses/ folder (expected a tracker output)");
  std::vector<fs::path> files;
  for (const fs::directory_entry& entry : fs::directory_iterator(poses)) {
    if (entry.path().extension() == ".json") files.push_back(entry.path());
  }
  if (files.empty()) throw InputError(poses.string() + ": no <frame>.json files");

  ExportTrack track;
  for (const fs::path& path : files) {
    const nlohmann::json json = ReadJsonFile(path);
    ExportFrame frame;
    const FramePose frame_pose = ReadFramePose(model, path);
    frame.frame = frame_pose.frame;
    frame.time_s = frame_pose.time_s;
    frame.has_pose = json.contains("root");
    frame.pose = frame_pose.pose;
    frame.shape = frame_pose.shape;
    ReadFitAndContacts(json, path, &frame);
    if (json.contains("joints")) {
      JsonObjectReader reader(json, path.string());
      JsonObjectReader joints = reader.Child("joints");
      frame.joints_m = Eigen::Matrix3Xd::Constant(3, model.NumBones(), kNaN);
      for (const std::string& name : joints.Keys()) {
        const std::optional<int> bone = model.Tree().Find(name);
        if (!bone) throw InputError(joints.Where(name) + ": not a bone of model '" + model.Name() + "'");
        frame.joints_m.col(*bone) = ReadJsonPoint(joints.Raw(name), joints.Where(name));
      }
    } else if (frame.has_pose) {
      frame.joints_m = JointPositions(model, frame.shape, frame.pose);
    } else {
      frame.joints_m = Eigen::Matrix3Xd::Constant(3, model.NumBones(), kNaN);
    }
    track.frames.push_back(std::move(frame));
  }
  std::sort(track.frames.begin(), track.frames.end(),
            [](const ExportFrame& a, const ExportFrame& b) { return a.frame < b.frame; });
  for (size_t i = 1; i < track.frames.size(); ++i) {
    if (track.frames[i].frame == track.frames[i - 1].frame) {
      throw InputError(poses.string() + ": two files hold frame " + std::to_string(track.frames[i].frame));
    }
  }

  // The subject: the summary's final body, else the first posed frame's.
  track.shape = BodyShape::Mean(model);
  for (const ExportFrame& frame : track.frames) {
    if (frame.has_pose) {
      track.shape = frame.shape;
      break;
    }
  }
  const fs::path summary_path = folder / "summary.json";
  if (fs::exists(summary_path)) {
    const nlohmann::json summary = ReadJsonFile(summary_path);
    JsonObjectReader reader(summary, summary_path.string());
    reader.Read("fps", &track.fps);
    CheckValue(std::isfinite(track.fps) && track.fps > 0, reader, "fps", "must be a positive number");
    ReadBodyShapeKeys(model, &reader, &track.shape);
  } else if (track.frames.size() > 1) {
    track.fps = (track.frames.back().frame - track.frames.front().frame) /
                (track.frames.back().time_s - track.frames.front().time_s);
    if (!std::isfinite(track.fps) || track.fps <= 0) track.fps = 30;
  }
  return track;
}

PoseClip PoseClipOf(const ExportTrack& track) {
  const auto first_posed = std::find_if(track.frames.begin(), track.frames.end(),
                                        [](const ExportFrame& frame) { return frame.has_pose; });
  if (first_posed == track.frames.end()) throw InputError("the track has no frame with a pose");
  PoseClip clip;
  clip.fps = track.fps;
  clip.shape = track.shape;
  clip.first_frame = track.frames.front().frame;
  const int last_frame = track.frames.back().frame;
  Pose held = first_posed->pose;
  size_t next = 0;
  for (int frame = clip.first_frame; frame <= last_frame; ++frame) {
    while (next < track.frames.size() && track.frames[next].frame < frame) ++next;
    if (next < track.frames.size() && track.frames[next].frame == frame && track.frames[next].has_pose) {
      held = track.frames[next].pose;
    } else {
      clip.held_frames.push_back(frame);
    }
    clip.poses.push_back(held);
  }
  return clip;
}

JointSeries JointSeriesOfTrack(const BodyModel& model, const ExportTrack& track) {
  JointSeries series;
  series.fps = track.fps;
  series.source_kind = "track";
  series.joint_names = model.Tree().Names();
  for (int bone = 0; bone < model.NumBones(); ++bone) {
    series.bone_lengths_m[model.Tree().Name(bone)] = track.shape.bone_lengths_m[bone];
  }
  for (const ExportFrame& frame : track.frames) {
    series.frames.push_back(frame.frame);
    series.joints_m.push_back(frame.joints_m);
    series.status.push_back(frame.status);
    series.mean_silhouette_iou.push_back(frame.mean_silhouette_iou);
    series.contacts.push_back(frame.contacts);
  }
  return series;
}

JointSeries JointSeriesOfGroundTruth(const GroundTruth& truth) {
  JointSeries series;
  series.fps = truth.fps;
  series.source_kind = "groundtruth";
  series.joint_names = truth.joint_names;
  series.bone_lengths_m = truth.bone_lengths_m;
  for (const GroundTruthFrame& frame : truth.frames) {
    series.frames.push_back(frame.frame);
    series.joints_m.push_back(frame.joints_m);
    series.status.push_back("groundtruth");
    series.mean_silhouette_iou.push_back(kNaN);
    series.contacts.push_back(frame.contacts);
  }
  return series;
}

nlohmann::json AnalysisJson(const JointSeries& series, const std::vector<int>& parents) {
  const int num_joints = static_cast<int>(series.joint_names.size());
  auto number_or_null = [](double value) { return std::isfinite(value) ? nlohmann::json(value) : nlohmann::json(); };
  nlohmann::json frames = nlohmann::json::array();
  std::vector<double> path_m(num_joints, 0.0);
  std::vector<double> segment_sum(num_joints, 0.0), segment_square_sum(num_joints, 0.0);
  std::vector<int> segment_count(num_joints, 0);
  int posed_frames = 0;
  for (size_t f = 0; f < series.frames.size(); ++f) {
    const Eigen::Matrix3Xd& joints = series.joints_m[f];
    const bool posed = joints.allFinite();
    posed_frames += posed ? 1 : 0;
    nlohmann::json positions = nlohmann::json::array();
    for (int j = 0; j < num_joints; ++j) {
      positions.push_back(posed ? nlohmann::json::array({joints(0, j), joints(1, j), joints(2, j)}) : nlohmann::json());
    }
    frames.push_back({{"frame", series.frames[f]},
                      {"time_s", series.frames[f] / series.fps},
                      {"status", series.status[f]},
                      {"mean_silhouette_iou", number_or_null(series.mean_silhouette_iou[f])},
                      {"contacts", series.contacts[f]},
                      {"joints", positions}});
    if (!posed) continue;
    for (int j = 0; j < num_joints; ++j) {
      if (f > 0 && series.joints_m[f - 1].allFinite()) path_m[j] += (joints.col(j) - series.joints_m[f - 1].col(j)).norm();
      if (j < static_cast<int>(parents.size()) && parents[j] >= 0) {
        const double length = (joints.col(j) - joints.col(parents[j])).norm();
        segment_sum[j] += length;
        segment_square_sum[j] += length * length;
        ++segment_count[j];
      }
    }
  }
  nlohmann::json joints_json = nlohmann::json::object();
  for (int j = 0; j < num_joints; ++j) {
    nlohmann::json entry = {{"path_length_m", path_m[j]}};
    if (segment_count[j] > 0) {
      const double mean = segment_sum[j] / segment_count[j];
      const double variance = std::max(0.0, segment_square_sum[j] / segment_count[j] - mean * mean);
      entry["parent"] = series.joint_names[parents[j]];
      entry["distance_to_parent_mean_m"] = mean;
      entry["distance_to_parent_stddev_m"] = std::sqrt(variance);
    }
    joints_json[series.joint_names[j]] = entry;
  }
  return {{"source", series.source_kind},
          {"units", "m"},
          {"fps", series.fps},
          {"frames_total", series.frames.size()},
          {"frames_with_pose", posed_frames},
          {"joint_names", series.joint_names},
          {"bone_lengths", series.bone_lengths_m},
          {"joint_statistics", joints_json},
          {"frames", frames}};
}

}  // namespace mocap
