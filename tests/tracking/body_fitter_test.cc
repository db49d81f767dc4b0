#include "tracking/body_fitter.h"

#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>

#include "capture/camera_rig.h"
#include "capture/sequence_render.h"
#include "model/model_io.h"
#include "model/retarget.h"
#include "tests/tracking/default_model.h"
#include "tests/tracking/rendered_walk.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;

using testing::DefaultModel;
using testing::DefaultRig;
using testing::kSource;

int Bone(const char* name) { return *DefaultModel().Tree().Find(name); }

TEST(BodyFitterTest, MirrorTwinsShareALength) {
  const std::vector<std::vector<int>> groups = SymmetricLengthGroups(DefaultModel());
  int pairs = 0, bones = 0;
  for (const std::vector<int>& group : groups) {
    bones += static_cast<int>(group.size());
    if (group.size() == 2) {
      ++pairs;
      const std::string a = DefaultModel().Tree().Name(group[0]), b = DefaultModel().Tree().Name(group[1]);
      EXPECT_EQ(a[0] == 'L' ? 'R' : 'L', b[0]) << a << " / " << b;
    }
  }
  EXPECT_EQ(bones, DefaultModel().NumBones());
  EXPECT_EQ(pairs, 12);  // hip offsets, thighs, shins, feet, toes, collars, arms, forearms, hands, 3 finger bones
}

TEST(BodyFitterTest, BodyJacobianMatchesFiniteDifferences) {
  const BodyModel& model = DefaultModel();
  const Rig& rig = DefaultRig();
  const std::vector<std::vector<int>> groups = SymmetricLengthGroups(model);
  const int n = static_cast<int>(groups.size()) + model.NumShapeComponents();
  std::mt19937 random(5);
  std::normal_distribution<double> normal(0, 0.3);
  Eigen::VectorXd parameters(rig.NumParameters());
  for (Eigen::Index i = 0; i < parameters.size(); ++i) parameters[i] = normal(random);
  Eigen::VectorXd lower, upper;
  rig.Bounds(&lower, &upper);
  parameters = parameters.cwiseMax(lower).cwiseMin(upper);
  Eigen::VectorXd body(n);
  for (size_t g = 0; g < groups.size(); ++g) body[static_cast<Eigen::Index>(g)] = model.MeanBoneLengths()[groups[g][0]] * 1.05;
  for (int k = 0; k < model.NumShapeComponents(); ++k) body[static_cast<Eigen::Index>(groups.size()) + k] = 0.5 * normal(random);
  const std::vector<int> vertices = {0, 500, 2000, 4000, 6000, 8000, 10000, 12000};
  Eigen::Matrix3Xd points;
  Eigen::MatrixXd jacobian;
  BodyPointsAndJacobian(model, rig, groups, vertices, parameters, body.data(), &points, &jacobian);
  ASSERT_EQ(jacobian.rows(), 3 * static_cast<Eigen::Index>(vertices.size()));
  ASSERT_EQ(jacobian.cols(), n);
  double worst = 0, largest = 0;
  for (int k = 0; k < n; ++k) {
    const double step = 1e-4;
    Eigen::VectorXd plus = body, minus = body;
    plus[k] += step;
    minus[k] -= step;
    Eigen::Matrix3Xd points_plus, points_minus;
    BodyPointsAndJacobian(model, rig, groups, vertices, parameters, plus.data(), &points_plus, nullptr);
    BodyPointsAndJacobian(model, rig, groups, vertices, parameters, minus.data(), &points_minus, nullptr);
    const Eigen::Matrix3Xd difference = (points_plus - points_minus) / (2 * step);
    const Eigen::VectorXd numeric = Eigen::Map<const Eigen::VectorXd>(difference.data(), difference.size());
    worst = std::max(worst, (jacobian.col(k) - numeric).cwiseAbs().maxCoeff());
    largest = std::max(largest, numeric.cwiseAbs().maxCoeff());
  }
  EXPECT_GT(largest, 0.5);  // a leg's length moves the foot by about its own change
  EXPECT_LT(worst, 1e-5);
}

// Three poses of a walk by a body of `truth`'s lengths, seen by a ring of four cameras: the
// silhouettes (kept alive in `views`) and the frames the body fitter starts from (true poses).
std::vector<BodyFitFrame> WalkFrames(const BodyShape& truth, const TrackerOptions& options,
                                     std::vector<std::vector<SilhouetteView>>* views) {
  const BodyModel& model = DefaultModel();
  const Rig& rig = DefaultRig();
  RetargetedClip clip = RetargetClipFile((kSource / "data" / "motion" / "cmu" / "12_03_walk.bvh").string(), model, truth, 30);
  std::vector<Pose> poses = {clip.poses[12], clip.poses[22], clip.poses[32]};
  CentreMotion(Eigen::Vector2d(0, 0), &poses);
  // Poses the rig can take (its hinges, limits and fixed bones), so the true body fits exactly.
  for (Pose& pose : poses) pose = rig.ToPose(rig.FromPose(pose));
  const Calibration calibration = testing::TestRing(4);
  views->clear();
  for (const Pose& pose : poses) views->push_back(testing::RenderedViews(model, truth, pose, calibration, options.contour_samples));
  std::vector<BodyFitFrame> frames;
  for (size_t f = 0; f < poses.size(); ++f) {
    BodyFitFrame frame;
    for (const SilhouetteView& view : (*views)[f]) frame.views.push_back(&view);
    frame.parameters = rig.FromPose(poses[f]);
    frames.push_back(frame);
  }
  return frames;
}

// A body with longer legs, a shorter trunk and shorter arms than the model's mean, seen by four
// cameras in three poses of a walk: fitted from the mean with the plain length prior, the lengths
// the silhouettes see move towards the truth. They do not come all the way (measured 2026-12-15:
// mean error 19.4 mm at the start, 14.3 mm fitted; 2026-12-22, with each solve starting from the
// trust region the one before ended with, 15.3; with the model points spread over the body,
// SpreadVertices, 13.5): the silhouette cost of the true body, poses refitted, is still higher
// than the mean body's, so the terms themselves carry a bias this test will show shrinking when
// it is found. The shipped proportion prior, which lengthens the trunk and arms with the legs,
// held such a body near typical proportions while the points were every 16th vertex (mean error
// 19.6 mm, no better than the start); with the points spread it comes to 9.0 mm (10.4, and the
// plain prior 16.3, with the length prior's weight 200 of 2026-12-24).
TEST(BodyFitterTest, RecoversBoneLengthsFromSilhouettesOfAFewFrames) {
  const BodyModel& model = DefaultModel();
  const Rig& rig = DefaultRig();
  BodyShape truth = BodyShape::Mean(model);
  for (const char* name : {"LeftUpLeg", "RightUpLeg", "LeftLeg", "RightLeg"}) truth.bone_lengths_m[Bone(name)] *= 1.08;
  for (const char* name : {"LowerBack", "Spine", "Spine1"}) truth.bone_lengths_m[Bone(name)] *= 0.92;
  for (const char* name : {"LeftArm", "RightArm", "LeftForeArm", "RightForeArm"}) truth.bone_lengths_m[Bone(name)] *= 0.93;
  TrackerOptions options;
  options.model_points = 500;
  std::vector<std::vector<SilhouetteView>> views;
  const std::vector<BodyFitFrame> frames = WalkFrames(truth, options, &views);
  const BodyShape start = BodyShape::Mean(model);
  const BodyShape shipped = FitBody(model, rig, start, frames, options).shape;
  options.body_proportion_prior_weight = 0;
  const BodyShape plain = FitBody(model, rig, start, frames, options).shape;
  const std::vector<const char*> seen = {"LeftUpLeg", "LeftLeg", "LowerBack", "Spine", "Spine1", "LeftArm", "LeftForeArm"};
  const auto error = [&](const BodyShape& shape) {
    double sum = 0;
    for (const char* name : seen) sum += std::abs(shape.bone_lengths_m[Bone(name)] - truth.bone_lengths_m[Bone(name)]);
    return sum / static_cast<double>(seen.size());
  };
  for (const char* name : seen) {
    const int bone = Bone(name);
    std::printf("%-12s truth %.3f start %.3f fitted %.3f (shipped prior %.3f) m\n", name, truth.bone_lengths_m[bone],
                start.bone_lengths_m[bone], plain.bone_lengths_m[bone], shipped.bone_lengths_m[bone]);
  }
  std::printf("mean length error: start %.1f mm, fitted %.1f mm (shipped prior %.1f)\n", 1000 * error(start),
              1000 * error(plain), 1000 * error(shipped));
  EXPECT_GT(error(start), 0.015);
  EXPECT_LT(error(plain), 0.85 * error(start));
  EXPECT_LT(error(shipped), 0.6 * error(start));
  // The leg comes within 25 mm with the shipped prior (it started 64 mm short; measured 18 mm with
  // the shipped length prior, 100 per relative change, and 10 mm with 30, which the benchmark's
  // MakeHuman subjects measured worse: README, "Bone lengths' prior"; 19 mm on 2026-12-22, 21 mm
  // with the points spread, the trunk and arms much nearer).
  const auto leg = [](const BodyShape& shape) {
    return shape.bone_lengths_m[Bone("LeftUpLeg")] + shape.bone_lengths_m[Bone("LeftLeg")];
  };
  EXPECT_NEAR(leg(shipped), leg(truth), 0.025);
}

// The proportion prior (TrackerOptions::body_proportion_prior_weight) on a small person whose
// proportions differ from the mean's (the mean moved along the model's first two length
// components), fitted from the mean scaled 8 % larger than her: the tracker's scale search
// measured the benchmark's small woman 8 % large. The fit's lengths are the mean moved along the
// components (their span holds the difference) and end nearer the truth than the start and
// than with the plain prior (measured 2026-12-21: 21.9 mm at the start, 18.7 with, 19.3 without,
// mean over the bones the silhouettes see; 2026-12-22, the model points spread over the body:
// 13.3 and 17.9; 2026-12-24, the prior centred on the mean instead of the start: 10.0 and 17.9;
// with the length prior's weight 200 instead of 100: 10.1 and 20.1).
// It does not undo the silhouette terms' pull towards larger bodies (the test above): started at her size, the same fit grew her legs and arms by 1–3 cm (20.4 mm
// with, 16.2 without). The benchmark measures what it does on whole sequences (README).
TEST(BodyFitterTest, LengthComponentsShapeTheFitsMove) {
  const BodyModel& model = DefaultModel();
  const Eigen::MatrixXd& components = model.LengthComponents();
  ASSERT_GE(components.cols(), 2);
  BodyShape truth = BodyShape::Mean(model);
  truth.bone_lengths_m += -1.0 * components.col(0) - 1.5 * components.col(1);
  const Eigen::VectorXd& mean = model.MeanBoneLengths();
  BodyShape start = BodyShape::Mean(model);
  start.bone_lengths_m *= 1.08 * truth.bone_lengths_m.dot(mean) / mean.squaredNorm();
  TrackerOptions options;
  options.model_points = 500;
  std::vector<std::vector<SilhouetteView>> views;
  const std::vector<BodyFitFrame> frames = WalkFrames(truth, options, &views);
  // The share of the fit's lengths off the mean that lies in the components' span.
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(components);
  const Eigen::MatrixXd basis = qr.householderQ() * Eigen::MatrixXd::Identity(components.rows(), components.cols());
  const auto in_span = [&](const BodyShape& fit) {
    const Eigen::VectorXd move = fit.bone_lengths_m - mean;
    return (basis * (basis.transpose() * move)).norm() / move.norm();
  };
  const std::vector<const char*> seen = {"LeftUpLeg", "LeftLeg", "LowerBack", "Spine", "Spine1", "LeftArm", "LeftForeArm"};
  const auto error = [&](const BodyShape& shape) {
    double sum = 0;
    for (const char* name : seen) sum += std::abs(shape.bone_lengths_m[Bone(name)] - truth.bone_lengths_m[Bone(name)]);
    return sum / static_cast<double>(seen.size());
  };
  const BodyShape with = FitBody(model, DefaultRig(), start, frames, options).shape;
  options.body_proportion_prior_weight = 0;
  const BodyShape without = FitBody(model, DefaultRig(), start, frames, options).shape;
  std::printf("lengths off the mean in the components' span: %.2f with the proportion prior, %.2f without; length error "
              "%.1f mm at the start, %.1f with, %.1f without\n",
              in_span(with), in_span(without), 1000 * error(start), 1000 * error(with), 1000 * error(without));
  EXPECT_GT(in_span(with), 0.97);
  EXPECT_LT(error(with), 0.9 * error(start));
  EXPECT_LT(error(with), 0.65 * error(without));
}

}  // namespace
}  // namespace mocap
