// Learning a small model from a small generated corpus (seed Sec. VII) and fitting held-out
// subjects with it.
#include "model/learning.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "core/file_util.h"
#include "model/mesh_io.h"
#include "model/model_io.h"
#include "tests/scratch_folder.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;
const fs::path kData = fs::path(MOCAP_SOURCE_DIR) / "data";

const MakeHumanAssets& Assets() {
  static const MakeHumanAssets assets = MakeHumanAssets::ReadPack(kData / "makehuman" / "makehuman.pack");
  return assets;
}

// The corpus is written once per test program, which removes its folder when it ends; the
// folder is named after the test that first asks for it.
fs::path SmallCorpus() {
  static const testing::ScratchFolder folder("corpus");
  static const fs::path corpus = [] {
    const fs::path out = folder / "corpus";
    const std::vector<ScanPose> poses = LoadScanPoses(
        {kData / "makehuman" / "poses" / "standing02.bvh"},
        {kData / "motion" / "cmu" / "12_03_walk.bvh", kData / "motion" / "cmu" / "131_03_start_hop_stop.bvh"}, 4);
    ScanCorpusOptions options;
    options.num_subjects = 10;
    options.num_scans = 26;
    options.num_multi_pose_subjects = 4;
    options.noise_mm = 0.5;
    options.seed = 5;
    WriteScanCorpus(Assets(), poses, options, out, false);
    return out;
  }();
  return corpus;
}

TEST(LearningTest, LearnedModelBeatsItsStartAndFitsHeldOutSubjects) {
  LearningOptions options;
  options.rounds = 2;
  options.num_shape_components = 3;
  options.holdout_subjects = 2;
  LearningReport report;
  const BodyModel model = LearnBodyModel(ReadScanCorpusIndex(SmallCorpus()), MakeHumanLearningRig(Assets()), options, &report);
  EXPECT_EQ(report.num_subjects, 8);
  EXPECT_EQ(report.num_holdout_scans, 2);
  EXPECT_EQ(model.NumShapeComponents(), 3);
  ASSERT_GE(report.steps.size(), 7u);
  const double start_mm = report.steps.front().mean_error_mm;   // landmark poses, rig weights
  const double learned_mm = report.steps[report.steps.size() - 2].mean_error_mm;  // after the last poses
  std::printf("training error: %.2f mm at the start, %.2f mm learned; held out %.2f mm\n", start_mm, learned_mm,
              report.holdout_mean_mm);
  // The learned weights and templates explain the scans far better than MakeHuman's own weights
  // with landmark poses (measured: 16 mm to 3 mm on a similar corpus).
  EXPECT_LT(learned_mm, 0.4 * start_mm);
  EXPECT_LT(learned_mm, 6.0);
  // Non-negative weights come out non-negative.
  EXPECT_EQ(report.negative_weight_fraction, 0.0);
  // Held-out subjects, fitted with no landmarks, with a shape space from only 8 subjects: better
  // than the starting point of learning on the training scans themselves.
  EXPECT_LT(report.holdout_mean_mm, start_mm);
  EXPECT_LT(report.holdout_mean_mm, 20.0);
  // Every vertex's spread is measured (on 8 subjects the length regression leaves almost nothing
  // for the shape basis, so its size says little here; the shipped model's is checked below).
  EXPECT_GE(report.shape_basis.worst_vertex, 0);
  EXPECT_GE(report.shape_basis.max_mm, report.shape_basis.p99_mm);
  // The subjects' length components: orthogonal, largest first, their shares of the lengths'
  // variance at most 1 in all.
  const Eigen::MatrixXd& components = model.LengthComponents();
  ASSERT_EQ(components.rows(), model.NumBones());
  ASSERT_EQ(components.cols(), options.num_length_components);
  ASSERT_EQ(report.length_component_variance.size(), static_cast<size_t>(options.num_length_components));
  const Eigen::MatrixXd gram = components.transpose() * components;
  double shares = 0;
  for (int k = 0; k < components.cols(); ++k) {
    for (int j = 0; j < k; ++j) EXPECT_NEAR(gram(j, k), 0.0, 1e-9 * gram(0, 0));
    if (k > 0) {
      EXPECT_LE(gram(k, k), gram(k - 1, k - 1));
    }
    shares += report.length_component_variance[k];
  }
  EXPECT_LE(shares, 1.0 + 1e-9);
  EXPECT_GT(components.col(0).sum(), 0);
}

// The shipped model's first length component is the subjects' size: it lengthens every long bone
// (not only by the mean's proportions: a tall subject's head is not as much larger as his legs)
// and holds most of the variance; the four kept hold almost all.
TEST(LearningTest, ShippedModelHoldsItsSubjectsProportions) {
  const BodyModel model = ReadBodyModel(kData / "models" / "default.mbm");
  const Eigen::MatrixXd& components = model.LengthComponents();
  ASSERT_EQ(components.cols(), 4);
  const Eigen::VectorXd size = components.col(0);
  const double cosine = size.dot(model.MeanBoneLengths()) / (size.norm() * model.MeanBoneLengths().norm());
  std::printf("first length component: %.0f mm in all, cosine with the mean lengths %.3f\n", 1000 * size.norm(), cosine);
  EXPECT_GT(cosine, 0.9);
  const auto relative = [&](const char* bone) {
    const int index = *model.Tree().Find(bone);
    return size[index] / model.MeanBoneLengths()[index];
  };
  for (const char* bone : {"LeftUpLeg", "LeftLeg", "LeftArm", "LeftForeArm", "Spine1", "Head"}) EXPECT_GT(relative(bone), 0.05) << bone;
  EXPECT_GT(relative("LeftUpLeg"), 1.5 * relative("Head"));
  // Each later component's spread is below the size's.
  for (int k = 1; k < components.cols(); ++k) EXPECT_LT(components.col(k).norm(), 0.5 * size.norm());
}

// No vertex of the shipped model's shape basis sticks out of the body. Learned without the
// template ridge (LearningOptions::template_ridge), vertices at the side of the neck, which
// scans in some poses hardly determine, moved 112 mm per unit score against 27 mm at the 99th
// percentile: at the score of a large man a spike 0.4 m long left the head.
TEST(LearningTest, ShippedModelsShapeBasisHasNoSpikes) {
  const ShapeBasisSpread spread = MeasureShapeBasisSpread(ReadBodyModel(kData / "models" / "default.mbm"));
  std::printf("shipped shape basis: largest %.1f mm per unit score (vertex %d), 99th percentile %.1f mm\n", spread.max_mm,
              spread.worst_vertex, spread.p99_mm);
  EXPECT_LT(spread.max_mm, 1.5 * spread.p99_mm) << "vertex " << spread.worst_vertex;
}

TEST(LearningTest, BadCorporaAreRejectedBeforeLearning) {
  const testing::ScratchFolder folder;
  fs::copy(SmallCorpus(), folder.Path(), fs::copy_options::recursive);
  LearningOptions options;
  options.num_shape_components = 10;  // 10 subjects cannot give 10 components
  try {
    LearningReport report;
    LearnBodyModel(ReadScanCorpusIndex(folder.Path()), MakeHumanLearningRig(Assets()), options, &report);
    FAIL();
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), ::testing::HasSubstr("cannot give 10 shape components"));
  }
  // A scan of another topology.
  Mesh small;
  small.vertices = Eigen::Matrix3Xd::Random(3, 10);
  small.faces = {{0, 1, 2}};
  WriteMesh(small, folder / "s003" / "p000.ply");
  options.num_shape_components = 2;
  try {
    LearningReport report;
    LearnBodyModel(ReadScanCorpusIndex(folder.Path()), MakeHumanLearningRig(Assets()), options, &report);
    FAIL();
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), ::testing::HasSubstr("s003/p000.ply: 10 vertices"));
  }
  fs::remove(folder / "s003" / "p000.ply");
  EXPECT_THROW(ReadScanCorpusIndex(folder.Path()), InputError);  // a listed scan is missing
}

}  // namespace
}  // namespace mocap
