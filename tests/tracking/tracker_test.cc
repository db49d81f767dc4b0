#include "tracking/track_sequence.h"
#include "tracking/tracker.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>
#include <random>

#include <ceres/ceres.h>
#include <ceres/cubic_interpolation.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "capture/camera_rig.h"
#include "capture/sequence.h"
#include "capture/sequence_render.h"
#include "capture/silhouette.h"
#include "core/config.h"
#include "model/model_io.h"
#include "model/pose_io.h"
#include "model/retarget.h"
#include "tracking/evaluation.h"
#include "tracking/physics_options.h"
#include "tracking/silhouette_terms.h"
#include "tests/scratch_folder.h"
#include "tests/tracking/default_model.h"
#include "tests/tracking/rendered_walk.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;

using testing::DefaultModel;
using testing::DefaultRig;
using testing::FastTrackerOptions;
using testing::RenderRingWalk;
using testing::kSource;

// The start of the next frame's solve: the damped velocity carried over as many frames as have
// passed since the last one (a live camera drops frames when the tracker falls behind).
TEST(TrackerTest, PredictionSpansDroppedFrames) {
  const Eigen::VectorXd before = Eigen::Vector2d(1.0, -2.0), previous = Eigen::Vector2d(2.0, -1.0);
  EXPECT_TRUE(PredictPose(previous, nullptr, 0.7, 3, 1).isApprox(previous));
  EXPECT_TRUE(PredictPose(previous, &before, 0.7, 1, 1).isApprox(Eigen::Vector2d(2.7, -0.3)));
  EXPECT_TRUE(PredictPose(previous, &before, 0.7, 3, 1).isApprox(Eigen::Vector2d(4.1, 1.1)));  // two frames dropped
  EXPECT_TRUE(PredictPose(previous, &before, 0.7, 1, 2).isApprox(Eigen::Vector2d(2.35, -0.65)));  // a gap before
}

// An arm an arm check moved to another start is predicted where it now is: the jump is a
// correction, and carried on as velocity it threw the arm as far again past its place (on the
// real recording the next frames' costs then jumped too, and each was rechecked: 12 rechecks
// in 85 frames against 8 without the jump's velocity). The other arm and the root go on moving.
TEST(TrackerTest, AnArmACheckMovedIsPredictedWhereItIs) {
  const BodyModel& model = DefaultModel();
  const Rig& rig = DefaultRig();
  const Eigen::VectorXd before = rig.NeutralParameters();
  Eigen::VectorXd previous = before;
  previous[0] += 0.03;  // the root walked 3 cm
  std::vector<int> left_arm, right_arm;
  for (const auto& [side, indices] : {std::pair{"Left", &left_arm}, std::pair{"Right", &right_arm}}) {
    for (int bone : model.Tree().Subtree(*model.Tree().Find(std::string(side) + "Arm"))) {
      for (int k = 0; k < rig.Joint(bone).NumParameters(); ++k) indices->push_back(rig.ParameterOffset(bone) + k);
    }
  }
  ASSERT_GE(left_arm.size(), 3u);
  for (int index : left_arm) previous[index] += 0.5;    // the check's jump
  for (int index : right_arm) previous[index] += 0.05;  // motion
  Eigen::VectorXd stopped = before;
  StopArmMotion(model, rig, {"Left"}, previous, &stopped);
  const Eigen::VectorXd prediction = PredictPose(previous, &stopped, 0.7, 1, 1);
  for (int index : left_arm) EXPECT_DOUBLE_EQ(prediction[index], previous[index]) << index;
  for (int index : right_arm) EXPECT_NEAR(prediction[index], previous[index] + 0.7 * 0.05, 1e-12) << index;
  EXPECT_NEAR(prediction[0], previous[0] + 0.7 * 0.03, 1e-12);
  // No side named: the velocity is left whole.
  Eigen::VectorXd untouched = before;
  StopArmMotion(model, rig, {}, previous, &untouched);
  EXPECT_EQ(untouched, before);
}

// The initial search's arms-down start: each hand hangs below its shoulder, on its own side of
// the body and clear of it. (A fixed ±1.2 rad turn from the shipped model's rest pose crossed
// the arms in front of the body, and the tracker kept the crossed arms: 107 mm MPJPE on the
// benchmark's hop against 39 mm, scripts/run_benchmark.sh 2026-12-16.)
TEST(TrackerTest, LoweredArmsHangAtTheSides) {
  const BodyModel& model = DefaultModel();
  const BodyShape shape = BodyShape::Mean(model);
  const Eigen::Vector3d up = Eigen::Vector3d::UnitY();  // the model's own up
  Pose rest = Pose::Rest(model);
  // Start from bent arms too: the forearm and hand are straightened.
  for (const char* bone : {"LeftForeArm", "RightForeArm"}) rest.bone_rotations_rad.col(*model.Tree().Find(bone)) << 1.2, 0, 0;
  const Eigen::Matrix3Xd at_rest = JointPositions(model, shape, rest);
  const Pose lowered_pose = LowerArms(model, shape, rest, up, {"Left", "Right"});
  const Eigen::Matrix3Xd lowered = JointPositions(model, shape, lowered_pose);
  const int hips = model.Tree().Root();
  const int left_arm = *model.Tree().Find("LeftArm"), right_arm = *model.Tree().Find("RightArm");
  const Eigen::Vector3d lateral = (at_rest.col(left_arm) - at_rest.col(right_arm)).normalized();
  for (const std::string side : {"Left", "Right"}) {
    const int arm = *model.Tree().Find(side + "Arm"), hand = *model.Tree().Find(side + "Hand");
    const double reach = (lowered.col(hand) - lowered.col(arm)).norm();
    const double sign = side == "Left" ? 1 : -1;
    const double shoulder_out = sign * (lowered.col(arm) - lowered.col(hips)).dot(lateral);
    const double hand_out = sign * (lowered.col(hand) - lowered.col(hips)).dot(lateral);
    const double drop = (lowered.col(arm) - lowered.col(hand)).dot(up);
    EXPECT_GT(drop, std::cos(0.3) * reach) << side;             // hanging, 0.25 rad out
    EXPECT_GT(hand_out - shoulder_out, 0.15 * reach) << side;   // outside the shoulder, not across the body
    EXPECT_LT(hand_out - shoulder_out, 0.35 * reach) << side;   // but not held out
  }
  // Straightened.
  for (const char* bone : {"LeftForeArm", "RightForeArm", "LeftHand", "RightHand"}) {
    EXPECT_TRUE(lowered_pose.bone_rotations_rad.col(*model.Tree().Find(bone)).isZero()) << bone;
  }
  // The other arm is left as it was.
  const Eigen::Matrix3Xd left_only = JointPositions(model, shape, LowerArms(model, shape, rest, up, {"Left"}));
  const int right_hand = *model.Tree().Find("RightHand");
  EXPECT_LT((left_only.col(right_hand) - at_rest.col(right_hand)).norm(), 1e-9);
}

// The mean body standing upright in the world (Z up) at 1 m, the right arm lowered.
Pose StandingWithTheRightArmLowered(const BodyModel& model, const BodyShape& shape) {
  Pose standing = Pose::Rest(model);
  standing.root_rotation_rad = Eigen::Vector3d(M_PI / 2, 0, 0);  // the model's Y up onto the world's Z
  standing.root_translation_m = Eigen::Vector3d(0, 0, 1.0);
  return LowerArms(model, shape, standing, Eigen::Vector3d::UnitZ(), {"Right"});
}

// Fits of the mean body to a four-camera ring's silhouettes of `truth` from chosen starts: the
// fit's cost and how far its left hand ends from the truth's.
class LeftHandFit {
 public:
  explicit LeftHandFit(const Pose& truth)
      : model_(DefaultModel()), rig_(DefaultRig()), shape_(BodyShape::Mean(model_)), options_(FastTrackerOptions()),
        views_(testing::RenderedViews(model_, shape_, truth, testing::TestRing(4), options_.contour_samples)),
        fitter_(model_, rig_, shape_, options_), hand_(*model_.Tree().Find("LeftHand")),
        true_hand_(JointPositions(model_, shape_, truth).col(hand_)) {
    for (const SilhouetteView& view : views_) pointers_.push_back(&view);
  }
  double From(const Pose& start, double* hand_error_mm) const {
    const Eigen::VectorXd parameters = rig_.FromPose(start);
    const PoseFitResult fit = fitter_.Fit(pointers_, parameters, parameters, 1.0, options_.max_iterations);
    *hand_error_mm = 1000 * (JointPositions(model_, shape_, rig_.ToPose(fit.parameters)).col(hand_) - true_hand_).norm();
    return fit.cost;
  }

 private:
  const BodyModel& model_;
  const Rig& rig_;
  const BodyShape shape_;
  const TrackerOptions options_;
  const std::vector<SilhouetteView> views_;
  std::vector<const SilhouetteView*> pointers_;
  const PoseFitter fitter_;
  const int hand_;
  const Eigen::Vector3d true_hand_;
};

// Why the arm check also starts an arm held out sideways (arm_abductions_rad 1.4): a body with
// its left arm raised 75° to the side, seen by a four-camera ring, fitted from the truth but the
// arm hanging. From hanging, the fit leaves the arm folded into the torso's silhouette, where it
// costs nothing, and the hand far from the truth's; from held out it finds the arm, at a lower cost.
TEST(TrackerTest, AnArmRaisedSidewaysIsFoundFromTheWideStartOnly) {
  const BodyModel& model = DefaultModel();
  const BodyShape shape = BodyShape::Mean(model);
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  const Pose standing = StandingWithTheRightArmLowered(model, shape);
  const LeftHandFit fit(LowerArms(model, shape, standing, up, {"Left"}, 75 * M_PI / 180));
  double hanging_mm = 0, held_out_mm = 0;
  const double hanging_cost = fit.From(LowerArms(model, shape, standing, up, {"Left"}, 0.25), &hanging_mm);
  const double held_out_cost = fit.From(LowerArms(model, shape, standing, up, {"Left"}, 1.4), &held_out_mm);
  std::printf("left hand from hanging: %.0f mm (cost %.1f); from held out: %.0f mm (cost %.1f)\n", hanging_mm, hanging_cost,
              held_out_mm, held_out_cost);
  EXPECT_GT(hanging_mm, 150.0);
  EXPECT_LT(held_out_mm, 50.0);
  EXPECT_LT(held_out_cost, hanging_cost);
}

// The twisted-arm start: the upper arm turns about its own length, so the elbow stays and a bent
// forearm's hand swings round the upper arm's line by the twist, at the same distance from it.
TEST(TrackerTest, TwistArmSwingsTheForearmRoundTheUpperArm) {
  const BodyModel& model = DefaultModel();
  const BodyShape shape = BodyShape::Mean(model);
  Pose bent = LowerArms(model, shape, Pose::Rest(model), Eigen::Vector3d::UnitY(), {"Left"}, 1.0);
  bent.bone_rotations_rad.col(*model.Tree().Find("LeftForeArm")) << 1.2, 0, 0;
  const Eigen::Matrix3Xd before = JointPositions(model, shape, bent);
  const Eigen::Matrix3Xd after = JointPositions(model, shape, TwistArm(model, bent, "Left", M_PI / 2));
  const int shoulder = *model.Tree().Find("LeftArm"), elbow = *model.Tree().Find("LeftForeArm");
  const int hand = *model.Tree().Find("LeftHand");
  EXPECT_LT((after.col(elbow) - before.col(elbow)).norm(), 1e-9);
  const Eigen::Vector3d axis = (before.col(elbow) - before.col(shoulder)).normalized();
  const auto across = [&](const Eigen::Matrix3Xd& joints) {
    const Eigen::Vector3d v = joints.col(hand) - joints.col(elbow);
    return Eigen::Vector3d(v - v.dot(axis) * axis);
  };
  const Eigen::Vector3d from = across(before), to = across(after);
  ASSERT_GT(from.norm(), 0.05);  // the forearm is bent well away from the upper arm's line
  EXPECT_NEAR(to.norm(), from.norm(), 1e-9);
  EXPECT_NEAR(std::acos(from.normalized().dot(to.normalized())), M_PI / 2, 1e-6);
  // The other arm and the legs stay.
  const int right_hand = *model.Tree().Find("RightHand");
  EXPECT_LT((after.col(right_hand) - before.col(right_hand)).norm(), 1e-9);
}

// Why the arm recheck also twists the upper arm: a body with its left arm held out and the
// forearm bent, seen by a four-camera ring, fitted from the truth but the upper arm twisted a
// quarter turn. From there the fit keeps the forearm pointing the wrong way; twisted back a
// quarter turn it finds the hand, at a lower cost.
TEST(TrackerTest, AForearmFoldedTheWrongWayIsFoundFromAQuarterTwist) {
  const BodyModel& model = DefaultModel();
  const Rig& rig = DefaultRig();
  const BodyShape shape = BodyShape::Mean(model);
  Pose truth = LowerArms(model, shape, StandingWithTheRightArmLowered(model, shape), Eigen::Vector3d::UnitZ(), {"Left"}, 1.0);
  truth.bone_rotations_rad.col(*model.Tree().Find("LeftForeArm")) << 1.2, 0, 0;
  const LeftHandFit fit(truth);
  for (const double twist : {M_PI / 2, -M_PI / 2}) {
    const Pose wrong = TwistArm(model, truth, "Left", twist);
    double wrong_mm = 0, back_mm = 0;
    const double wrong_cost = fit.From(wrong, &wrong_mm);
    const double back_cost = fit.From(TwistArm(model, rig.ToPose(rig.FromPose(wrong)), "Left", -twist), &back_mm);
    std::printf("twisted %+.2f rad: left hand %.0f mm (cost %.1f); twisted back: %.0f mm (cost %.1f)\n", twist, wrong_mm,
                wrong_cost, back_mm, back_cost);
    EXPECT_GT(wrong_mm, 100.0) << twist;
    EXPECT_LT(back_mm, 40.0) << twist;
    EXPECT_LT(back_cost, wrong_cost) << twist;
  }
}

// The stride start: the forward thigh swings forward (the foot ahead of the hips along the way
// the body faces), the other back by as much; nothing else moves.
TEST(TrackerTest, StrideSwingsOneThighForwardAndTheOtherBack) {
  const BodyModel& model = DefaultModel();
  const BodyShape shape = BodyShape::Mean(model);
  const Pose rest = Pose::Rest(model);
  const Pose stride = Stride(model, rest, "Left", 0.35);
  const Eigen::Matrix3Xd at_rest = JointPositions(model, shape, rest), striding = JointPositions(model, shape, stride);
  const Eigen::Vector3d forward = model.Data().forward_in_model;
  const int left_foot = *model.Tree().Find("LeftFoot"), right_foot = *model.Tree().Find("RightFoot");
  const int left_thigh = *model.Tree().Find("LeftUpLeg");
  const double leg = (at_rest.col(left_thigh) - at_rest.col(left_foot)).norm();
  EXPECT_NEAR((striding.col(left_foot) - at_rest.col(left_foot)).dot(forward), std::sin(0.35) * leg, 0.05 * leg);
  EXPECT_NEAR((striding.col(right_foot) - at_rest.col(right_foot)).dot(forward), -std::sin(0.35) * leg, 0.05 * leg);
  for (int bone = 0; bone < model.NumBones(); ++bone) {
    const std::string& name = model.Data().bone_names[bone];
    if (name == "LeftUpLeg" || name == "RightUpLeg") continue;
    EXPECT_TRUE(stride.bone_rotations_rad.col(bone).isZero()) << name;
  }
  EXPECT_TRUE(Stride(model, rest, "Left", 0.0).bone_rotations_rad.isZero());
}

// Finding a walker in mid-stride, larger than the model's mean, on four cameras: the body faces
// the way it walks. From standing starts the search ranked a pose turned across the walk, legs
// split sideways, as the cheapest, and a larger body than the mean favoured it: 299 mm here
// without the stride starts and with one contender, 22.7 mm with them (2026-12-17); the
// benchmark's male Pose2Sim walk, 230 mm over its first 15 frames, 71 mm with them.
TEST(TrackerTest, FindsAWalkerInMidStrideFacingTheWayTheyWalk) {
  const BodyModel& model = DefaultModel();
  const testing::ScratchFolder folder;
  RenderRingWalk(folder / "seq", 40, 1, 4, 1.08);
  TrackerOptions options = FastTrackerOptions();
  options.window_frames = 1;
  TrackJob job;
  job.sequence = folder / "seq";
  job.out = folder / "track";
  EXPECT_EQ(TrackSequence(job, model, DefaultRig(), options).tracked, 1);
  const Evaluation evaluation = Evaluate(ReadGroundTruth(folder / "seq"), ReadTrack(folder / "track"), {});
  std::printf("walker found in mid-stride: MPJPE %.1f mm\n", evaluation.mpjpe_mm);
  EXPECT_LT(evaluation.mpjpe_mm, 60.0);
}

// The initial window follows a heading in each quarter turn from the first frame's best that has a
// fit of its own (the walker found in mid-stride), keeps the cheapest over the window, and
// summary.json says so.
TEST(TrackerTest, WindowTriesAHeadingPerQuarterTurnAndKeepsTheCheapest) {
  const BodyModel& model = DefaultModel();
  const testing::ScratchFolder folder;
  RenderRingWalk(folder / "seq", 40, 3, 4, 1.08);
  TrackerOptions options = FastTrackerOptions();
  options.window_frames = 3;
  options.body_frames = 0;
  TrackJob job;
  job.sequence = folder / "seq";
  job.out = folder / "track";
  EXPECT_EQ(TrackSequence(job, model, DefaultRig(), options).tracked, 3);
  const nlohmann::json summary = ReadJsonFile(folder / "track" / "summary.json");
  ASSERT_EQ(summary.at("windows").size(), 1u);
  const nlohmann::json& window = summary["windows"][0];
  EXPECT_EQ(window.at("first_frame").get<int>(), 0);
  EXPECT_EQ(window.at("frames").get<int>(), 3);
  const nlohmann::json& hypotheses = window.at("hypotheses");
  // At least the first fit's heading and the one facing away (measured: 2 since the arm check's
  // wide start, 3 before it and again since the trust region change of 2026-12-22; the walker's
  // fits turned across the walk turn back to face along it or away when refitted, and a quarter
  // without a fit of its own has no hypothesis).
  ASSERT_GE(hypotheses.size(), 2u);
  std::vector<Eigen::Vector3d> facings;
  double cheapest = std::numeric_limits<double>::infinity(), chosen_cost = -1;
  int chosen = 0;
  Eigen::Vector3d chosen_facing = Eigen::Vector3d::Zero();
  for (const nlohmann::json& hypothesis : hypotheses) {
    const std::vector<double> facing = hypothesis.at("facing").get<std::vector<double>>();
    facings.emplace_back(facing[0], facing[1], facing[2]);
    std::printf("hypothesis facing (%.2f, %.2f, %.2f) cost %.1f%s\n", facing[0], facing[1], facing[2],
                hypothesis.at("cost").get<double>(), hypothesis.at("chosen").get<bool>() ? " (chosen)" : "");
    cheapest = std::min(cheapest, hypothesis.at("cost").get<double>());
    if (hypothesis.at("chosen").get<bool>()) {
      ++chosen;
      chosen_cost = hypothesis.at("cost").get<double>();
      chosen_facing = facings.back();
    }
  }
  ASSERT_EQ(chosen, 1);
  EXPECT_EQ(chosen_cost, cheapest);
  // The one facing away from the chosen was tried and cost more. The others start a quarter turn
  // apart but are tracked through the window before their facings are written, and a fit started
  // across the walk turns towards facing along it or away (2026-12-22: one ended 42° from the
  // one facing away), so no spacing between them is asserted.
  EXPECT_TRUE(std::any_of(facings.begin(), facings.end(),
                          [&](const Eigen::Vector3d& f) { return f.dot(chosen_facing) < -std::cos(M_PI / 4); }));
}

// The first frame's search, the window's hypotheses, the body fit and the window's refits run
// their independent fits on all threads, and so do the arm recheck's starts after the window;
// the track must not depend on how many: one thread and two give the same poses, bit for bit,
// and the same window costs. Nor on when the masks are read: beside the fit, or all before it
// (`--preload`).
TEST(TrackerTest, TracksTheSameOnOneThreadAndOnTwo) {
  const BodyModel& model = DefaultModel();
  const testing::ScratchFolder folder;
  RenderRingWalk(folder / "seq", 40, 5, 4, 1.08);
  TrackerOptions options = FastTrackerOptions();
  options.window_frames = 3;
  options.body_frames = 2;
  options.body_rounds = 1;
  // After the window: an arm check every frame, and a recheck whenever a frame costs more
  // than the median of the frames before it. Half the headings, to keep three runs short (the
  // sanitizers run this test too).
  options.arm_check_frames = 1;
  options.recheck_cost_ratio = 1.0;
  options.heading_candidates = 4;
  for (const std::string run : {"1", "2", "2_preloaded"}) {
    options.threads = run == "1" ? 1 : 2;
    TrackJob job;
    job.sequence = folder / "seq";
    job.out = folder / ("track" + run);
    job.preload = run == "2_preloaded";
    EXPECT_EQ(TrackSequence(job, model, DefaultRig(), options).tracked, 5);
  }
  const auto windows = [&folder](const std::string& run) {
    return ReadJsonFile(folder / ("track" + run) / "summary.json").at("windows");
  };
  for (const std::string run : {"2", "2_preloaded"}) {
    EXPECT_EQ(windows("1"), windows(run)) << run;
    for (const char* file : {"000000.json", "000001.json", "000002.json", "000003.json", "000004.json"}) {
      const nlohmann::json one = ReadJsonFile(folder / "track1" / "poses" / file);
      const nlohmann::json other = ReadJsonFile(folder / ("track" + run) / "poses" / file);
      for (const char* key : {"joints", "root", "joint_rotations", "bone_lengths", "shape"}) {
        EXPECT_EQ(one.at(key), other.at(key)) << run << ": " << file << ": " << key;
      }
    }
  }
}

// The model points cover the body evenly and keep a share on every bone. Every 16th vertex of
// the shipped mesh, as before, put 31 % of the points on the head and 12 % on each hand (the
// mesh is densest there), and lost tracks on the benchmark at some point counts.
TEST(PoseFitterTest, ModelPointsAreSpreadOverTheBodyWithAShareOnEveryBone) {
  const BodyModel& model = DefaultModel();
  const Eigen::Matrix3Xd& vertices = model.Data().mean_vertices_m;
  const std::vector<int>& dominant = model.MainBones();  // the bone that moves each vertex most
  // The farthest any vertex lies from its nearest point.
  const auto reach = [&](const std::vector<int>& points) {
    double farthest = 0;
    for (int v = 0; v < model.NumVertices(); ++v) {
      double nearest = std::numeric_limits<double>::infinity();
      for (int p : points) nearest = std::min(nearest, (vertices.col(v) - vertices.col(p)).squaredNorm());
      farthest = std::max(farthest, nearest);
    }
    return std::sqrt(farthest);
  };
  const std::vector<int> spread = SpreadVertices(model, 800, 8);
  ASSERT_EQ(spread.size(), 800u);
  EXPECT_TRUE(std::is_sorted(spread.begin(), spread.end()));
  EXPECT_EQ(std::adjacent_find(spread.begin(), spread.end()), spread.end());  // no vertex twice
  std::vector<int> strided;
  for (int v = 0; v < model.NumVertices(); v += 16) strided.push_back(v);
  const double spread_reach = reach(spread), strided_reach = reach(strided);
  std::printf("farthest vertex from a point: spread %.1f mm, every 16th vertex %.1f mm (%zu points)\n",
              1000 * spread_reach, 1000 * strided_reach, strided.size());
  EXPECT_LT(spread_reach, 0.7 * strided_reach);
  std::vector<int> per_bone(model.NumBones(), 0), owned(model.NumBones(), 0);
  for (int v = 0; v < model.NumVertices(); ++v) ++owned[dominant[v]];
  for (int p : spread) ++per_bone[dominant[p]];
  for (int bone = 0; bone < model.NumBones(); ++bone) {
    EXPECT_GE(per_bone[bone], std::min(8, owned[bone])) << model.Tree().Name(bone);
  }
  // Without the share the small bones get few, and with more than there are vertices, all.
  const std::vector<int> even = SpreadVertices(model, 800, 0);
  const int finger = *model.Tree().Find("LeftHandFinger1");
  EXPECT_LT(std::count_if(even.begin(), even.end(), [&](int p) { return dominant[p] == finger; }), 8);
  EXPECT_EQ(SpreadVertices(model, model.NumVertices() + 5, 8).size(), static_cast<size_t>(model.NumVertices()));
  // The shares never make more points than asked for.
  EXPECT_EQ(SpreadVertices(model, 100, 8).size(), 100u);
}

TEST(PoseFitterTest, PointJacobianMatchesFiniteDifferences) {
  const BodyModel& model = DefaultModel();
  const Rig& rig = DefaultRig();
  TrackerOptions options;
  options.model_points = 200;
  const PoseFitter fitter(model, rig, BodyShape::Mean(model), options);
  std::mt19937 random(3);
  std::normal_distribution<double> normal(0, 0.3);
  Eigen::VectorXd lower, upper;
  rig.Bounds(&lower, &upper);
  Eigen::VectorXd parameters(rig.NumParameters());
  for (Eigen::Index i = 0; i < parameters.size(); ++i) parameters[i] = normal(random);
  parameters = parameters.cwiseMax(lower).cwiseMin(upper);
  Eigen::Matrix3Xd points;
  Eigen::MatrixXd jacobian;
  fitter.PointsAndJacobian(parameters.data(), &points, &jacobian);
  ASSERT_EQ(jacobian.rows(), 3 * points.cols());
  double worst = 0;
  for (Eigen::Index k = 0; k < parameters.size(); ++k) {
    const double step = 1e-5;
    Eigen::VectorXd plus = parameters, minus = parameters;
    plus[k] += step;
    minus[k] -= step;
    const Eigen::Matrix3Xd difference = (fitter.ModelPoints(plus) - fitter.ModelPoints(minus)) / (2 * step);
    const Eigen::VectorXd numeric = Eigen::Map<const Eigen::VectorXd>(difference.data(), difference.size());
    worst = std::max(worst, (jacobian.col(k) - numeric).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 1e-6);
}

// Silhouettes of a slightly different pose than the parameters, so every term is active: dots
// around the points of `truth` in a two-camera ring, and the parameters near it; a fitter of
// 150 points and 60 contour samples a view.
struct DottedScene {
  TrackerOptions options;
  std::unique_ptr<PoseFitter> fitter;
  Eigen::VectorXd truth, parameters;
  std::vector<SilhouetteView> views;
  std::vector<const SilhouetteView*> pointers;
};

void MakeDottedScene(DottedScene* scene) {
  const Rig& rig = DefaultRig();
  scene->options.model_points = 150;
  scene->options.contour_samples = 60;
  scene->fitter = std::make_unique<PoseFitter>(DefaultModel(), rig, BodyShape::Mean(DefaultModel()), scene->options);
  const PoseFitter& fitter = *scene->fitter;
  RingRigOptions ring;
  ring.num_cameras = 2;
  ring.width_px = 120;
  ring.height_px = 200;
  const Calibration cameras = RingRig(ring);
  Pose pose = Pose::Rest(DefaultModel());
  pose.root_rotation_rad = Eigen::Vector3d(M_PI / 2, 0, 0);
  pose.root_translation_m = Eigen::Vector3d(0, 0, 1.0);
  scene->truth = rig.FromPose(pose);
  scene->parameters = scene->truth;
  std::mt19937 random(9);
  std::normal_distribution<double> normal(0, 0.05);
  for (Eigen::Index i = 0; i < scene->parameters.size(); ++i) scene->parameters[i] += normal(random);
  Eigen::VectorXd lower, upper;
  rig.Bounds(&lower, &upper);
  scene->parameters = scene->parameters.cwiseMax(lower + Eigen::VectorXd::Constant(lower.size(), 1e-3))
                          .cwiseMin(upper - Eigen::VectorXd::Constant(upper.size(), 1e-3));
  const Eigen::Matrix3Xd points = fitter.ModelPoints(scene->truth);
  scene->views.reserve(cameras.cameras.size());
  for (const Camera& camera : cameras.cameras) {
    cv::Mat mask(camera.intrinsics.height_px, camera.intrinsics.width_px, CV_8U, cv::Scalar(0));
    for (Eigen::Index i = 0; i < points.cols(); ++i) {
      const Eigen::Vector2d pixel = ProjectWorldPoint(camera, Eigen::Vector3d(points.col(i)));
      cv::circle(mask, cv::Point(static_cast<int>(pixel.x()), static_cast<int>(pixel.y())), 3, cv::Scalar(255), cv::FILLED);
    }
    scene->views.emplace_back(camera, mask, scene->options.contour_samples);
  }
  for (const SilhouetteView& view : scene->views) scene->pointers.push_back(&view);
}

// The mean body standing with its right arm lowered, seen by a four-camera ring, and a start
// off from it by a few centimetres and about 0.1 rad on every joint.
struct PerturbedStanding {
  PerturbedStanding()
      : shape(BodyShape::Mean(DefaultModel())),
        truth(StandingWithTheRightArmLowered(DefaultModel(), shape)),
        views(testing::RenderedViews(DefaultModel(), shape, truth, testing::TestRing(4), FastTrackerOptions().contour_samples)),
        start(DefaultRig().FromPose(truth)) {
    for (const SilhouetteView& view : views) pointers.push_back(&view);
    start.head<3>() += Eigen::Vector3d(0.05, -0.04, 0.03);
    std::mt19937 random(5);
    std::normal_distribution<double> normal(0, 0.1);
    for (Eigen::Index i = 6; i < start.size(); ++i) start[i] += normal(random);
  }
  const BodyShape shape;
  const Pose truth;
  const std::vector<SilhouetteView> views;
  std::vector<const SilhouetteView*> pointers;
  Eigen::VectorXd start;
};

// The arm recheck runs when a frame's cost jumps above the recent frames'. When the recheck
// finds nothing that brings it back, the silhouettes themselves cost more now (on the real
// recording the person's outline changed over a few frames), and the frames after it are
// compared with that cost: without that, each of them was rechecked in turn (eight more fits a
// frame) until the median caught up. Here a square that no model point can cover joins every
// view from the fifth frame on.
TEST(TrackerTest, ACostThatStaysHighAfterItsRecheckIsTheNewLevel) {
  const BodyModel& model = DefaultModel();
  const BodyShape shape = BodyShape::Mean(model);
  const Pose standing = StandingWithTheRightArmLowered(model, shape);
  TrackerOptions options = FastTrackerOptions();
  options.window_frames = 3;
  options.body_frames = 0;
  options.arm_check_frames = 0;  // only the recheck adds fits
  const Calibration ring = testing::TestRing(4);
  const std::vector<SilhouetteView> plain = testing::RenderedViews(model, shape, standing, ring, options.contour_samples);
  const auto views_of = [&](bool blotted) {
    std::vector<SilhouetteView> views;
    for (const SilhouetteView& view : plain) {
      cv::Mat mask = view.Mask().clone();
      if (blotted) cv::rectangle(mask, cv::Rect(10, 10, 40, 40), cv::Scalar(255), cv::FILLED);
      views.emplace_back(view.GetCamera(), mask, options.contour_samples);
    }
    return views;
  };
  Tracker tracker(model, DefaultRig(), shape, options, Eigen::Vector3d::UnitZ());
  std::vector<TrackedFrame> frames;
  for (int frame = 0; frame < 12; ++frame) {
    for (TrackedFrame& done : tracker.Track(frame, views_of(frame >= 5))) frames.push_back(std::move(done));
  }
  for (TrackedFrame& done : tracker.Finish()) frames.push_back(std::move(done));
  ASSERT_EQ(frames.size(), 12u);
  // A recheck's eight fits come on top of the frame's own.
  const int own = options.max_iterations * options.correspondence_rounds;
  std::vector<int> rechecked;
  for (const TrackedFrame& frame : frames) {
    EXPECT_EQ(frame.status, "ok") << frame.frame;
    if (frame.frame >= options.window_frames && frame.iterations > 2 * own) rechecked.push_back(frame.frame);
  }
  std::printf("frames rechecked:");
  for (int frame : rechecked) std::printf(" %d", frame);
  std::printf("; costs: %.0f before the square, %.0f after\n", frames[4].cost, frames[11].cost);
  EXPECT_GT(frames[11].cost, 1.5 * frames[4].cost);
  EXPECT_EQ(rechecked, std::vector<int>{5});
}

// Each solve of a fit starts from the trust region the one before it ended with: from Ceres' own
// start (1e4, a Gauss–Newton step) every solve had its first 3–4 steps turned down, and a fit
// spent a third of its iterations on them.
TEST(PoseFitterTest, LaterSolvesStartFromTheTrustRegionTheOneBeforeEndedWith) {
  const PerturbedStanding scene;
  TrackerOptions options = FastTrackerOptions();
  options.max_iterations = 10;
  const auto rejected = [&](double radius, int rounds) {
    options.trust_region_radius = radius;
    options.correspondence_rounds = rounds;
    const PoseFitResult fit = PoseFitter(DefaultModel(), DefaultRig(), scene.shape, options)
                                  .Fit(scene.pointers, scene.start, scene.start, 0.0, options.max_iterations);
    EXPECT_EQ(fit.iterations, rounds * options.max_iterations);
    return fit.rejected_steps;
  };
  const int first_solve = rejected(1e4, 1);
  EXPECT_GE(first_solve, 3);
  // Three more solves from where the first ended add at most a step turned down each.
  EXPECT_LE(rejected(1e4, 4), first_solve + 3);
  // The shipped start turns down few from the beginning.
  EXPECT_LE(rejected(TrackerOptions().trust_region_radius, 4), 4);
}

// The frame cost's gradient (inside and coverage terms through Ceres' robust losses) against
// central differences, with the correspondences held fixed.
TEST(PoseFitterTest, CostGradientMatchesFiniteDifferences) {
  DottedScene scene;
  MakeDottedScene(&scene);
  const PoseFitter& fitter = *scene.fitter;
  const Eigen::VectorXd& parameters = scene.parameters;
  Eigen::VectorXd gradient;
  const double cost = fitter.Cost(scene.pointers, parameters, &gradient);
  ASSERT_GT(cost, 0);
  ASSERT_EQ(gradient.size(), parameters.size());
  double worst = 0, largest = 0;
  for (Eigen::Index k = 0; k < parameters.size(); ++k) {
    const double step = 1e-6;
    Eigen::VectorXd plus = parameters, minus = parameters;
    plus[k] += step;
    minus[k] -= step;
    const double numeric = (fitter.Cost(scene.pointers, plus, nullptr, &parameters) -
                            fitter.Cost(scene.pointers, minus, nullptr, &parameters)) /
                           (2 * step);
    worst = std::max(worst, std::abs(gradient[k] - numeric));
    largest = std::max(largest, std::abs(numeric));
  }
  EXPECT_GT(largest, 1.0);
  EXPECT_LT(worst, 1e-3 * largest);
}

// What a silhouette block gives Ceres: its cost ½|r|², gradient Jᵀr and Gauss-Newton matrix JᵀJ,
// the blocks' Jacobians side by side.
struct LeastSquaresModel {
  double cost = 0;
  Eigen::VectorXd gradient;
  Eigen::MatrixXd normal;
};

LeastSquaresModel EvaluateBlock(const ceres::CostFunction& cost, const Eigen::VectorXd& parameters, int split) {
  const int n = static_cast<int>(parameters.size());
  std::vector<const double*> blocks = {parameters.data()};
  if (split > 0) blocks.push_back(parameters.data() + split);
  const int rows = cost.num_residuals();
  Eigen::VectorXd residuals(rows);
  std::vector<std::vector<double>> storage;
  std::vector<double*> jacobians;
  for (int size : cost.parameter_block_sizes()) {
    storage.emplace_back(static_cast<size_t>(rows) * size);
    jacobians.push_back(storage.back().data());
  }
  EXPECT_TRUE(cost.Evaluate(blocks.data(), residuals.data(), jacobians.data()));
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Eigen::MatrixXd jacobian(rows, n);
  int column = 0;
  for (size_t b = 0; b < storage.size(); ++b) {
    const int size = cost.parameter_block_sizes()[b];
    jacobian.middleCols(column, size) = Eigen::Map<const RowMajor>(storage[b].data(), rows, size);
    column += size;
  }
  LeastSquaresModel model{0.5 * residuals.squaredNorm(), jacobian.transpose() * residuals,
                          jacobian.transpose() * jacobian};
  Eigen::VectorXd alone(rows);
  EXPECT_TRUE(cost.Evaluate(blocks.data(), alone.data(), nullptr));
  EXPECT_NEAR(0.5 * alone.squaredNorm(), model.cost, 1e-9 * model.cost) << "the cost without Jacobians";
  return model;
}

// The normal form (n + 1 rows) is the rows form's least-squares model: the same cost, gradient and
// JᵀJ, with one parameter block and with two (a body fit's pose and body), in 2 x 100 fewer rows.
TEST(SilhouetteCostTest, NormalFormKeepsTheRowsFormsModel) {
  DottedScene scene;
  MakeDottedScene(&scene);
  const PoseFitter& fitter = *scene.fitter;
  const TrackerOptions& options = scene.options;
  const int n = DefaultRig().NumParameters();
  Eigen::Matrix3Xd normals;
  const Eigen::Matrix3Xd points = fitter.ModelPoints(scene.parameters, &normals);
  const PointFunction function = [&fitter](const double* p, Eigen::Matrix3Xd* out, Eigen::MatrixXd* jacobian) {
    fitter.PointsAndJacobian(p, out, jacobian);
  };
  for (int split : {0, 6}) {
    const std::vector<int> sizes = split > 0 ? std::vector<int>{split, n - split} : std::vector<int>{n};
    const std::unique_ptr<ceres::CostFunction> rows(MakeSilhouetteCost(
        function, sizes, scene.pointers, points, normals, options, options.coverage_loss_px, SilhouetteForm::kRows));
    const std::unique_ptr<ceres::CostFunction> normal(MakeSilhouetteCost(
        function, sizes, scene.pointers, points, normals, options, options.coverage_loss_px, SilhouetteForm::kNormal));
    EXPECT_EQ(normal->num_residuals(), n + 1);
    EXPECT_GT(rows->num_residuals(), 2 * options.model_points);
    const LeastSquaresModel expected = EvaluateBlock(*rows, scene.parameters, split);
    const LeastSquaresModel actual = EvaluateBlock(*normal, scene.parameters, split);
    ASSERT_GT(expected.cost, 0);
    EXPECT_NEAR(actual.cost, expected.cost, 1e-9 * expected.cost) << "split " << split;
    EXPECT_LT((actual.gradient - expected.gradient).cwiseAbs().maxCoeff(), 1e-8 * expected.gradient.cwiseAbs().maxCoeff())
        << "split " << split;
    EXPECT_LT((actual.normal - expected.normal).cwiseAbs().maxCoeff(), 1e-8 * expected.normal.cwiseAbs().maxCoeff())
        << "split " << split;
  }
}

// The joint prior: a residual on each twist-prior joint's turn about its bone and on each
// bend-prior hinge's angle, none elsewhere.
TEST(PoseFitterTest, JointPriorHoldsTheRigsTwistAndBendJoints) {
  const Rig& rig = DefaultRig();
  TrackerOptions options;
  options.twist_prior_weight = options.bend_prior_weight = 0;
  EXPECT_EQ(NewJointPrior(rig, options), nullptr);
  options.twist_prior_weight = 40;
  options.bend_prior_weight = 8;
  std::unique_ptr<ceres::CostFunction> prior(NewJointPrior(rig, options));
  ASSERT_NE(prior, nullptr);
  ASSERT_EQ(prior->num_residuals(), rig.NumParameters());
  Eigen::VectorXd parameters = Eigen::VectorXd::Constant(rig.NumParameters(), 0.5);
  Eigen::VectorXd residuals(rig.NumParameters());
  const double* blocks[] = {parameters.data()};
  ASSERT_TRUE(prior->Evaluate(blocks, residuals.data(), nullptr));
  const std::vector<int> twists = rig.TwistParameters(), bends = rig.BendParameters();
  ASSERT_FALSE(twists.empty());
  ASSERT_EQ(bends.size(), 2u) << "the elbows";
  // The bend prior holds an elbow at its relaxed bend (Rig::NeutralParameters).
  const Eigen::VectorXd neutral = rig.NeutralParameters();
  for (int i = 0; i < rig.NumParameters(); ++i) {
    const bool twist = std::find(twists.begin(), twists.end(), i) != twists.end();
    const bool bend = std::find(bends.begin(), bends.end(), i) != bends.end();
    EXPECT_NEAR(residuals[i], twist ? 20.0 : bend ? 8 * (0.5 - neutral[i]) : 0.0, 1e-12) << "parameter " << i;
  }
}

// A pinhole camera of the given size, centred.
Camera SmallCamera(int width_px, int height_px) {
  Camera camera;
  camera.intrinsics.fx = camera.intrinsics.fy = 100;
  camera.intrinsics.cx = 0.5 * (width_px - 1);
  camera.intrinsics.cy = 0.5 * (height_px - 1);
  camera.intrinsics.width_px = width_px;
  camera.intrinsics.height_px = height_px;
  return camera;
}

TEST(SilhouetteViewTest, OutsideDistanceAndItsGradient) {
  const Camera camera = SmallCamera(100, 80);
  cv::Mat mask(80, 100, CV_8U, cv::Scalar(0));
  cv::circle(mask, cv::Point(50, 40), 15, cv::Scalar(255), cv::FILLED);
  const SilhouetteView view(camera, mask, 40);
  EXPECT_EQ(view.ContourSamples().size(), 40u);
  EXPECT_NEAR(view.OutsideDistance(50, 40), 0, 1e-9);
  EXPECT_NEAR(view.OutsideDistance(80, 40), 15, 1.0);
  // Beyond the image the border's distance grows by the distance to the border.
  EXPECT_NEAR(view.OutsideDistance(-10, 40), view.OutsideDistance(0, 40) + 10, 1e-9);
  for (const Eigen::Vector2d& point : {Eigen::Vector2d(75.3, 41.2), Eigen::Vector2d(20.7, 12.1), Eigen::Vector2d(-5.5, 30.2),
                                       Eigen::Vector2d(60.2, 95.0)}) {
    double dx = 0, dy = 0;
    view.OutsideDistance(point.x(), point.y(), &dx, &dy);
    const double h = 1e-5;
    EXPECT_NEAR(dx, (view.OutsideDistance(point.x() + h, point.y()) - view.OutsideDistance(point.x() - h, point.y())) / (2 * h), 1e-4);
    EXPECT_NEAR(dy, (view.OutsideDistance(point.x(), point.y() + h) - view.OutsideDistance(point.x(), point.y() - h)) / (2 * h), 1e-4);
    EXPECT_GT(std::hypot(dx, dy), 0.5);  // a distance field's slope is about 1 outside
  }
}

// A silhouette the image's border cuts: the person goes on out of view. No contour samples lie
// on the border (there the outline is the image's edge), and the distance is to wherever the
// person may be: the silhouette, or anywhere beyond the image, where nothing is seen.
TEST(SilhouetteViewTest, APersonCutByTheImagesBorderMayGoOnBeyondIt) {
  const Camera camera = SmallCamera(100, 80);
  cv::Mat mask(80, 100, CV_8U, cv::Scalar(0));
  cv::rectangle(mask, cv::Point(0, 30), cv::Point(20, 59), cv::Scalar(255), cv::FILLED);  // cut by the left border
  const SilhouetteView view(camera, mask, 30);
  EXPECT_TRUE(view.ReachesBorder());
  EXPECT_EQ(view.ContourSamples().size(), 30u);
  for (const Eigen::Vector2d& sample : view.ContourSamples()) EXPECT_GT(sample.x(), 0) << sample.transpose();
  EXPECT_NEAR(view.OutsideDistance(50, 45), 29, 1.0);  // to the silhouette
  EXPECT_NEAR(view.OutsideDistance(60, 4), 5, 1.0);    // to the top border, nearer than the silhouette
  EXPECT_LE(view.OutsideDistance(-25, 10), 1.0);       // beyond the image nothing costs
  EXPECT_EQ(view.OutsideDistance(-25, 10), view.OutsideDistance(0, 10));
  for (const Eigen::Vector2d& point : {Eigen::Vector2d(40.3, 45.6), Eigen::Vector2d(60.2, 20.7), Eigen::Vector2d(30.1, 70.4)}) {
    double dx = 0, dy = 0;
    view.OutsideDistance(point.x(), point.y(), &dx, &dy);
    const double h = 1e-5;
    EXPECT_NEAR(dx, (view.OutsideDistance(point.x() + h, point.y()) - view.OutsideDistance(point.x() - h, point.y())) / (2 * h), 1e-4)
        << point.transpose();
    EXPECT_NEAR(dy, (view.OutsideDistance(point.x(), point.y() + h) - view.OutsideDistance(point.x(), point.y() - h)) / (2 * h), 1e-4)
        << point.transpose();
    EXPECT_GT(std::hypot(dx, dy), 0.5) << point.transpose();
  }
  // A silhouette clear of the border keeps the person in view: the cost grows beyond the image.
  cv::Mat inside(80, 100, CV_8U, cv::Scalar(0));
  cv::rectangle(inside, cv::Point(1, 30), cv::Point(20, 59), cv::Scalar(255), cv::FILLED);
  const SilhouetteView clear(camera, inside, 30);
  EXPECT_FALSE(clear.ReachesBorder());
  EXPECT_NEAR(clear.OutsideDistance(-25, 45), 26, 1e-6);
}

// A walker whose lower legs leave two of four views at the image's bottom edge, fitted from the
// truth: the legs stay where they are, as well placed as when every view sees them whole. With
// the view's edge a wall (the cost growing beyond it), the fit pulled the legs up into the cut
// views: the feet 561 mm off, against 4.8 mm now and with the views whole (2026-12-24).
TEST(PoseFitterTest, ALegCutByTheImagesBorderStaysWhereItIs) {
  const BodyModel& model = DefaultModel();
  const Rig& rig = DefaultRig();
  const BodyShape shape = BodyShape::Mean(model);
  const TrackerOptions options = FastTrackerOptions();
  const Pose truth = Stride(model, StandingWithTheRightArmLowered(model, shape), "Left", 0.35);
  const Eigen::Matrix3Xd joints = JointPositions(model, shape, truth);
  const int left_knee = *model.Tree().Find("LeftLeg"), right_knee = *model.Tree().Find("RightLeg");
  const int left_foot = *model.Tree().Find("LeftFoot"), right_foot = *model.Tree().Find("RightFoot");
  const Calibration whole = testing::TestRing(4);
  Calibration cut = whole;
  for (const int c : {0, 1}) {  // each image ends at the higher knee
    Camera& camera = cut.cameras[c];
    const double knees = std::min(ProjectWorldPoint(camera, joints.col(left_knee)).y(), ProjectWorldPoint(camera, joints.col(right_knee)).y());
    ASSERT_GT(knees, 100);
    camera.intrinsics.height_px = static_cast<int>(knees);
  }
  const auto feet_error_mm = [&](const Calibration& calibration) {
    const std::vector<SilhouetteView> views = testing::RenderedViews(model, shape, truth, calibration, options.contour_samples);
    std::vector<const SilhouetteView*> pointers;
    for (const SilhouetteView& view : views) pointers.push_back(&view);
    const PoseFitter fitter(model, rig, shape, options);
    const Eigen::VectorXd start = rig.FromPose(truth);
    const PoseFitResult fit = fitter.Fit(pointers, start, start, 1.0, options.max_iterations);
    const Eigen::Matrix3Xd fitted = JointPositions(model, shape, rig.ToPose(fit.parameters));
    return 500 * ((fitted.col(left_foot) - joints.col(left_foot)).norm() + (fitted.col(right_foot) - joints.col(right_foot)).norm());
  };
  const double whole_mm = feet_error_mm(whole), cut_mm = feet_error_mm(cut);
  std::printf("feet off the truth: %.1f mm with every view whole, %.1f mm with two cut at the knees\n", whole_mm, cut_mm);
  EXPECT_LT(cut_mm, whole_mm + 5.0);
}

// A rendered walk seen by six cameras, tracked from nothing: the person is found and followed.
// Inside the silhouette the lookup skips the interpolation where its 4 x 4 samples are all 0:
// everywhere, on and beyond the image's border too, it gives exactly the interpolated value and
// gradient of the distance field.
TEST(SilhouetteViewTest, LookupSkipsOnlyWhereTheInterpolationIsZero) {
  const Camera camera = SmallCamera(60, 40);
  cv::Mat mask(40, 60, CV_8U, cv::Scalar(0));
  cv::circle(mask, cv::Point(30, 20), 12, cv::Scalar(255), cv::FILLED);
  cv::rectangle(mask, cv::Point(0, 0), cv::Point(9, 14), cv::Scalar(255), cv::FILLED);  // touches two borders
  const SilhouetteView view(camera, mask, 20);
  // The silhouette reaches the border, so the field is the distance to it or to beyond the image.
  const cv::Mat distance = OutsideDistanceOrBeyondImage(mask);
  const ceres::Grid2D<float, 1> grid(distance.ptr<float>(), 0, distance.rows, 0, distance.cols);
  const ceres::BiCubicInterpolator<ceres::Grid2D<float, 1>> interpolator(grid);
  int zero = 0;
  for (double y = 0; y <= 39; y += 0.37) {
    for (double x = 0; x <= 59; x += 0.37) {
      double expected = 0, d_row = 0, d_column = 0, dx = 0, dy = 0;
      interpolator.Evaluate(y, x, &expected, &d_row, &d_column);
      const double value = view.OutsideDistance(x, y, &dx, &dy);
      ASSERT_EQ(value, std::max(0.0, expected)) << x << ", " << y;
      if (expected >= 0) {
        ASSERT_EQ(dx, d_column) << x << ", " << y;
        ASSERT_EQ(dy, d_row) << x << ", " << y;
      }
      zero += value == 0;
    }
  }
  EXPECT_GT(zero, 1000) << "points inside, where the lookup is skipped";
}

TEST(TrackerTest, FollowsARenderedWalkFromTheSilhouettesAlone) {
  const BodyModel& model = DefaultModel();
  const testing::ScratchFolder folder;
  RenderRingWalk(folder / "seq", 10, 8);
  const TrackerOptions options = FastTrackerOptions();
  TrackJob job;
  job.sequence = folder / "seq";
  job.out = folder / "track";
  const SequenceTrackStats stats = TrackSequence(job, model, DefaultRig(), options);
  EXPECT_EQ(stats.frames, 8);
  EXPECT_EQ(stats.tracked, 8);
  const Evaluation evaluation = Evaluate(ReadGroundTruth(folder / "seq"), ReadTrack(folder / "track"), {});
  EXPECT_EQ(evaluation.scored_frames, 8);
  // Measured 21.4 mm, bone lengths 3.1 mm (2026-12-15; 46.6 mm before the initial window); the
  // bounds leave room for other compilers and CPUs.
  std::printf("tracked walk: MPJPE %.1f mm, PA-MPJPE %.1f mm, bone length error %.1f mm\n", evaluation.mpjpe_mm,
              evaluation.pa_mpjpe_mm, evaluation.bone_length_error_mm);
  EXPECT_LT(evaluation.mpjpe_mm, 45.0);
  EXPECT_LT(evaluation.bone_length_error_mm, 10.0);
  // The summary says how the body was measured, the shipped model's length components included.
  const std::string method = ReadJsonFile(folder / "track" / "summary.json").at("body_estimation").at("method");
  ASSERT_GT(model.LengthComponents().cols(), 0);
  EXPECT_NE(method.find("proportion prior"), std::string::npos) << method;
}

// `mocap track --physics` end to end: the frames are refined over a window before they are
// written, each says so, the contacts are there, and the track stays on the walk.
TEST(TrackerTest, TracksWithThePhysicsRefinement) {
  const BodyModel& model = DefaultModel();
  const testing::ScratchFolder folder;
  RenderRingWalk(folder / "seq", 10, 8);
  PhysicsOptions physics = ReadPhysicsOptions(kSource / "configs" / "physics.json");
  ASSERT_GT(physics.refine.window_frames, 0) << "the shipped config refines";
  physics.write_dynamics = true;
  TrackJob job;
  job.sequence = folder / "seq";
  job.out = folder / "track";
  job.physics = &physics;
  const SequenceTrackStats stats = TrackSequence(job, model, DefaultRig(), FastTrackerOptions());
  EXPECT_EQ(stats.tracked, 8);
  int refined = 0, with_contacts = 0;
  for (int frame = 0; frame < 8; ++frame) {
    std::ifstream file(job.out / "poses" / FrameFileName(frame, "json"));
    const nlohmann::json json = nlohmann::json::parse(file);
    refined += json.value("refined", false);
    with_contacts += json.contains("contacts") && json.contains("dynamics");
  }
  EXPECT_EQ(refined, 8);
  // Not the run's first frame: a window of 6 does not reach a full span of 7 from it.
  EXPECT_EQ(with_contacts, 7);
  std::ifstream file(job.out / "summary.json");
  const nlohmann::json summary = nlohmann::json::parse(file);
  EXPECT_NE(summary.at("physics").at("mode").get<std::string>().find("windowed refinement"), std::string::npos);
  EXPECT_GT(summary.at("physics").at("total_mass_kg").get<double>(), 40.0);
  const Evaluation evaluation = Evaluate(ReadGroundTruth(folder / "seq"), ReadTrack(job.out), {});
  std::printf("tracked walk with the physics refinement: MPJPE %.1f mm, jitter %.0f m/s3\n", evaluation.mpjpe_mm,
              evaluation.jitter_track);
  EXPECT_EQ(evaluation.scored_frames, 8);
  EXPECT_LT(evaluation.mpjpe_mm, 45.0);
}

}  // namespace
}  // namespace mocap

