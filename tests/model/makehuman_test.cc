// The MakeHuman import: macro blending, heights, symmetry, the pack against the originals,
// the joint regressor and the subject body model.
#include "model/makehuman_assets.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "core/file_util.h"
#include "model/body_state.h"
#include "model/makehuman_subject.h"
#include "tests/scratch_folder.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const fs::path kPack = fs::path(MOCAP_SOURCE_DIR) / "data" / "makehuman" / "makehuman.pack";
const fs::path kOriginals = fs::path(MOCAP_SOURCE_DIR) / ".." / "shared" / "data" / "makehuman";

const MakeHumanAssets& Assets() {
  static const MakeHumanAssets assets = MakeHumanAssets::ReadPack(kPack);
  return assets;
}

double BodyHeight(const Eigen::Matrix3Xd& vertices) {
  const Eigen::VectorXd y = vertices.row(1).head(kMakeHumanBodyVertices).transpose();
  return y.maxCoeff() - y.minCoeff();
}

TEST(MakeHumanTest, DefaultSubjectIs1666mmTall) {
  EXPECT_NEAR(BodyHeight(Assets().ShapedVertices(MakeHumanAttributes{})), 1.666, 0.001);
}

TEST(MakeHumanTest, FullMaxHeightTargetGives239m) {
  MakeHumanAttributes tall;
  tall.height = 1.0;
  EXPECT_NEAR(BodyHeight(Assets().ShapedVertices(tall)), 2.39, 0.005);
  MakeHumanAttributes short_subject;
  short_subject.height = 0.0;
  EXPECT_LT(BodyHeight(Assets().ShapedVertices(short_subject)), 1.55);
}

TEST(MakeHumanTest, DefaultSubjectIsMirrorSymmetric) {
  const Eigen::Matrix3Xd vertices = Assets().ShapedVertices(MakeHumanAttributes{});
  double worst_m = 0;
  for (int v = 0; v < kMakeHumanBodyVertices; ++v) {
    const Eigen::Vector3d mirrored = vertices.col(Assets().Mirror()[v]).cwiseProduct(Eigen::Vector3d(-1, 1, 1));
    worst_m = std::max(worst_m, (vertices.col(v) - mirrored).norm());
  }
  EXPECT_LT(worst_m, 0.001);
}

TEST(MakeHumanTest, MacroWeightsFollowTheAnchors) {
  MakeHumanAttributes attributes;
  attributes.gender = 0.25;
  attributes.age = 0.75;    // halfway young to old
  attributes.muscle = 1.0;
  attributes.weight = 0.25; // halfway min to average
  attributes.height = 0.75;
  const auto weights = MacroTargetWeights(attributes);
  std::map<std::string, double> by_name(weights.begin(), weights.end());
  EXPECT_NEAR(by_name.at("macrodetails/universal-female-young-maxmuscle-minweight"), 0.75 * 0.5 * 0.5, 1e-12);
  EXPECT_NEAR(by_name.at("macrodetails/universal-male-old-maxmuscle-averageweight"), 0.25 * 0.5 * 0.5, 1e-12);
  EXPECT_NEAR(by_name.at("macrodetails/height/male-old-maxmuscle-averageweight-maxheight"),
              0.25 * 0.5 * 0.5 * 0.5, 1e-12);
  double universal_sum = 0;
  for (const auto& [name, weight] : weights) {
    if (name.rfind("macrodetails/universal-", 0) == 0) universal_sum += weight;
    EXPECT_EQ(name.find("minheight"), std::string::npos);
  }
  EXPECT_NEAR(universal_sum, 1.0, 1e-12);
  attributes.african = 2;
  EXPECT_FALSE(attributes.Check());
}

TEST(MakeHumanTest, PackMatchesTheOriginals) {
  if (!fs::exists(kOriginals / "3dobjs" / "base.obj")) {
    GTEST_SKIP() << "original MakeHuman assets not found at " << kOriginals;
  }
  const MakeHumanAssets originals = MakeHumanAssets::ReadOriginals(kOriginals);
  std::mt19937 random(99);
  for (int i = 0; i < 3; ++i) {
    const MakeHumanAttributes attributes = SampleAdultAttributes(&random);
    const double difference_m =
        (originals.ShapedVertices(attributes) - Assets().ShapedVertices(attributes)).cwiseAbs().maxCoeff();
    // Quantisation: half a step per target (< 12 µm), a few dozen targets summed.
    EXPECT_LT(difference_m, 1e-4);
  }
}

TEST(MakeHumanTest, JointRegressorRecoversRigJointsOfNewSubjects) {
  const std::vector<std::string> joints = CmuJointNames(Assets());
  ASSERT_EQ(Assets().Regressor().joint_names, joints);
  std::mt19937 random(12345);  // not the seed the shipped regressor was fitted with
  double sum_mm = 0, worst_mm = 0;
  constexpr int kSubjects = 10;
  for (int i = 0; i < kSubjects; ++i) {
    const Eigen::Matrix3Xd vertices = Assets().ShapedVertices(SampleAdultAttributes(&random));
    const Eigen::Matrix3Xd truth = RigJointPositions(Assets().CmuRig(), joints, vertices);
    const Eigen::VectorXd errors_mm =
        (Assets().Regressor().Apply(vertices.leftCols(kMakeHumanBodyVertices)) - truth).colwise().norm() * 1000;
    sum_mm += errors_mm.mean();
    worst_mm = std::max(worst_mm, errors_mm.maxCoeff());
  }
  // makehuman-pack measured 0.96 mm mean at rest (1.01 mm posed), 9.3 mm worst, on 100
  // held-out subjects.
  EXPECT_LT(sum_mm / kSubjects, 2.0);
  EXPECT_LT(worst_mm, 15.0);
}

TEST(MakeHumanTest, SubjectModelReproducesTheSubjectAtRest) {
  MakeHumanAttributes attributes;
  attributes.gender = 1;
  attributes.height = 0.8;
  const Eigen::Matrix3Xd vertices = Assets().ShapedVertices(attributes);
  const BodyModel model = MakeHumanSubjectModel(Assets(), vertices, "test subject");
  EXPECT_EQ(model.NumBones(), 31);
  EXPECT_EQ(model.NumVertices(), kMakeHumanBodyVertices);
  BodyState<double> state(model);
  Pose pose = Pose::Rest(model);
  const MakeHumanSkeleton skeleton = CmuSkeleton(Assets(), vertices);
  pose.root_translation_m = skeleton.heads_m.col(*model.Tree().Find("Hips"));
  SetPose(model, pose, &state);
  EXPECT_LT((state.Positions() - vertices.leftCols(kMakeHumanBodyVertices)).cwiseAbs().maxCoeff(), 1e-6);
  // Bone lengths follow the shape: a taller man has longer thighs than the default subject.
  const MakeHumanSkeleton default_skeleton = CmuSkeleton(Assets(), Assets().ShapedVertices(MakeHumanAttributes{}));
  const int thigh = *model.Tree().Find("LeftUpLeg");
  EXPECT_GT(skeleton.LengthsM()[thigh], default_skeleton.LengthsM()[thigh] + 0.01);
}

TEST(MakeHumanTest, MalformedFilesNameFileAndLine) {
  const testing::ScratchFolder dir;
  WriteFileAtomically(dir / "bad.target", "# comment\n10 0.1 0.2 0.3\n11 0.1 zero 0.3\n");
  try {
    ReadMorphTarget(dir / "bad.target");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), HasSubstr("bad.target:3: expected 'index dx dy dz'"));
  }
  WriteFileAtomically(dir / "range.target", "20000 0.1 0.2 0.3\n");
  EXPECT_THROW(ReadMorphTarget(dir / "range.target"), InputError);
  WriteFileAtomically(dir / "bad.mhskel",
                      R"({"joints": {"a": [1, 2]}, "bones": {"root": {"head": "a", "tail": "b", "parent": null}}})");
  try {
    ReadMakeHumanRig(dir / "bad.mhskel");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), HasSubstr("bad.mhskel: bones: root: unknown joint 'b'"));
  }
  WriteFileAtomically(dir / "bad.pack", "MOCAPMH\nxx");
  EXPECT_THROW(MakeHumanAssets::ReadPack(dir / "bad.pack"), InputError);
}

}  // namespace
}  // namespace mocap
