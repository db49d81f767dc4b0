// The default model's mean subject as an articulated body, shared by the physics tests.
#pragma once

#include <filesystem>
#include <random>

#include <Eigen/Core>

#include "model/rig.h"
#include "tests/tracking/default_model.h"
#include "tracking/inertia.h"
#include "tracking/inverse_dynamics.h"

namespace mocap::testing {

inline const BodyInertia& DefaultInertia() {
  static const BodyInertia inertia = ComputeBodyInertia(DefaultModel(), BodyShape::Mean(DefaultModel()), InertiaOptions());
  return inertia;
}

inline const ArticulatedBody& DefaultBody() {
  static const ArticulatedBody body =
      MakeArticulatedBody(DefaultModel(), DefaultRig(), BodyShape::Mean(DefaultModel()), DefaultInertia());
  return body;
}

// Every bone a ball joint without limits: represents any pose exactly (retargeted clips).
inline const Rig& FreeRig() {
  static const Rig rig(DefaultModel(), RigConfig{});
  return rig;
}

inline const ArticulatedBody& FreeBody() {
  static const ArticulatedBody body =
      MakeArticulatedBody(DefaultModel(), FreeRig(), BodyShape::Mean(DefaultModel()), DefaultInertia());
  return body;
}

// Rig coordinates drawn uniformly within `share` of each joint's limits (unlimited ones within
// ±share rad), root translation within ±1 m.
inline Eigen::VectorXd RandomCoordinates(std::mt19937* random, double share) {
  Eigen::VectorXd lower, upper;
  DefaultRig().Bounds(&lower, &upper);
  std::uniform_real_distribution<double> unit(-1, 1);
  Eigen::VectorXd q(DefaultRig().NumParameters());
  for (Eigen::Index i = 0; i < q.size(); ++i) {
    if (i < 3) {
      q[i] = unit(*random);
    } else if (std::isfinite(lower[i]) && std::isfinite(upper[i])) {
      q[i] = 0.5 * (lower[i] + upper[i]) + share * 0.5 * (upper[i] - lower[i]) * unit(*random);
    } else {
      q[i] = share * unit(*random);
    }
  }
  return q;
}

}  // namespace mocap::testing
