// The synthetic registered-scan corpus: layout, counts, ground truth, noise, atomic output, and
// dual-quaternion skinning against linear blending.
#include "model/scan_corpus.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/file_util.h"
#include "model/dual_quaternion_skinning.h"
#include "model/makehuman_subject.h"
#include "model/mesh_io.h"
#include "tests/scratch_folder.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;
const fs::path kData = fs::path(MOCAP_SOURCE_DIR) / "data";

const MakeHumanAssets& Assets() {
  static const MakeHumanAssets assets = MakeHumanAssets::ReadPack(kData / "makehuman" / "makehuman.pack");
  return assets;
}

const std::vector<ScanPose>& Poses() {
  static const std::vector<ScanPose> poses = LoadScanPoses(
      {kData / "makehuman" / "poses" / "run01.bvh", kData / "makehuman" / "poses" / "standing01.bvh"},
      {kData / "motion" / "cmu" / "12_03_walk.bvh", kData / "motion" / "cmu" / "131_03_start_hop_stop.bvh"}, 5);
  return poses;
}

ScanCorpusOptions SmallOptions(double noise_mm) {
  ScanCorpusOptions options;
  options.num_subjects = 5;
  options.num_scans = 10;
  options.num_multi_pose_subjects = 2;
  options.noise_mm = noise_mm;
  options.seed = 3;
  return options;
}

TEST(ScanCorpusTest, WritesTheDesignLayoutWithGroundTruth) {
  const testing::ScratchFolder folder;
  const fs::path out = folder / "layout";
  const ScanCorpusReport report = WriteScanCorpus(Assets(), Poses(), SmallOptions(0), out, false);
  EXPECT_EQ(report.num_scans, 10);
  EXPECT_EQ(report.num_multi_pose_subjects, 2);
  EXPECT_EQ(report.num_scans_of_multi_pose_subjects, 7);  // 10 scans - 3 single subjects
  const ScanCorpusIndex index = ReadScanCorpusIndex(out);
  ASSERT_EQ(index.subjects.size(), 5u);
  EXPECT_EQ(index.NumScans(), 10);
  EXPECT_EQ(index.up, Eigen::Vector3d::UnitY());

  std::vector<std::string> joint_names;
  for (const MakeHumanRig::Bone& bone : Assets().CmuRig().bones) joint_names.push_back(bone.name);
  double regressor_error_sum_mm = 0;
  int scans = 0;
  for (const auto& subject : index.subjects) {
    for (const fs::path& scan : subject.scans) {
      const Mesh mesh = ReadMesh(scan);
      ASSERT_EQ(mesh.vertices.cols(), kMakeHumanBodyVertices);
      EXPECT_NEAR(mesh.vertices.row(1).minCoeff(), 0.0, 1e-6);  // standing on y = 0
      const nlohmann::json truth = nlohmann::json::parse(ReadFileToString(fs::path(scan).replace_extension(".json")));
      EXPECT_EQ(truth["joint_names"].get<std::vector<std::string>>(), joint_names);
      EXPECT_EQ(truth["joints"].size(), 31u);
      EXPECT_EQ(truth["subject"], subject.id);
      // The shipped regressor finds the posed bone heads from the body vertices alone.
      const Eigen::Matrix3Xd regressed = Assets().Regressor().Apply(mesh.vertices);
      const std::vector<std::string> regressor_joints = Assets().Regressor().joint_names;
      for (size_t b = 0; b < joint_names.size(); ++b) {
        const std::string head = Assets().CmuRig().bones[b].head_joint;
        const size_t j = std::find(regressor_joints.begin(), regressor_joints.end(), head) - regressor_joints.begin();
        const Eigen::Vector3d expected(truth["joints"][b][0], truth["joints"][b][1], truth["joints"][b][2]);
        regressor_error_sum_mm += (regressed.col(static_cast<Eigen::Index>(j)) - expected).norm() * 1000 / 31;
      }
      ++scans;
    }
  }
  std::printf("regressor on posed scans: mean joint error %.1f mm over %d scans\n", regressor_error_sum_mm / scans, scans);
  // The regressor was fitted on posed and unposed subjects (makehuman-pack: 1.0 mm held out).
  EXPECT_LT(regressor_error_sum_mm / scans, 5.0);
}

TEST(ScanCorpusTest, NoiseHasTheRequestedSpreadAndSeedsRepeat) {
  const testing::ScratchFolder folder;
  const fs::path clean = folder / "clean", noisy = folder / "noisy", again = folder / "again";
  WriteScanCorpus(Assets(), Poses(), SmallOptions(0), clean, false);
  WriteScanCorpus(Assets(), Poses(), SmallOptions(1.0), noisy, false);
  WriteScanCorpus(Assets(), Poses(), SmallOptions(1.0), again, false);
  const Mesh a = ReadMesh(clean / "s000" / "p000.ply");
  const Mesh b = ReadMesh(noisy / "s000" / "p000.ply");
  const Mesh c = ReadMesh(again / "s000" / "p000.ply");
  const Eigen::ArrayXXd difference = (b.vertices - a.vertices).array();
  const double rms_mm = std::sqrt(difference.square().mean()) * 1000;
  // Per-coordinate sigma 1 mm over 40k coordinates (float PLY rounding is ~0.1 µm).
  EXPECT_NEAR(rms_mm, 1.0, 0.05);
  EXPECT_EQ(b.vertices, c.vertices);
}

TEST(ScanCorpusTest, ExistingOutputIsKeptUnlessReplaced) {
  const testing::ScratchFolder folder;
  const fs::path out = folder / "existing";
  fs::create_directories(out);
  WriteFileAtomically(out / "keep.txt", "mine");
  EXPECT_THROW(WriteScanCorpus(Assets(), Poses(), SmallOptions(0), out, false), InputError);
  EXPECT_EQ(ReadFileToString(out / "keep.txt"), "mine");
  WriteScanCorpus(Assets(), Poses(), SmallOptions(0), out, true);
  EXPECT_FALSE(fs::exists(out / "keep.txt"));
  EXPECT_TRUE(fs::exists(out / "index.json"));
  // No temporary folders are left beside it.
  for (const auto& entry : fs::directory_iterator(out.parent_path())) {
    EXPECT_EQ(entry.path().filename().string().find(".existing.partial"), std::string::npos);
  }
}

TEST(ScanCorpusTest, RejectsImpossiblePlans) {
  ScanCorpusOptions options = SmallOptions(0);
  options.num_scans = 4;  // 3 singles + 2 multi-pose subjects need at least 7
  EXPECT_FALSE(options.Check());
  const testing::ScratchFolder folder;
  EXPECT_THROW(WriteScanCorpus(Assets(), Poses(), options, folder / "bad", false), InputError);
}

// Posed from CMU clips, the cmu_mb bones keep their rest lengths: each default-rig bone follows
// the cmu_mb bone it lies along (the assets' reference lists had the neck's order swapped, and the
// posed neck folded to a fraction of its length).
TEST(ScanCorpusTest, PosedCmuBonesKeepTheirLength) {
  MakeHumanAttributes attributes;
  attributes.african = attributes.asian = attributes.caucasian = 1.0 / 3.0;
  attributes.gender = 0.9;
  const Eigen::Matrix3Xd shaped = Assets().ShapedVertices(attributes);
  const MakeHumanSkeleton rest = CmuSkeleton(Assets(), shaped);
  const std::vector<std::string> joint_names = CmuJointNames(Assets());
  const auto joint = [&joint_names](const std::string& name) {
    return std::find(joint_names.begin(), joint_names.end(), name) - joint_names.begin();
  };
  int clip_poses = 0;
  for (const ScanPose& pose : Poses()) {
    if (pose.on_default_rig) continue;
    ++clip_poses;
    const SynthesizedScan scan = SynthesizeScan(Assets(), shaped, pose);
    for (size_t b = 0; b < rest.bone_names.size(); ++b) {
      const MakeHumanRig::Bone& bone = Assets().CmuRig().bones[b];
      const double rest_mm = 1000 * rest.LengthsM()[static_cast<Eigen::Index>(b)];
      const double posed_mm =
          1000 * (scan.cmu_joints_m.col(joint(bone.tail_joint)) - scan.cmu_joints_m.col(joint(bone.head_joint))).norm();
      // Joints off every default-rig bone (a few mm) move with the nearest one.
      EXPECT_NEAR(posed_mm, rest_mm, 0.1 * rest_mm + 3) << bone.name << " in " << pose.label;
    }
  }
  EXPECT_GT(clip_poses, 10);
}

TEST(DualQuaternionSkinningTest, KeepsVolumeWhereLinearBlendingCollapses) {
  // Two bones meeting at the origin; the second turns 120° about z. A vertex 5 cm off the
  // joint, weighted half and half: linear blending pulls it towards the joint, dual
  // quaternions keep its distance.
  const RigidTransformd still = RigidTransformd::Identity();
  const RigidTransformd turned = RigidTransformd::FromAxisAngle(Eigen::Vector3d(0, 0, 2 * M_PI / 3), Eigen::Vector3d::Zero());
  Eigen::Matrix3Xd vertex(3, 1);
  vertex << 0, 0.05, 0;
  const Eigen::Matrix3Xd skinned = DualQuaternionSkinning(vertex, {{{0, 0.5}, {1, 0.5}}}, {still, turned});
  EXPECT_NEAR(skinned.col(0).norm(), 0.05, 1e-12);
  const Eigen::Vector3d linear = 0.5 * (still * Eigen::Vector3d(vertex.col(0))) + 0.5 * (turned * Eigen::Vector3d(vertex.col(0)));
  EXPECT_LT(linear.norm(), 0.03);
  // Fully weighted vertices move rigidly, translations included.
  const RigidTransformd moved = RigidTransformd::FromAxisAngle(Eigen::Vector3d(0.3, -0.2, 0.1), Eigen::Vector3d(1, 2, 3));
  const Eigen::Matrix3Xd rigid = DualQuaternionSkinning(vertex, {{{0, 1.0}}}, {moved});
  EXPECT_LT((rigid.col(0) - moved * Eigen::Vector3d(vertex.col(0))).norm(), 1e-12);
}

}  // namespace
}  // namespace mocap
