#include "model/rig.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "core/file_util.h"
#include "model/skinning.h"
#include "tests/model/test_models.h"
#include "tests/scratch_folder.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const fs::path kCmuRig = fs::path(MOCAP_SOURCE_DIR) / "configs" / "rigs" / "cmu_mb.json";

TEST(RigTest, CmuRigResolvesAgainstTheHumanoid) {
  const BodyModel& model = testing::SmallBody();
  const Rig rig(model, ReadRigConfig(kCmuRig));
  // 6 root + hinges (2 elbows, 2 knees, 2 toes) + ball joints of the 31 bones less the root,
  // 2 hip-joint offsets, 6 finger bones and the 6 hinges.
  EXPECT_EQ(rig.NumParameters(), 6 + 6 * 1 + (31 - 1 - 2 - 6 - 6) * 3);
  const int knee = *model.Tree().Find("LeftLeg");
  EXPECT_EQ(rig.Joint(knee).type, JointType::kHinge);
  Eigen::VectorXd lower, upper;
  rig.Bounds(&lower, &upper);
  EXPECT_NEAR(lower[rig.ParameterOffset(knee)], -160 * M_PI / 180, 1e-12);
  EXPECT_NEAR(upper[rig.ParameterOffset(knee)], 5 * M_PI / 180, 1e-12);
  EXPECT_EQ(rig.ParameterOffset(*model.Tree().Find("LThumb")), -1);
  // The twist prior holds the spine's three joints and the thighs, about their own bones (y).
  std::vector<int> expected;
  for (const char* name : {"LowerBack", "Spine", "Spine1", "LeftUpLeg", "RightUpLeg"}) {
    expected.push_back(rig.ParameterOffset(*model.Tree().Find(name)) + 1);
  }
  std::vector<int> twists = rig.TwistParameters();
  std::sort(twists.begin(), twists.end());
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(twists, expected);
  // The bend prior holds the elbows.
  std::vector<int> bends = rig.BendParameters(), elbows;
  for (const char* name : {"LeftForeArm", "RightForeArm"}) elbows.push_back(rig.ParameterOffset(*model.Tree().Find(name)));
  std::sort(bends.begin(), bends.end());
  std::sort(elbows.begin(), elbows.end());
  EXPECT_EQ(bends, elbows);
}

// The angle (degrees) between a bone's direction and its parent's in a pose.
double BendDeg(const BodyModel& model, const Rig& rig, const Eigen::VectorXd& parameters, int bone) {
  std::vector<RigidTransformd> rest(model.NumBones()), posed(model.NumBones());
  RestSkeleton(model, model.MeanBoneLengths().data(), rest.data());
  const Pose pose = rig.ToPose(parameters);
  ForwardKinematics(model, rest.data(), pose.root_translation_m.data(), pose.root_rotation_rad.data(),
                    pose.bone_rotations_rad.data(), posed.data());
  const Eigen::Vector3d parent = posed[model.Tree().Parent(bone)].rotation * Eigen::Vector3d::UnitY();
  const Eigen::Vector3d direction = posed[bone].rotation * Eigen::Vector3d::UnitY();
  return std::atan2(parent.cross(direction).norm(), parent.dot(direction)) * 180 / M_PI;
}

TEST(RigTest, ElbowsTurnInTheRestBendCountedFromStraight) {
  const BodyModel& model = testing::SmallBody();
  // The shipped rig with the elbows' axis from the rest bend, relaxed at 25 degrees (as
  // "axis": "rest_bend", "relaxed_deg": 25 in the file).
  RigConfig config = ReadRigConfig(kCmuRig);
  for (const char* name : {"LeftForeArm", "RightForeArm"}) {
    config.joints.at(name).axis_from_rest_bend = true;
    config.joints.at(name).relaxed_rad = 25 * M_PI / 180;
  }
  const Rig rig(model, config);
  Eigen::VectorXd lower, upper;
  rig.Bounds(&lower, &upper);
  const Eigen::VectorXd neutral = rig.NeutralParameters();
  for (const char* name : {"LeftForeArm", "RightForeArm"}) {
    SCOPED_TRACE(name);
    const int elbow = *model.Tree().Find(name);
    const JointSpec& joint = rig.Joint(elbow);
    ASSERT_TRUE(joint.axis_from_rest_bend);
    const int offset = rig.ParameterOffset(elbow);
    Eigen::VectorXd parameters = Eigen::VectorXd::Zero(rig.NumParameters());
    const double rest_bend_deg = BendDeg(model, rig, parameters, elbow);
    ASSERT_GT(rest_bend_deg, 5.0);  // the test body's rest elbows are bent
    EXPECT_NEAR(joint.straight_rad * 180 / M_PI, -rest_bend_deg, 1e-9);
    // The straight angle lines the forearm up with the upper arm; flexion opens in the same plane.
    parameters[offset] = joint.straight_rad;
    EXPECT_NEAR(BendDeg(model, rig, parameters, elbow), 0.0, 1e-6);
    parameters[offset] = joint.straight_rad + M_PI / 2;
    EXPECT_NEAR(BendDeg(model, rig, parameters, elbow), 90.0, 1e-6);
    // The config's limits (-5, 160) and relaxed bend (25) count from straight.
    EXPECT_NEAR(lower[offset], joint.straight_rad - 5 * M_PI / 180, 1e-12);
    EXPECT_NEAR(upper[offset], joint.straight_rad + 160 * M_PI / 180, 1e-12);
    EXPECT_NEAR(neutral[offset], joint.straight_rad + 25 * M_PI / 180, 1e-12);
  }
  // Every other parameter's neutral value is the rest pose's.
  int nonzero = 0;
  for (int i = 0; i < neutral.size(); ++i) nonzero += neutral[i] != 0;
  EXPECT_EQ(nonzero, 2);
}

TEST(RigTest, ParametersAndPosesConvertBothWays) {
  const BodyModel& model = testing::SmallBody();
  const Rig rig(model, ReadRigConfig(kCmuRig));
  Eigen::VectorXd lower, upper;
  rig.Bounds(&lower, &upper);
  // Parameters inside the limits survive ToPose then FromPose exactly.
  std::mt19937 random(11);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Eigen::VectorXd parameters(rig.NumParameters());
  for (int i = 0; i < rig.NumParameters(); ++i) {
    parameters[i] = std::isfinite(lower[i]) ? lower[i] + unit(random) * (upper[i] - lower[i]) : unit(random);
  }
  const Pose pose = rig.ToPose(parameters);
  EXPECT_LT((rig.FromPose(pose) - parameters).cwiseAbs().maxCoeff(), 1e-15);
  const int knee = *model.Tree().Find("LeftLeg");
  EXPECT_EQ(pose.bone_rotations_rad(1, knee), 0.0);  // hinge about x only
  EXPECT_EQ(pose.bone_rotations_rad.col(*model.Tree().Find("LThumb")).norm(), 0.0);
  // A pose beyond the limits is clamped into them.
  Pose bent = pose;
  bent.bone_rotations_rad(0, knee) = -3.0;
  EXPECT_NEAR(rig.FromPose(bent)[rig.ParameterOffset(knee)], -160 * M_PI / 180, 1e-12);
}

std::string ConfigError(const std::string& text) {
  const testing::ScratchFolder folder("config");
  const fs::path path = folder / "mocap_bad_rig.json";
  WriteFileAtomically(path, text);
  try {
    const RigConfig config = ReadRigConfig(path);
    Rig rig(testing::SmallBody(), config);
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

TEST(RigTest, BadConfigsNameFileAndKey) {
  EXPECT_THAT(ConfigError(R"({"bones": {"Tail": {"type": "ball"}}})"),
              HasSubstr("mocap_bad_rig.json: bones: 'Tail' is not a bone"));
  EXPECT_THAT(ConfigError(R"({"bones": {"LeftLeg": {"type": "hinj"}}})"),
              HasSubstr("bones: LeftLeg: type: unknown value \"hinj\""));
  EXPECT_THAT(ConfigError(R"({"bones": {"LeftLeg": {"type": "hinge", "limits_deg": [[10, -10]]}}})"),
              HasSubstr("LeftLeg: limits_deg: entry 0: minimum exceeds maximum"));
  EXPECT_THAT(ConfigError(R"({"bones": {"LeftLeg": {"type": "hinge", "limits_deg": [[0, 1], [0, 1]]}}})"),
              HasSubstr("expected 1 [min, max] pairs"));
  EXPECT_THAT(ConfigError(R"({"bones": {"LeftLeg": {"type": "ball", "axis": [1, 0, 0]}}})"),
              HasSubstr("only a hinge has an axis"));
  EXPECT_THAT(ConfigError(R"({"bones": {"LeftLeg": {"type": "hinge", "twist_prior": true}}})"),
              HasSubstr("bones: LeftLeg: twist_prior: only a ball joint has a twist prior"));
  EXPECT_THAT(ConfigError(R"({"bones": {"LeftUpLeg": {"type": "ball", "twist_prior": 1}}})"), HasSubstr("twist_prior"));
  EXPECT_THAT(ConfigError(R"({"bones": {"LeftArm": {"type": "ball", "bend_prior": true}}})"),
              HasSubstr("bones: LeftArm: bend_prior: only a hinge has a bend prior"));
  EXPECT_THAT(ConfigError(R"({"bones": {"LeftLeg": {"type": "hinge", "axis": "bent"}}})"),
              HasSubstr("bones: LeftLeg: axis: expected [x, y, z] or \"rest_bend\", got \"bent\""));
  EXPECT_THAT(ConfigError(R"({"bones": {"LeftArm": {"type": "ball", "axis": "rest_bend"}}})"),
              HasSubstr("only a hinge has an axis"));
  EXPECT_THAT(ConfigError(R"({"bones": {"LeftArm": {"type": "ball", "relaxed_deg": 20}}})"),
              HasSubstr("bones: LeftArm: relaxed_deg: only a hinge has a relaxed angle"));
  // The test body's neck is straight at rest: its bend has no plane.
  EXPECT_THAT(ConfigError(R"({"bones": {"Neck1": {"type": "hinge", "axis": "rest_bend"}}})"),
              HasSubstr("mocap_bad_rig.json: bones: Neck1: axis \"rest_bend\": model"));
  EXPECT_THAT(ConfigError(R"({"bone": {}})"), HasSubstr("unknown key 'bone'"));
}

}  // namespace
}  // namespace mocap
