// Dual-quaternion skinning (Kavan et al. 2007): each vertex blends its bones' rigid transforms
// as unit dual quaternions, which keeps volume at bent joints where linear blend skinning
// collapses. The scan synthesiser poses MakeHuman's 163-bone rig with it, so that the scans are
// not reproducible by the project's own linear-blend model.
#pragma once

#include <utility>
#include <vector>

#include <Eigen/Core>

#include "core/rigid_transform.h"

namespace mocap {

// Skins `rest_vertices` (3 x V): vertex v gets Σ w·(bone transform) blended as dual quaternions
// over weights[v] = (bone, weight) pairs (normalised), then normalised and applied.
Eigen::Matrix3Xd DualQuaternionSkinning(const Eigen::Matrix3Xd& rest_vertices,
                                        const std::vector<std::vector<std::pair<int, double>>>& weights,
                                        const std::vector<RigidTransformd>& bone_transforms);

}  // namespace mocap
