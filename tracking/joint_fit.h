// The rig parameters whose joints come closest to given joint positions: least squares over
// every joint, within the rig's limits (inverse kinematics for a whole skeleton). For a
// ground-truth pose this is the best any fit with this rig and body can reach, its "floor":
// bench/fit_floor uses it to split a track's error into what the rig cannot represent
// (hinges, limits, fixed fingers) and what the silhouette fit adds.
#pragma once

#include <Eigen/Core>

#include "model/body_model.h"
#include "model/pose_io.h"
#include "model/rig.h"

namespace mocap {

struct JointFitResult {
  Eigen::VectorXd parameters;  // rig parameters
  Eigen::Matrix3Xd joints;     // their joint positions (3 x bones, metres)
  double mean_error_m = 0;     // mean distance to the targets over the joints
};

// Fits from `start` (rig.NumParameters() values) towards `targets` (3 x model.NumBones(), world,
// one per bone's head, as JointPositions); throws std::invalid_argument on wrong sizes.
JointFitResult FitRigToJoints(const BodyModel& model, const BodyShape& shape, const Rig& rig,
                              const Eigen::Matrix3Xd& targets, const Eigen::VectorXd& start, int max_iterations = 200);

}  // namespace mocap
