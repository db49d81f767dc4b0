// Small geometric helpers shared across layers.
#pragma once

#include <algorithm>

#include <Eigen/Core>

namespace mocap {

// Distance from `point` to the segment [a, b] (to a itself when a == b).
inline double SegmentDistance(const Eigen::Vector3d& point, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double t = ab.squaredNorm() > 0 ? std::clamp((point - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
  return (point - (a + t * ab)).norm();
}

}  // namespace mocap
