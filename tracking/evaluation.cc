#include "tracking/evaluation.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Dense>

#include "core/error.h"
#include "core/config.h"

namespace mocap {

namespace fs = std::filesystem;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

TrackFrame ReadTrackFrame(const fs::path& path) {
  const nlohmann::json json = ReadJsonFile(path);
  const std::string where = path.string();
  if (!json.is_object()) throw InputError(where + ": expected a JSON object");
  TrackFrame frame;
  if (!json.contains("frame") || !json["frame"].is_number_integer()) throw InputError(where + ": missing integer 'frame'");
  frame.frame = json["frame"].get<int>();
  if (json.contains("fit") && json["fit"].is_object() && json["fit"].contains("status")) {
    if (!json["fit"]["status"].is_string()) throw InputError(where + ": fit.status must be a string");
    frame.status = json["fit"]["status"].get<std::string>();
  }
  if (json.contains("joints")) {
    if (!json["joints"].is_object()) throw InputError(where + ": joints must be an object of name: [x, y, z]");
    for (const auto& [name, value] : json["joints"].items()) frame.joints_m[name] = ReadJsonPoint(value, where + ": joints." + name);
  } else if (frame.status == "ok") {
    throw InputError(where + ": missing 'joints'");
  }
  if (json.contains("bone_lengths")) {
    if (!json["bone_lengths"].is_object()) throw InputError(where + ": bone_lengths must be an object");
    for (const auto& [name, value] : json["bone_lengths"].items()) {
      if (!value.is_number() || !std::isfinite(value.get<double>())) {
        throw InputError(where + ": bone_lengths." + name + " must be a finite number");
      }
      frame.bone_lengths_m[name] = value.get<double>();
    }
  }
  if (json.contains("contacts")) {
    if (!json["contacts"].is_object()) throw InputError(where + ": contacts must be an object");
    for (const auto& [name, value] : json["contacts"].items()) {
      if (!value.is_boolean()) throw InputError(where + ": contacts." + name + " must be true or false");
      frame.contacts[name] = value.get<bool>();
    }
  }
  return frame;
}

double Mean(const std::vector<double>& values) {
  double sum = 0;
  int count = 0;
  for (double value : values) {
    if (std::isfinite(value)) sum += value, ++count;
  }
  return count > 0 ? sum / count : kNaN;
}

nlohmann::json Finite(double value) { return std::isfinite(value) ? nlohmann::json(value) : nlohmann::json(nullptr); }

}  // namespace

Track ReadTrack(const fs::path& folder) {
  const fs::path poses = folder / "poses";
  if (!fs::is_directory(poses)) throw InputError(folder.string() + ": no poses/ folder (not a track output)");
  Track track;
  for (const fs::directory_entry& entry : fs::directory_iterator(poses)) {
    if (entry.path().extension() != ".json") continue;
    TrackFrame frame = ReadTrackFrame(entry.path());
    if (track.frames.count(frame.frame) != 0) {
      throw InputError(entry.path().string() + ": frame " + std::to_string(frame.frame) + " appears twice in " + poses.string());
    }
    track.frames[frame.frame] = std::move(frame);
  }
  return track;
}

Eigen::Matrix3Xd ProcrustesAligned(const Eigen::Matrix3Xd& points, const Eigen::Matrix3Xd& target) {
  const Eigen::Vector3d mean_points = points.rowwise().mean(), mean_target = target.rowwise().mean();
  const Eigen::Matrix3Xd centred = points.colwise() - mean_points;
  const Eigen::Matrix3Xd centred_target = target.colwise() - mean_target;
  const Eigen::Matrix3d covariance = centred_target * centred.transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d sign = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) sign(2, 2) = -1;
  const Eigen::Matrix3d rotation = svd.matrixU() * sign * svd.matrixV().transpose();
  const double variance = centred.squaredNorm();
  const double scale = variance > 0 ? (svd.singularValues().asDiagonal() * sign).trace() / variance : 1.0;
  return (scale * rotation * centred).colwise() + mean_target;
}

const std::vector<std::string>& FlexionJoints() {
  static const std::vector<std::string> joints = {"LeftLeg", "LeftUpLeg", "LeftForeArm", "RightLeg", "RightUpLeg", "RightForeArm"};
  return joints;
}

std::vector<int> FlexionColumns(const std::vector<std::string>& names, const std::string& joint) {
  const std::string side = joint.rfind("Left", 0) == 0 ? "Left" : "Right";
  std::vector<std::string> centres;
  if (joint == side + "Leg") centres = {side + "UpLeg", side + "Leg", side + "Foot"};
  if (joint == side + "ForeArm") centres = {side + "Arm", side + "ForeArm", side + "Hand"};
  if (joint == side + "UpLeg") centres = {"Spine1", "Hips", side + "UpLeg", side + "Leg"};
  std::vector<int> columns;
  for (const std::string& name : centres) {
    const auto found = std::find(names.begin(), names.end(), name);
    if (found == names.end()) return {};
    columns.push_back(static_cast<int>(found - names.begin()));
  }
  return columns;
}

double FlexionDeg(const Eigen::Matrix3Xd& joints, const std::vector<int>& columns) {
  const size_t n = columns.size();
  if (n < 3) return kNaN;
  const Eigen::Vector3d first = joints.col(columns[1]) - joints.col(columns[0]);
  const Eigen::Vector3d second = joints.col(columns[n - 1]) - joints.col(columns[n - 2]);
  const double cosine = first.normalized().dot(second.normalized());
  return std::isfinite(cosine) ? std::acos(std::clamp(cosine, -1.0, 1.0)) * 180.0 / M_PI : kNaN;
}

Evaluation Evaluate(const GroundTruth& truth, const Track& track, const EvaluationOptions& options) {
  Evaluation result;
  const Eigen::Vector3d up = options.world_up.normalized();
  // Joints both have: ground-truth order, present in every scored track frame.
  std::vector<int> truth_columns;
  for (size_t j = 0; j < truth.joint_names.size(); ++j) {
    bool everywhere = false;
    for (const auto& [number, frame] : track.frames) {
      if (frame.status != "ok") continue;
      everywhere = frame.joints_m.count(truth.joint_names[j]) != 0;
      if (!everywhere) break;
    }
    if (everywhere) {
      result.joints.push_back(truth.joint_names[j]);
      truth_columns.push_back(static_cast<int>(j));
    }
  }
  const bool any_ok = std::any_of(track.frames.begin(), track.frames.end(),
                                  [](const auto& entry) { return entry.second.status == "ok"; });
  if (!any_ok) {
    throw InputError("eval: the track has no frame with status \"ok\" (" + std::to_string(track.frames.size()) +
                     " frames, all lost or without silhouette): nothing to score");
  }
  if (result.joints.empty()) throw InputError("eval: the track and the ground truth share no joint names");
  const int num_joints = static_cast<int>(result.joints.size());
  const int num_frames = static_cast<int>(truth.frames.size());
  result.frames = num_frames;

  // Per ground-truth frame: the scored joints of both (3 x J), or nothing.
  std::vector<std::optional<Eigen::Matrix3Xd>> tracked(num_frames), expected(num_frames);
  for (int i = 0; i < num_frames; ++i) {
    const GroundTruthFrame& truth_frame = truth.frames[i];
    Eigen::Matrix3Xd want(3, num_joints);
    for (int j = 0; j < num_joints; ++j) want.col(j) = truth_frame.joints_m.col(truth_columns[j]);
    expected[i] = want;
    const auto found = track.frames.find(truth_frame.frame);
    if (found == track.frames.end()) {
      result.missing_frames.push_back(truth_frame.frame);
      continue;
    }
    if (found->second.status != "ok") {
      result.failed_frames.emplace_back(truth_frame.frame, found->second.status);
      continue;
    }
    Eigen::Matrix3Xd got(3, num_joints);
    for (int j = 0; j < num_joints; ++j) got.col(j) = found->second.joints_m.at(result.joints[j]);
    tracked[i] = got;
  }

  result.frame_mpjpe_mm.assign(num_frames, kNaN);
  result.frame_pa_mpjpe_mm.assign(num_frames, kNaN);
  Eigen::VectorXd joint_sum = Eigen::VectorXd::Zero(num_joints);
  for (int i = 0; i < num_frames; ++i) {
    if (!tracked[i]) continue;
    ++result.scored_frames;
    const Eigen::VectorXd errors = (*tracked[i] - *expected[i]).colwise().norm();
    joint_sum += errors;
    result.frame_mpjpe_mm[i] = 1000 * errors.mean();
    result.frame_pa_mpjpe_mm[i] = 1000 * (ProcrustesAligned(*tracked[i], *expected[i]) - *expected[i]).colwise().norm().mean();
  }
  result.mpjpe_mm = Mean(result.frame_mpjpe_mm);
  result.pa_mpjpe_mm = Mean(result.frame_pa_mpjpe_mm);
  for (int j = 0; j < num_joints; ++j) {
    result.joint_mpjpe_mm.push_back(result.scored_frames > 0 ? 1000 * joint_sum[j] / result.scored_frames : kNaN);
  }

  // Bone lengths: per bone, the mean absolute error over scored frames that state it.
  std::map<std::string, std::pair<double, int>> length_sums;
  for (int i = 0; i < num_frames; ++i) {
    if (!tracked[i]) continue;
    for (const auto& [bone, length] : track.frames.at(truth.frames[i].frame).bone_lengths_m) {
      const auto want = truth.bone_lengths_m.find(bone);
      if (want == truth.bone_lengths_m.end()) continue;
      length_sums[bone].first += std::abs(length - want->second);
      ++length_sums[bone].second;
    }
  }
  std::vector<double> bone_errors;
  for (const auto& [bone, sum] : length_sums) {
    result.bone_length_errors_mm[bone] = 1000 * sum.first / sum.second;
    bone_errors.push_back(result.bone_length_errors_mm[bone]);
  }
  result.bone_length_error_mm = Mean(bone_errors);

  // Flexion angles of the joints whose centres both have.
  std::vector<double> flexion_errors;
  for (const std::string& joint : FlexionJoints()) {
    const std::vector<int> columns = FlexionColumns(result.joints, joint);
    if (columns.empty()) continue;
    std::vector<double> errors;
    for (int i = 0; i < num_frames; ++i) {
      if (!tracked[i]) continue;
      const double error = std::abs(FlexionDeg(*tracked[i], columns) - FlexionDeg(*expected[i], columns));
      if (std::isfinite(error)) errors.push_back(error);
    }
    result.flexion_errors_deg[joint] = Mean(errors);
    flexion_errors.push_back(result.flexion_errors_deg[joint]);
  }
  result.flexion_error_deg = Mean(flexion_errors);

  // Differences over runs of consecutive scored frames.
  const double fps = truth.fps;
  std::vector<double> acceleration_errors, jerk_track, jerk_truth;
  for (int i = 1; i + 1 < num_frames; ++i) {
    if (!tracked[i - 1] || !tracked[i] || !tracked[i + 1]) continue;
    const Eigen::Matrix3Xd a_track = *tracked[i + 1] - 2 * *tracked[i] + *tracked[i - 1];
    const Eigen::Matrix3Xd a_truth = *expected[i + 1] - 2 * *expected[i] + *expected[i - 1];
    acceleration_errors.push_back(1000 * (a_track - a_truth).colwise().norm().mean());
    if (i + 2 < num_frames && tracked[i + 2]) {
      const double cube = fps * fps * fps;
      jerk_track.push_back(cube * (*tracked[i + 2] - 3 * *tracked[i + 1] + 3 * *tracked[i] - *tracked[i - 1]).colwise().norm().mean());
      jerk_truth.push_back(cube * (*expected[i + 2] - 3 * *expected[i + 1] + 3 * *expected[i] - *expected[i - 1]).colwise().norm().mean());
    }
  }
  result.acceleration_error_mm = Mean(acceleration_errors);
  result.jitter_track = Mean(jerk_track);
  result.jitter_groundtruth = Mean(jerk_truth);

  // Foot skate while the ground truth stands on a foot in two consecutive frames.
  auto column_of = [&](const std::string& name) {
    const auto found = std::find(result.joints.begin(), result.joints.end(), name);
    return found == result.joints.end() ? -1 : static_cast<int>(found - result.joints.begin());
  };
  auto horizontal = [&up](const Eigen::Vector3d& step) { return (step - step.dot(up) * up).norm(); };
  std::vector<double> skate_track, skate_truth;
  for (const std::string& foot : truth.contact_bones) {
    const std::string side = foot.rfind("Left", 0) == 0 ? "Left" : (foot.rfind("Right", 0) == 0 ? "Right" : "");
    const std::vector<int> columns = {column_of(foot), column_of(side + "ToeBase")};
    for (int i = 0; i + 1 < num_frames; ++i) {
      const auto now = truth.frames[i].contacts.find(foot), next = truth.frames[i + 1].contacts.find(foot);
      if (now == truth.frames[i].contacts.end() || next == truth.frames[i + 1].contacts.end() || !now->second ||
          !next->second || !tracked[i] || !tracked[i + 1]) {
        continue;
      }
      double slide_track = std::numeric_limits<double>::infinity(), slide_truth = slide_track;
      for (int column : columns) {
        if (column < 0) continue;
        slide_track = std::min(slide_track, horizontal(tracked[i + 1]->col(column) - tracked[i]->col(column)));
        slide_truth = std::min(slide_truth, horizontal(expected[i + 1]->col(column) - expected[i]->col(column)));
      }
      if (!std::isfinite(slide_track)) continue;
      skate_track.push_back(1000 * slide_track);
      skate_truth.push_back(1000 * slide_truth);
    }
  }
  result.contact_frames = static_cast<int>(skate_track.size());
  result.foot_skate_mm = skate_track.empty() ? 0 : Mean(skate_track);
  result.foot_skate_groundtruth_mm = skate_truth.empty() ? 0 : Mean(skate_truth);

  int agree = 0, compared = 0;
  for (int i = 0; i < num_frames; ++i) {
    if (!tracked[i]) continue;
    const TrackFrame& frame = track.frames.at(truth.frames[i].frame);
    for (const auto& [foot, contact] : truth.frames[i].contacts) {
      const auto found = frame.contacts.find(foot);
      if (found == frame.contacts.end()) continue;
      ++compared;
      agree += found->second == contact;
    }
  }
  if (compared > 0) result.contact_accuracy = static_cast<double>(agree) / compared;
  return result;
}

nlohmann::json EvaluationToJson(const Evaluation& evaluation) {
  nlohmann::json per_joint = nlohmann::json::object();
  for (size_t j = 0; j < evaluation.joints.size(); ++j) per_joint[evaluation.joints[j]] = Finite(evaluation.joint_mpjpe_mm[j]);
  nlohmann::json per_frame = nlohmann::json::array();
  for (size_t i = 0; i < evaluation.frame_mpjpe_mm.size(); ++i) {
    per_frame.push_back({{"index", i}, {"mpjpe_mm", Finite(evaluation.frame_mpjpe_mm[i])},
                         {"pa_mpjpe_mm", Finite(evaluation.frame_pa_mpjpe_mm[i])}});
  }
  nlohmann::json failed = nlohmann::json::array();
  for (const auto& [frame, status] : evaluation.failed_frames) failed.push_back({{"frame", frame}, {"status", status}});
  nlohmann::json bones = nlohmann::json::object();
  for (const auto& [bone, error] : evaluation.bone_length_errors_mm) bones[bone] = Finite(error);
  nlohmann::json flexion = nlohmann::json::object();
  for (const auto& [joint, error] : evaluation.flexion_errors_deg) flexion[joint] = Finite(error);
  return {{"joints", evaluation.joints},
          {"frames", evaluation.frames},
          {"scored_frames", evaluation.scored_frames},
          {"missing_frames", evaluation.missing_frames},
          {"failed_frames", failed},
          {"mpjpe_mm", Finite(evaluation.mpjpe_mm)},
          {"pa_mpjpe_mm", Finite(evaluation.pa_mpjpe_mm)},
          {"bone_length_error_mm", Finite(evaluation.bone_length_error_mm)},
          {"bone_length_errors_mm", bones},
          {"flexion_error_deg", Finite(evaluation.flexion_error_deg)},
          {"flexion_errors_deg", flexion},
          {"acceleration_error_mm_per_frame2", Finite(evaluation.acceleration_error_mm)},
          {"jitter_m_per_s3", {{"track", Finite(evaluation.jitter_track)}, {"groundtruth", Finite(evaluation.jitter_groundtruth)}}},
          {"foot_skate_mm_per_frame", {{"track", Finite(evaluation.foot_skate_mm)}, {"groundtruth", Finite(evaluation.foot_skate_groundtruth_mm)}}},
          {"contact_frames", evaluation.contact_frames},
          {"contact_accuracy", evaluation.contact_accuracy ? nlohmann::json(*evaluation.contact_accuracy) : nlohmann::json(nullptr)},
          {"per_joint_mpjpe_mm", per_joint},
          {"per_frame", per_frame}};
}

}  // namespace mocap
