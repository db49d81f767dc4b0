// Fitting a body's pose to a registered scan: to joint landmarks (the scan's regressed joints),
// then to every vertex by BFGS (Ceres GradientProblemSolver). Shared by the learner (seed
// Sec. VII step 2c) and `mocap fit-scan`.
//
// The gradient of the vertex error is exact and cheap: the error's derivative with respect to
// each bone's 3x4 skinning transform is accumulated in one pass over the vertices, then chained
// through forward kinematics with small ceres::Jet passes (one per bone's parameters), so no
// per-vertex autodiff is needed.
#pragma once

#include <Eigen/Core>

#include "model/body_model.h"
#include "model/pose.h"

namespace mocap {

struct PoseFitOptions {
  // BFGS iterations at most.
  int max_iterations = 300;
  // Relative change of the error at which BFGS stops.
  double function_tolerance = 1e-12;
  bool Check() const;  // logs each violated constraint and returns false
};

// Parameters of a pose as BFGS sees them: root translation (3), root rotation (3), then three
// axis-angle components per non-root bone in index order.
int PoseParameterCount(const BodyModel& model);
Eigen::VectorXd PoseToVector(const BodyModel& model, const Pose& pose);
Pose VectorToPose(const BodyModel& model, const Eigen::VectorXd& parameters);

// The pose whose bone heads (3 x B) and tails (3 x B) for bone lengths `lengths_m` come closest
// to the given ones, started from a rigid alignment of the rest skeleton. Returns the RMS joint
// distance in metres through `rms_m` when not null.
Pose FitPoseToJoints(const BodyModel& model, const Eigen::VectorXd& lengths_m, const Eigen::Matrix3Xd& heads_m,
                     const Eigen::Matrix3Xd& tails_m, const PoseFitOptions& options, double* rms_m);

// Refines `pose` so that the model with bone lengths `lengths_m`, template `template_m`
// (3 x V, model frame) and the model's skinning weights matches `target_m` (3 x V) vertex by
// vertex (least squares). Returns the mean vertex distance in metres after the fit.
double FitPoseToMesh(const BodyModel& model, const Eigen::VectorXd& lengths_m, const Eigen::Matrix3Xd& template_m,
                     const Eigen::Matrix3Xd& target_m, const PoseFitOptions& options, Pose* pose);

// The vertex cost FitPoseToMesh minimises (mean squared distance, m²) at pose parameters
// `parameters` (PoseToVector layout), and its gradient when `gradient` is not null.
double EvaluatePoseMeshCost(const BodyModel& model, const Eigen::VectorXd& lengths_m, const Eigen::Matrix3Xd& template_m,
                            const Eigen::Matrix3Xd& target_m, const Eigen::VectorXd& parameters,
                            Eigen::VectorXd* gradient);

// The skinned mesh (3 x V) of a template with bone lengths and a pose (model's weights).
Eigen::Matrix3Xd SkinTemplate(const BodyModel& model, const Eigen::VectorXd& lengths_m,
                              const Eigen::Matrix3Xd& template_m, const Pose& pose);

// Per-bone skinning transforms A_b = M_b(q)·M̃_b(ℓ)⁻¹ (3x4) for lengths and pose.
std::vector<Eigen::Matrix<double, 3, 4>> SkinningTransformsOf(const BodyModel& model, const Eigen::VectorXd& lengths_m,
                                                              const Pose& pose);

}  // namespace mocap
