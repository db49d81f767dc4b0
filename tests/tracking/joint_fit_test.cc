#include "tracking/joint_fit.h"

#include <stdexcept>

#include <gtest/gtest.h>

#include "model/retarget.h"
#include "tests/tracking/default_model.h"

namespace mocap {
namespace {

using testing::DefaultModel;
using testing::DefaultRig;
using testing::kSource;

// Mid-stride in the shipped CMU walk on the mean body.
Pose WalkPose() {
  const BodyShape shape = BodyShape::Mean(DefaultModel());
  const RetargetedClip clip =
      RetargetClipFile((kSource / "data" / "motion" / "cmu" / "12_03_walk.bvh").string(), DefaultModel(), shape, 30);
  return clip.poses.at(30);
}

TEST(JointFitTest, FindsAPoseTheRigCanTakeFromAFarStart) {
  const BodyModel& model = DefaultModel();
  const BodyShape shape = BodyShape::Mean(model);
  const Eigen::VectorXd truth = DefaultRig().FromPose(WalkPose());
  const Eigen::Matrix3Xd targets = JointPositions(model, shape, DefaultRig().ToPose(truth));
  // Every parameter off by 0.15 (radians; metres for the root's place), alternating in sign.
  Eigen::VectorXd start = truth;
  for (Eigen::Index i = 0; i < start.size(); ++i) start[i] += (i % 2 == 0 ? 0.15 : -0.15);
  const double start_error = (JointPositions(model, shape, DefaultRig().ToPose(start)) - targets).colwise().norm().mean();
  const JointFitResult fit = FitRigToJoints(model, shape, DefaultRig(), targets, start);
  EXPECT_GT(start_error, 0.1);
  EXPECT_LT(fit.mean_error_m, 1e-3);
  EXPECT_LT((fit.joints - targets).colwise().norm().maxCoeff(), 5e-3);
}

TEST(JointFitTest, TheFloorOfAPoseBeyondTheRigBeatsItsClampedCopy) {
  // The clip's elbows open past the rig's elbow limits and its fingers move where the rig holds
  // them fixed: no parameters reach its joints, and the fit does better than the pose's
  // parameters as clamped (Rig::FromPose).
  const BodyModel& model = DefaultModel();
  const BodyShape shape = BodyShape::Mean(model);
  const Pose pose = WalkPose();
  const Eigen::Matrix3Xd targets = JointPositions(model, shape, pose);
  const Eigen::VectorXd clamped = DefaultRig().FromPose(pose);
  const double clamped_error = (JointPositions(model, shape, DefaultRig().ToPose(clamped)) - targets).colwise().norm().mean();
  const JointFitResult fit = FitRigToJoints(model, shape, DefaultRig(), targets, clamped);
  EXPECT_GT(fit.mean_error_m, 2e-3);
  EXPECT_LT(fit.mean_error_m, 0.5 * clamped_error);
  // The trunk's joints are the rig's own: they stay near where the targets have them (a least
  // squares fit over every joint gives up a few millimetres there for the hands).
  for (const char* bone : {"Hips", "Spine1", "Head"}) {
    const int b = *model.Tree().Find(bone);
    EXPECT_LT((fit.joints.col(b) - targets.col(b)).norm(), 5e-3) << bone;
  }
}

TEST(JointFitTest, WrongSizesAreRefused) {
  const BodyModel& model = DefaultModel();
  const Eigen::VectorXd start = Eigen::VectorXd::Zero(DefaultRig().NumParameters());
  EXPECT_THROW(FitRigToJoints(model, BodyShape::Mean(model), DefaultRig(), Eigen::Matrix3Xd::Zero(3, 2), start),
               std::invalid_argument);
  EXPECT_THROW(FitRigToJoints(model, BodyShape::Mean(model), DefaultRig(),
                              Eigen::Matrix3Xd::Zero(3, model.NumBones()), Eigen::VectorXd::Zero(3)),
               std::invalid_argument);
}

}  // namespace
}  // namespace mocap
