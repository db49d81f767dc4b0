// Retargeting CMU clips onto a MakeHuman subject's cmu_mb skeleton: bone lengths stay the
// subject's, feet meet the floor in every step without sinking, and posed frames look right.
#include "model/retarget.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "model/body_state.h"
#include "model/joint_names.h"
#include "model/makehuman_subject.h"
#include "model/mesh_io.h"
#include "model/pose_io.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;

const fs::path kData = fs::path(MOCAP_SOURCE_DIR) / "data";

struct Subject {
  MakeHumanAssets assets = MakeHumanAssets::ReadPack(kData / "makehuman" / "makehuman.pack");
  BodyModel model = MakeHumanSubjectModel(assets, assets.ShapedVertices(MakeHumanAttributes{}), "default subject");
};

const Subject& DefaultSubject() {
  static const Subject subject;
  return subject;
}

BvhMotion ReadCmuClip(const std::string& name, double fps) {
  BvhMotion motion = ReadBvh(kData / "motion" / "cmu" / name);
  const std::vector<std::string> unmapped = RenameJointsToCmuMotionBuilder(DetectJointNaming(motion), &motion);
  EXPECT_TRUE(unmapped.empty());
  return ResampleBvh(motion, fps);
}

// Per frame, the lowest point of each foot's vertices (world z).
struct FootHeights {
  std::vector<double> left_m, right_m;
};

FootHeights MeasureFeet(const BodyModel& model, const RetargetedMotion& motion) {
  std::vector<bool> left(model.NumVertices()), right(model.NumVertices());
  for (int v = 0; v < model.NumVertices(); ++v) {
    const std::string& bone = model.Tree().Name(model.MainBones()[v]);
    left[v] = bone == "LeftFoot" || bone == "LeftToeBase";
    right[v] = bone == "RightFoot" || bone == "RightToeBase";
  }
  BodyState<float> state(model);
  FootHeights heights;
  for (int frame = 0; frame < motion.NumFrames(); ++frame) {
    SetPose(model, RetargetedPose(model, motion, frame), &state);
    double lowest_left = 1e9, lowest_right = 1e9;
    for (int v = 0; v < model.NumVertices(); ++v) {
      const double z = state.posed_vertices(2, v);
      if (left[v]) lowest_left = std::min(lowest_left, z);
      if (right[v]) lowest_right = std::min(lowest_right, z);
    }
    heights.left_m.push_back(lowest_left);
    heights.right_m.push_back(lowest_right);
  }
  return heights;
}

TEST(RetargetTest, WalkKeepsBoneLengthsAndFeetMeetTheFloor) {
  const BodyModel& model = DefaultSubject().model;
  const BodyShape shape = BodyShape::Mean(model);
  RetargetedMotion motion = Retarget(ReadCmuClip("12_03_walk.bvh", 60), RetargetSkeletonOf(model, shape));
  ASSERT_GT(motion.NumFrames(), 250);
  // The scaled clip's soles already float within several centimetres of its floor (the subject's
  // hip joints sit higher in the pelvis than the source's, and the hip offsets keep them there).
  EXPECT_LT(std::abs(GroundRetargetedMotion(model, shape, &motion)), 0.08);

  // Bone lengths are the subject's in every frame.
  for (int frame = 0; frame < motion.NumFrames(); frame += 10) {
    const Eigen::Matrix3Xd joints = JointPositions(model, shape, RetargetedPose(model, motion, frame));
    for (int bone = 0; bone < model.NumBones(); ++bone) {
      const int parent = model.Tree().Parent(bone);
      if (parent < 0) continue;
      EXPECT_NEAR((joints.col(bone) - joints.col(parent)).norm(),
                  shape.bone_lengths_m[parent] * model.ChildOffset(bone).norm(), 1e-9);
    }
  }

  // The floor is z = 0; in every gait cycle (about 1.1 s) each foot
  // comes within 3 cm of it, and no sole sinks more than 2 cm below it.
  const FootHeights feet = MeasureFeet(model, motion);
  const int cycle = static_cast<int>(1.1 * motion.fps);
  for (const std::vector<double>* foot : {&feet.left_m, &feet.right_m}) {
    for (size_t start = 0; start + cycle <= foot->size(); start += cycle / 2) {
      const double lowest = *std::min_element(foot->begin() + start, foot->begin() + start + cycle);
      EXPECT_LT(lowest, 0.03) << "frames " << start << "+" << cycle;
    }
    EXPECT_GT(*std::min_element(foot->begin(), foot->end()), -0.02);
  }
}

// Per stance frame, the height spread (highest minus lowest, world z) of a foot's sole: its
// vertices within 1 cm of the foot's lowest point in the rest pose, where the body stands flat.
std::vector<double> SoleSpreads(const BodyModel& model, const RetargetedMotion& motion, const std::string& side,
                                const std::vector<int>& frames) {
  BodyState<float> state(model);
  SetPose(model, Pose::Rest(model), &state);
  const std::vector<int> foot = FootVertices(model, side);
  double rest_lowest = 1e9;
  for (int v : foot) rest_lowest = std::min(rest_lowest, static_cast<double>(state.posed_vertices(1, v)));
  std::vector<int> sole;
  for (int v : foot) {
    if (state.posed_vertices(1, v) < rest_lowest + 0.01) sole.push_back(v);
  }
  EXPECT_GT(sole.size(), 20u) << side;
  std::vector<double> spreads;
  for (int frame : frames) {
    SetPose(model, RetargetedPose(model, motion, frame), &state);
    double low = 1e9, high = -1e9;
    for (int v : sole) {
      low = std::min(low, static_cast<double>(state.posed_vertices(2, v)));
      high = std::max(high, static_cast<double>(state.posed_vertices(2, v)));
    }
    spreads.push_back(high - low);
  }
  return spreads;
}

double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return values[values.size() / 2];
}

// The horizontal direction of a bone's rest forward axis (+Z of the Y-up model: the toes).
Eigen::Vector2d Heading(const RetargetedMotion& motion, int frame, int bone) {
  return (motion.bone_rotations[frame][bone] * Eigen::Vector3d::UnitZ()).head<2>().normalized();
}

TEST(RetargetTest, StanceFeetStandFlatAfterFlattening) {
  const BodyModel& model = DefaultSubject().model;
  const BodyShape shape = BodyShape::Mean(model);
  const RetargetSkeleton target = RetargetSkeletonOf(model, shape);
  const RetargetedMotion original = Retarget(ReadCmuClip("12_03_walk.bvh", 30), target);
  RetargetedMotion flattened = original;
  const StanceFootCorrection feet = FlattenStanceFeet(target, &flattened);
  const int num_frames = original.NumFrames();
  for (const auto& [side, foot] : {std::pair{"Left", &feet.left}, std::pair{"Right", &feet.right}}) {
    // The walk has about three steps a foot in 4.6 s, each standing still some 0.3 s.
    EXPECT_GT(foot->stance_frames.size(), 20u) << side;
    EXPECT_LT(foot->stance_frames.size(), static_cast<size_t>(num_frames) / 2) << side;
    // Before: the source's ankle-to-toe line tilts the sole by some 25 degrees (heel to toe 6 cm;
    // measured 58 and 63 mm); after: flat as at rest (the sole is the lowest 1 cm; measured 13 mm).
    const double before = Median(SoleSpreads(model, original, side, foot->stance_frames));
    const double after = Median(SoleSpreads(model, flattened, side, foot->stance_frames));
    EXPECT_GT(before, 0.03) << side;
    EXPECT_LT(after, 0.015) << side;
    EXPECT_GT(foot->tilt_rad, 0.1) << side;
    EXPECT_LT(foot->tilt_rad, 0.6) << side;
  }
  // Only the feet turn. A standing foot keeps its heading within 3 degrees; a swinging one,
  // pitched, turns by more (the 25-degree correction's axis lies along the standing sole).
  const int left_foot = *model.Tree().Find("LeftFoot");
  for (int frame = 0; frame < num_frames; ++frame) {
    for (int bone = 0; bone < model.NumBones(); ++bone) {
      const std::string& name = model.Tree().Name(bone);
      if (name.find("Foot") != std::string::npos || name.find("Toe") != std::string::npos) continue;
      ASSERT_LT(flattened.bone_rotations[frame][bone].angularDistance(original.bone_rotations[frame][bone]), 1e-12)
          << name << " frame " << frame;
    }
    const bool stance = std::count(feet.left.stance_frames.begin(), feet.left.stance_frames.end(), frame) > 0;
    EXPECT_GT(Heading(flattened, frame, left_foot).dot(Heading(original, frame, left_foot)),
              std::cos((stance ? 3 : 15) * M_PI / 180))
        << "frame " << frame;
  }
  // A clip too short to hold a stance is left as it is.
  RetargetedMotion short_clip = original;
  short_clip.bone_rotations.resize(3);
  short_clip.root_positions_m.resize(3);
  const RetargetedMotion kept = short_clip;
  EXPECT_TRUE(FlattenStanceFeet(target, &short_clip).left.stance_frames.size() < 5u);
  for (int frame = 0; frame < 3; ++frame) {
    for (int bone = 0; bone < model.NumBones(); ++bone) {
      EXPECT_EQ(short_clip.bone_rotations[frame][bone].coeffs(), kept.bone_rotations[frame][bone].coeffs());
    }
  }
}

TEST(RetargetTest, ThreeDsMaxNamedClipsRetargetToo) {
  const BodyModel& model = DefaultSubject().model;
  RetargetedMotion motion =
      Retarget(ReadCmuClip("131_03_start_hop_stop.bvh", 30), RetargetSkeletonOf(model, BodyShape::Mean(model)));
  GroundRetargetedMotion(model, BodyShape::Mean(model), &motion);
  const FootHeights feet = MeasureFeet(model, motion);
  EXPECT_GT(*std::min_element(feet.left_m.begin(), feet.left_m.end()), -0.03);
  // Hopping: the highest foot clearance is well off the floor, the lowest on it.
  EXPECT_GT(*std::max_element(feet.left_m.begin(), feet.left_m.end()), 0.1);
  EXPECT_LT(*std::min_element(feet.left_m.begin(), feet.left_m.end()), 0.03);
}

}  // namespace
}  // namespace mocap
