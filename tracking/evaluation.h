// Scoring a track against ground truth (`mocap eval`): joint position errors with and without
// Procrustes alignment, bone lengths, acceleration, jitter, foot skate during ground-truth
// contact, missing and failed frames, and contact accuracy when the track reports contacts.
//
// The track is the tracker output of DESIGN.md (<out>/poses/<frame>.json with "joints" by name,
// "bone_lengths", optional "contacts" and "fit": {"status": ...}); it is read as JSON, so any
// tracker writing that layout can be scored.
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "capture/sequence.h"

namespace mocap {

struct TrackFrame {
  int frame = 0;
  std::map<std::string, Eigen::Vector3d> joints_m;
  std::map<std::string, double> bone_lengths_m;
  std::map<std::string, bool> contacts;
  // "ok" unless the file says otherwise (fit.status).
  std::string status = "ok";
};

struct Track {
  // By frame number.
  std::map<int, TrackFrame> frames;
};

// Reads <folder>/poses/*.json. Throws InputError naming the file for malformed JSON or values.
Track ReadTrack(const std::filesystem::path& folder);

struct EvaluationOptions {
  // The world's up direction (horizontal slides are measured perpendicular to it).
  Eigen::Vector3d world_up = Eigen::Vector3d::UnitZ();
};

struct Evaluation {
  std::vector<std::string> joints;  // scored joints: in both, ground-truth order
  int frames = 0;                   // ground-truth frames
  int scored_frames = 0;            // tracked with status ok
  std::vector<int> missing_frames;  // no track file
  std::vector<std::pair<int, std::string>> failed_frames;  // status other than ok
  double mpjpe_mm = 0;
  double pa_mpjpe_mm = 0;
  std::vector<double> frame_mpjpe_mm;     // per ground-truth frame; NaN where not scored
  std::vector<double> frame_pa_mpjpe_mm;  // likewise
  std::vector<double> joint_mpjpe_mm;     // per scored joint
  // Mean |track length − true length| over bones both name, and per bone (mm); NaN when none.
  double bone_length_error_mm = 0;
  std::map<std::string, double> bone_length_errors_mm;
  // Mean |track angle − true angle| of the knees, hips and elbows (FlexionDeg) over scored
  // frames, by joint (LeftLeg, LeftUpLeg, LeftForeArm and the right ones), and over those (deg);
  // NaN when the joints are missing.
  double flexion_error_deg = 0;
  std::map<std::string, double> flexion_errors_deg;
  // Mean norm of the difference of second differences (mm per frame²), over joints and frames
  // whose neighbours are scored too.
  double acceleration_error_mm = 0;
  // Mean norm of the third difference (jerk), m/s³, of the track and of the ground truth.
  double jitter_track = 0;
  double jitter_groundtruth = 0;
  // Mean horizontal slide per frame (mm) of each foot while the ground truth says it stands
  // (the slower of ankle and ball), for the track and for the ground truth itself.
  double foot_skate_mm = 0;
  double foot_skate_groundtruth_mm = 0;
  int contact_frames = 0;
  // Share of (frame, foot) pairs where the track's contact agrees with the ground truth's;
  // empty when the track reports none.
  std::optional<double> contact_accuracy;
};

// Scores `track` against `truth`. Throws InputError when they share no joint.
Evaluation Evaluate(const GroundTruth& truth, const Track& track, const EvaluationOptions& options);

// The report as JSON (every field above, per joint and per frame).
nlohmann::json EvaluationToJson(const Evaluation& evaluation);

// The flexion joints scored: knees (LeftLeg), hips (LeftUpLeg), elbows (LeftForeArm), left
// then right.
const std::vector<std::string>& FlexionJoints();
// The columns, in `names`, of the joint centres whose first and last segments meet at a flexion
// joint: the knee's thigh (LeftUpLeg to LeftLeg) and shin (to LeftFoot), the elbow's upper arm
// (LeftArm to LeftForeArm) and forearm (to LeftHand), the hip's trunk downwards (Spine1 to Hips)
// and thigh (LeftUpLeg to LeftLeg); empty for any other joint or when `names` lacks one of them.
std::vector<int> FlexionColumns(const std::vector<std::string>& names, const std::string& joint);
// The angle (degrees, 0 = straight) between the first and the last segment through the
// `columns` of `joints` (3 x J, as FlexionColumns gives them); NaN for a degenerate segment or
// fewer than 3 columns.
double FlexionDeg(const Eigen::Matrix3Xd& joints, const std::vector<int>& columns);

// Similarity (rotation, translation, scale) Procrustes alignment of `points` onto `target`
// (both 3 x N); returns the aligned points.
Eigen::Matrix3Xd ProcrustesAligned(const Eigen::Matrix3Xd& points, const Eigen::Matrix3Xd& target);

}  // namespace mocap
