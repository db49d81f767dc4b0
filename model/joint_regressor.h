// A joint regressor: each joint as a fixed weighted sum of mesh vertices, so that joints can be
// read off any mesh of one topology (a registered scan has no rig). Weights of a joint sum to 1,
// which makes the regressor commute with translation.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

namespace mocap {

struct JointRegressor {
  std::vector<std::string> joint_names;
  // Per joint: (vertex, weight) pairs summing to 1.
  std::vector<std::vector<std::pair<int, double>>> weights;

  // Joint positions (3 x joints) of a mesh (3 x V).
  Eigen::Matrix3Xd Apply(const Eigen::Matrix3Xd& vertices) const;
  // Throws std::invalid_argument unless weights sum to 1 and indices lie in [0, num_vertices).
  void CheckFor(int num_vertices) const;
};

struct JointRegressorOptions {
  // Candidate vertices per joint: the nearest ones to the joint on the first training mesh.
  // 400 with ridge 1e-7 measured best on held-out MakeHuman subjects, posed and at rest (1.0 mm
  // mean; 48 with 1e-4 gave 7.8 mm: joints deep in the trunk need vertices from all around).
  int num_candidates = 400;
  // Ridge weight pulling the solution towards equal weights, relative to the data term's scale.
  double ridge = 1e-7;
  bool Check() const;  // logs each violated constraint and returns false
};

// Fits each joint's weights by least squares with a sum-to-one constraint over training meshes
// (each 3 x V) and their joints (each 3 x J).
JointRegressor FitJointRegressor(const std::vector<std::string>& joint_names,
                                 const std::vector<Eigen::Matrix3Xd>& meshes,
                                 const std::vector<Eigen::Matrix3Xd>& joints,
                                 const JointRegressorOptions& options);

}  // namespace mocap
