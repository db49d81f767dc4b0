#include "model/joint_regressor.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include <Eigen/Dense>

#include "core/log.h"

namespace mocap {

Eigen::Matrix3Xd JointRegressor::Apply(const Eigen::Matrix3Xd& vertices) const {
  Eigen::Matrix3Xd joints = Eigen::Matrix3Xd::Zero(3, static_cast<Eigen::Index>(weights.size()));
  for (size_t joint = 0; joint < weights.size(); ++joint) {
    for (const auto& [vertex, weight] : weights[joint]) {
      joints.col(static_cast<Eigen::Index>(joint)) += weight * vertices.col(vertex);
    }
  }
  return joints;
}

void JointRegressor::CheckFor(int num_vertices) const {
  if (joint_names.size() != weights.size()) {
    throw std::invalid_argument("JointRegressor: one weight list per joint expected");
  }
  for (size_t joint = 0; joint < weights.size(); ++joint) {
    double sum = 0;
    for (const auto& [vertex, weight] : weights[joint]) {
      if (vertex < 0 || vertex >= num_vertices || !std::isfinite(weight)) {
        throw std::invalid_argument("JointRegressor: joint " + joint_names[joint] +
                                    " has a bad vertex or weight");
      }
      sum += weight;
    }
    if (std::abs(sum - 1) > 1e-6) {
      throw std::invalid_argument("JointRegressor: weights of joint " + joint_names[joint] +
                                  " sum to " + std::to_string(sum));
    }
  }
}

bool JointRegressorOptions::Check() const {
  bool ok = true;
  if (num_candidates < 1) {
    spdlog::error("JointRegressorOptions: num_candidates must be at least 1");
    ok = false;
  }
  if (!(ridge >= 0)) {
    spdlog::error("JointRegressorOptions: ridge must be >= 0");
    ok = false;
  }
  return ok;
}

JointRegressor FitJointRegressor(const std::vector<std::string>& joint_names,
                                 const std::vector<Eigen::Matrix3Xd>& meshes,
                                 const std::vector<Eigen::Matrix3Xd>& joints,
                                 const JointRegressorOptions& options) {
  if (!options.Check()) throw std::invalid_argument("FitJointRegressor: invalid options");
  if (meshes.empty() || meshes.size() != joints.size()) {
    throw std::invalid_argument("FitJointRegressor: one joint set per training mesh expected");
  }
  const Eigen::Index num_vertices = meshes[0].cols();
  const int num_candidates = static_cast<int>(std::min<Eigen::Index>(options.num_candidates, num_vertices));
  JointRegressor regressor;
  regressor.joint_names = joint_names;
  regressor.weights.resize(joint_names.size());
  for (size_t joint = 0; joint < joint_names.size(); ++joint) {
    const Eigen::Index j = static_cast<Eigen::Index>(joint);
    // Candidates: the vertices nearest the joint on the first mesh.
    std::vector<int> order(static_cast<size_t>(num_vertices));
    std::iota(order.begin(), order.end(), 0);
    const Eigen::Vector3d joint_position = joints[0].col(j);
    std::partial_sort(order.begin(), order.begin() + num_candidates, order.end(), [&](int a, int b) {
      return (meshes[0].col(a) - joint_position).squaredNorm() <
             (meshes[0].col(b) - joint_position).squaredNorm();
    });
    order.resize(static_cast<size_t>(num_candidates));

    // Normal equations over x, y and z of every training mesh, sharing one weight vector.
    Eigen::MatrixXd normal = Eigen::MatrixXd::Zero(num_candidates, num_candidates);
    Eigen::VectorXd right = Eigen::VectorXd::Zero(num_candidates);
    for (size_t mesh = 0; mesh < meshes.size(); ++mesh) {
      Eigen::MatrixXd rows(3, num_candidates);
      for (int c = 0; c < num_candidates; ++c) rows.col(c) = meshes[mesh].col(order[c]);
      normal.noalias() += rows.transpose() * rows;
      right.noalias() += rows.transpose() * joints[mesh].col(j);
    }
    // Ridge towards equal weights, then the sum-to-one constraint through a Lagrange multiplier.
    const double ridge = options.ridge * normal.trace() / num_candidates;
    const Eigen::VectorXd equal = Eigen::VectorXd::Constant(num_candidates, 1.0 / num_candidates);
    Eigen::MatrixXd system = Eigen::MatrixXd::Zero(num_candidates + 1, num_candidates + 1);
    system.topLeftCorner(num_candidates, num_candidates) =
        normal + ridge * Eigen::MatrixXd::Identity(num_candidates, num_candidates);
    system.block(0, num_candidates, num_candidates, 1).setOnes();
    system.block(num_candidates, 0, 1, num_candidates).setOnes();
    Eigen::VectorXd rhs(num_candidates + 1);
    rhs.head(num_candidates) = right + ridge * equal;
    rhs[num_candidates] = 1.0;
    const Eigen::VectorXd solution = system.colPivHouseholderQr().solve(rhs);
    const double sum = solution.head(num_candidates).sum();
    for (int c = 0; c < num_candidates; ++c) {
      regressor.weights[joint].emplace_back(order[c], solution[c] / sum);
    }
  }
  return regressor;
}

}  // namespace mocap
