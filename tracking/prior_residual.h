// A parameter block kept near a target, each parameter with its own weight:
// r_i = w_i (p_i − target_i). The pose fitter's temporal prior and the body fitter's length and
// shape priors.
#pragma once

#include <utility>

#include <Eigen/Core>
#include <ceres/ceres.h>

namespace mocap {

class PriorResidual : public ceres::CostFunction {
 public:
  PriorResidual(Eigen::VectorXd target, Eigen::VectorXd weights) : target_(std::move(target)), weights_(std::move(weights)) {
    set_num_residuals(static_cast<int>(target_.size()));
    mutable_parameter_block_sizes()->push_back(static_cast<int>(target_.size()));
  }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const Eigen::Index n = target_.size();
    for (Eigen::Index i = 0; i < n; ++i) residuals[i] = weights_[i] * (parameters[0][i] - target_[i]);
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> jacobian(jacobians[0], n, n);
      jacobian.setZero();
      jacobian.diagonal() = weights_;
    }
    return true;
  }

 private:
  Eigen::VectorXd target_;
  Eigen::VectorXd weights_;
};

}  // namespace mocap
