#include "tracking/evaluation.h"

#include <cmath>
#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "core/error.h"
#include "tests/scratch_folder.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;

// Ground truth of a stick figure walking along x: the feet alternate standing still and
// swinging, the other joints move smoothly.
GroundTruth Walker(int frames) {
  GroundTruth truth;
  truth.fps = 30;
  truth.joint_names = {"Hips", "Spine", "Head", "LeftFoot", "LeftToeBase", "RightFoot", "RightToeBase"};
  truth.bone_lengths_m = {{"Spine", 0.3}, {"LeftLeg", 0.43}};
  truth.contact_bones = {"LeftFoot", "RightFoot"};
  for (int f = 0; f < frames; ++f) {
    GroundTruthFrame frame;
    frame.frame = f;
    const double t = f / truth.fps;
    const double x = 1.2 * t;
    frame.joints_m.resize(3, 7);
    frame.joints_m.col(0) << x, 0, 0.95 + 0.02 * std::sin(6 * t);
    frame.joints_m.col(1) << x, 0, 1.2;
    frame.joints_m.col(2) << x + 0.05, 0, 1.65;
    // Each foot stands for 15 frames, then swings for 15 (catching up 0.6 m).
    for (int side = 0; side < 2; ++side) {
      const int phase = (f + 15 * side) % 30;
      const int cycle = (f + 15 * side) / 30;
      const double stand_x = 1.2 * cycle + 0.3 * side;
      const bool standing = phase < 15;
      const double foot_x = standing ? stand_x : stand_x + 1.2 * (phase - 14) / 16.0;
      const double lift = standing ? 0 : 0.08 * std::sin(M_PI * (phase - 14) / 16.0);
      const double y = side == 0 ? 0.1 : -0.1;
      frame.joints_m.col(3 + 2 * side) << foot_x, y, 0.08 + lift;
      frame.joints_m.col(4 + 2 * side) << foot_x + 0.14, y, 0.02 + lift;
      frame.contacts[side == 0 ? "LeftFoot" : "RightFoot"] = standing;
    }
    truth.frames.push_back(frame);
  }
  return truth;
}

Track TrackOf(const GroundTruth& truth, const std::function<Eigen::Vector3d(int, int, const Eigen::Vector3d&)>& change) {
  Track track;
  for (const GroundTruthFrame& frame : truth.frames) {
    TrackFrame out;
    out.frame = frame.frame;
    for (size_t j = 0; j < truth.joint_names.size(); ++j) {
      out.joints_m[truth.joint_names[j]] = change(frame.frame, static_cast<int>(j), frame.joints_m.col(static_cast<Eigen::Index>(j)));
    }
    out.bone_lengths_m = truth.bone_lengths_m;
    out.contacts = frame.contacts;
    track.frames[frame.frame] = out;
  }
  return track;
}

TEST(EvaluationTest, GroundTruthAsATrackScoresZero) {
  const GroundTruth truth = Walker(90);
  const Evaluation result = Evaluate(truth, TrackOf(truth, [](int, int, const Eigen::Vector3d& p) { return p; }), {});
  EXPECT_EQ(result.joints.size(), 7u);
  EXPECT_EQ(result.scored_frames, 90);
  EXPECT_NEAR(result.mpjpe_mm, 0, 1e-9);
  EXPECT_NEAR(result.pa_mpjpe_mm, 0, 1e-6);
  EXPECT_NEAR(result.bone_length_error_mm, 0, 1e-9);
  EXPECT_NEAR(result.acceleration_error_mm, 0, 1e-9);
  EXPECT_NEAR(result.jitter_track, result.jitter_groundtruth, 1e-9);
  EXPECT_NEAR(result.foot_skate_mm, 0, 1e-9);  // the walker's standing feet do not move
  EXPECT_GT(result.contact_frames, 60);
  ASSERT_TRUE(result.contact_accuracy.has_value());
  EXPECT_DOUBLE_EQ(*result.contact_accuracy, 1.0);
}

TEST(EvaluationTest, GaussianNoiseGivesItsExpectedError) {
  const GroundTruth truth = Walker(300);
  std::mt19937 random(5);
  std::normal_distribution<double> normal(0, 0.01);
  const Evaluation result = Evaluate(truth, TrackOf(truth, [&](int, int, const Eigen::Vector3d& p) {
                                       return Eigen::Vector3d(p + Eigen::Vector3d(normal(random), normal(random), normal(random)));
                                     }),
                                     {});
  // The mean norm of a 3-D Gaussian with sigma 10 mm is 10·2·sqrt(2/π) = 15.96 mm.
  EXPECT_NEAR(result.mpjpe_mm, 15.96, 0.6);
  EXPECT_LT(result.pa_mpjpe_mm, result.mpjpe_mm);
  // Noise shows as jitter well above the ground truth's and as foot skate.
  EXPECT_GT(result.jitter_track, 5 * result.jitter_groundtruth);
  EXPECT_GT(result.foot_skate_mm, 5);
  EXPECT_GT(result.acceleration_error_mm, 20);
}

TEST(EvaluationTest, ElbowBentFurtherThanTheTruthGivesItsFlexionError) {
  // An arm whose elbow bends 30 degrees in the truth and 50 in the track; the walker has no
  // elbows, knees or hips to score.
  GroundTruth truth;
  truth.fps = 30;
  truth.joint_names = {"LeftArm", "LeftForeArm", "LeftHand"};
  const auto arm = [](double flexion_deg) {
    const double angle = flexion_deg * M_PI / 180;
    Eigen::Matrix3Xd joints(3, 3);
    joints.col(0) << 0, 0, 1.4;
    joints.col(1) << 0, 0, 1.1;
    joints.col(2) = joints.col(1) + 0.25 * Eigen::Vector3d(std::sin(angle), 0, -std::cos(angle));
    return joints;
  };
  for (int f = 0; f < 10; ++f) {
    GroundTruthFrame frame;
    frame.frame = f;
    frame.joints_m = arm(30);
    truth.frames.push_back(frame);
  }
  const Eigen::Matrix3Xd bent = arm(50);
  const Evaluation result = Evaluate(truth, TrackOf(truth, [&](int, int j, const Eigen::Vector3d&) {
                                       return Eigen::Vector3d(bent.col(j));
                                     }),
                                     {});
  ASSERT_EQ(result.flexion_errors_deg.size(), 1u);
  EXPECT_NEAR(result.flexion_errors_deg.at("LeftForeArm"), 20.0, 1e-9);
  EXPECT_NEAR(result.flexion_error_deg, 20.0, 1e-9);
  const GroundTruth walker = Walker(10);
  const Evaluation none = Evaluate(walker, TrackOf(walker, [](int, int, const Eigen::Vector3d& p) { return p; }), {});
  EXPECT_TRUE(none.flexion_errors_deg.empty());
  EXPECT_TRUE(std::isnan(none.flexion_error_deg));
}

TEST(EvaluationTest, ProcrustesRemovesASimilarityTransform) {
  const GroundTruth truth = Walker(30);
  const Eigen::Matrix3d rotation = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Evaluation result = Evaluate(truth, TrackOf(truth, [&](int, int, const Eigen::Vector3d& p) {
                                       return Eigen::Vector3d(1.1 * rotation * p + Eigen::Vector3d(0.5, 0, 0));
                                     }),
                                     {});
  EXPECT_GT(result.mpjpe_mm, 100);
  EXPECT_NEAR(result.pa_mpjpe_mm, 0, 1e-6);
}

TEST(EvaluationTest, SlidingFootMissingAndFailedFramesAndWrongContacts) {
  const GroundTruth truth = Walker(60);
  // The left foot (ankle and ball) slides 4 mm per frame along y whenever it stands.
  Track track = TrackOf(truth, [&](int frame, int joint, const Eigen::Vector3d& p) {
    return (joint == 3 || joint == 4) ? Eigen::Vector3d(p + Eigen::Vector3d(0, 0.004 * frame, 0)) : p;
  });
  track.frames.erase(10);
  track.frames[20].status = "lost";
  for (auto& [number, frame] : track.frames) frame.contacts["RightFoot"] = true;
  const Evaluation result = Evaluate(truth, track, {});
  EXPECT_EQ(result.missing_frames, std::vector<int>{10});
  ASSERT_EQ(result.failed_frames.size(), 1u);
  EXPECT_EQ(result.failed_frames[0].second, "lost");
  EXPECT_EQ(result.scored_frames, 58);
  // Half the contact frames are the left foot's (4 mm each), half the right's (0).
  EXPECT_NEAR(result.foot_skate_mm, 2.0, 0.3);
  ASSERT_TRUE(result.contact_accuracy.has_value());
  EXPECT_NEAR(*result.contact_accuracy, 0.75, 0.05);
}

TEST(EvaluationTest, ATrackWithEveryFrameLostSaysSo) {
  const GroundTruth truth = Walker(5);
  Track track = TrackOf(truth, [](int, int, const Eigen::Vector3d& p) { return p; });
  for (auto& [number, frame] : track.frames) frame.status = "lost";
  try {
    Evaluate(truth, track, {});
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("no frame with status \"ok\""), std::string::npos) << error.what();
  }
}

TEST(EvaluationTest, ReadsTrackFilesAndNamesABadOne) {
  const testing::ScratchFolder folder;
  fs::create_directories(folder / "poses");
  std::ofstream(folder / "poses" / "000000.json")
      << R"({"frame": 0, "joints": {"Hips": [0, 0, 1]}, "bone_lengths": {"Spine": 0.31}, "fit": {"status": "ok"}})";
  std::ofstream(folder / "poses" / "000001.json") << R"({"frame": 1, "fit": {"status": "no silhouette"}})";
  const Track track = ReadTrack(folder.Path());
  ASSERT_EQ(track.frames.size(), 2u);
  EXPECT_NEAR(track.frames.at(0).joints_m.at("Hips").z(), 1.0, 0);
  EXPECT_EQ(track.frames.at(1).status, "no silhouette");
  std::ofstream(folder / "poses" / "000002.json") << R"({"frame": 2, "joints": {"Hips": [0, "x", 1]}})";
  try {
    ReadTrack(folder.Path());
    FAIL() << "expected an InputError";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("000002.json"), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find("joints.Hips"), std::string::npos) << error.what();
  }
}

}  // namespace
}  // namespace mocap
