#include "tracking/joint_fit.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include <ceres/ceres.h>

namespace mocap {
namespace {

// r = joints(parameters) − targets, every joint's three coordinates.
struct JointResidual {
  const BodyModel* model;
  const BodyShape* shape;
  const Rig* rig;
  const Eigen::Matrix3Xd* targets;

  bool operator()(double const* const* parameters, double* residuals) const {
    const Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(parameters[0], rig->NumParameters());
    Eigen::Map<Eigen::Matrix3Xd>(residuals, 3, targets->cols()) = JointPositions(*model, *shape, rig->ToPose(x)) - *targets;
    return true;
  }
};

}  // namespace

JointFitResult FitRigToJoints(const BodyModel& model, const BodyShape& shape, const Rig& rig,
                              const Eigen::Matrix3Xd& targets, const Eigen::VectorXd& start, int max_iterations) {
  if (targets.cols() != model.NumBones() || start.size() != rig.NumParameters()) {
    throw std::invalid_argument("FitRigToJoints: " + std::to_string(targets.cols()) + " targets and " +
                                std::to_string(start.size()) + " parameters for " + std::to_string(model.NumBones()) +
                                " bones and " + std::to_string(rig.NumParameters()) + " rig parameters");
  }
  JointFitResult result;
  result.parameters = start;
  // Forward kinematics is cheap beside a silhouette fit; central differences keep this short.
  ceres::NumericDiffOptions differences;
  auto* cost = new ceres::DynamicNumericDiffCostFunction<JointResidual, ceres::CENTRAL>(
      new JointResidual{&model, &shape, &rig, &targets}, ceres::TAKE_OWNERSHIP, differences);
  cost->AddParameterBlock(rig.NumParameters());
  cost->SetNumResiduals(3 * static_cast<int>(targets.cols()));
  ceres::Problem problem;
  double* x = result.parameters.data();
  problem.AddResidualBlock(cost, nullptr, x);
  Eigen::VectorXd lower, upper;
  rig.Bounds(&lower, &upper);
  for (int i = 0; i < rig.NumParameters(); ++i) {
    // A start outside the limits (a clamped pose's neighbour) is moved inside first.
    if (std::isfinite(lower[i])) x[i] = std::max(x[i], lower[i]);
    if (std::isfinite(upper[i])) x[i] = std::min(x[i], upper[i]);
    if (std::isfinite(lower[i])) problem.SetParameterLowerBound(x, i, lower[i]);
    if (std::isfinite(upper[i])) problem.SetParameterUpperBound(x, i, upper[i]);
  }
  ceres::Solver::Options options;
  options.max_num_iterations = max_iterations;
  options.logging_type = ceres::SILENT;
  options.function_tolerance = 1e-12;
  options.parameter_tolerance = 1e-12;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  result.joints = JointPositions(model, shape, rig.ToPose(result.parameters));
  result.mean_error_m = (result.joints - targets).colwise().norm().mean();
  return result;
}

}  // namespace mocap
