// Pose fitting to joints and to meshes: the analytic gradient against finite differences, and
// recovery of known poses.
#include "model/scan_fit.h"

#include <gtest/gtest.h>

#include "model/pose_io.h"
#include "model/skinning.h"
#include "tests/model/test_models.h"

namespace mocap {
namespace {

Eigen::Matrix3Xd Template(const BodyModel& model) { return model.Data().mean_vertices_m; }

TEST(ScanFitTest, MeshCostGradientMatchesFiniteDifferences) {
  const BodyModel& model = testing::SmallBody();
  std::mt19937 random(21);
  const Eigen::VectorXd lengths = model.MeanBoneLengths();
  const Eigen::Matrix3Xd target = SkinTemplate(model, lengths, Template(model), testing::RandomPose(model, &random, 0.4));
  const Eigen::VectorXd parameters = PoseToVector(model, testing::RandomPose(model, &random, 0.4));
  Eigen::VectorXd gradient;
  EvaluatePoseMeshCost(model, lengths, Template(model), target, parameters, &gradient);
  // Central differences: O(h²) truncation and 1e-16/h rounding on a cost of order 1 m²;
  // h = 1e-6 keeps both below 1e-8.
  constexpr double kStep = 1e-6;
  double worst = 0;
  for (int i = 0; i < parameters.size(); ++i) {
    Eigen::VectorXd plus = parameters, minus = parameters;
    plus[i] += kStep;
    minus[i] -= kStep;
    const double numeric = (EvaluatePoseMeshCost(model, lengths, Template(model), target, plus, nullptr) -
                            EvaluatePoseMeshCost(model, lengths, Template(model), target, minus, nullptr)) /
                           (2 * kStep);
    worst = std::max(worst, std::abs(numeric - gradient[i]));
  }
  EXPECT_LT(worst, 1e-7);
  EXPECT_GT(gradient.norm(), 1e-3);
}

TEST(ScanFitTest, RecoversAKnownPoseFromJointsThenVertices) {
  const BodyModel& model = testing::SmallBody();
  std::mt19937 random(22);
  const Eigen::VectorXd lengths = model.MeanBoneLengths();
  const Pose truth = testing::RandomPose(model, &random, 0.35);
  const Eigen::Matrix3Xd target = SkinTemplate(model, lengths, Template(model), truth);
  BodyShape shape = BodyShape::Mean(model);
  const Eigen::Matrix3Xd heads = JointPositions(model, shape, truth);
  Eigen::Matrix3Xd tails(3, model.NumBones());
  {
    const auto transforms = SkinningTransformsOf(model, lengths, truth);
    std::vector<RigidTransformd> rest(model.NumBones());
    RestSkeleton(model, lengths.data(), rest.data());
    for (int b = 0; b < model.NumBones(); ++b) {
      const Eigen::Vector3d rest_tail = rest[b] * Eigen::Vector3d(0, lengths[b], 0);
      tails.col(b) = transforms[b].leftCols<3>() * rest_tail + transforms[b].col(3);
    }
  }
  PoseFitOptions options;
  options.max_iterations = 1000;
  options.function_tolerance = 1e-14;
  double joint_rms_m = 0;
  Pose fitted = FitPoseToJoints(model, lengths, heads, tails, options, &joint_rms_m);
  EXPECT_LT(joint_rms_m, 0.01);
  const double before_m = (SkinTemplate(model, lengths, Template(model), fitted) - target).colwise().norm().mean();
  const double after_m = FitPoseToMesh(model, lengths, Template(model), target, options, &fitted);
  EXPECT_LT(after_m, 1e-4);
  EXPECT_LE(after_m, before_m);
}

}  // namespace
}  // namespace mocap
