// Retargeting CMU clips onto a MakeHuman subject's cmu_mb skeleton: bone lengths stay the
// subject's, feet meet the floor in every step without sinking, and posed frames look right.
#include "model/retarget.h"

#include <gtest/gtest.h>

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
