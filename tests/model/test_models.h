// Small models and random subjects shared by the model tests.
#pragma once

#include <random>

#include "model/body_model.h"
#include "model/pose.h"
#include "model/synthetic_body.h"

namespace mocap::testing {

// The procedural humanoid at a test-friendly size (8 x 100 = 800 vertices, 4 weights at most).
inline const BodyModel& SmallBody() {
  static const BodyModel model = [] {
    SyntheticBodyOptions options;
    options.vertices_per_ring = 8;
    options.num_rings = 100;
    options.max_weights_per_vertex = 4;
    options.weight_falloff_m = 0.08;
    return MakeSyntheticBody(options);
  }();
  return model;
}

inline Pose RandomPose(const BodyModel& model, std::mt19937* random, double scale_rad = 0.6) {
  std::normal_distribution<double> normal;
  Pose pose = Pose::Rest(model);
  pose.root_translation_m = Eigen::Vector3d(normal(*random), normal(*random), 1.0 + normal(*random));
  pose.root_rotation_rad = Eigen::Vector3d(normal(*random), normal(*random), normal(*random));
  for (int bone = 0; bone < model.NumBones(); ++bone) {
    if (bone == model.Tree().Root()) continue;
    for (int axis = 0; axis < 3; ++axis) pose.bone_rotations_rad(axis, bone) = scale_rad * normal(*random);
  }
  return pose;
}

inline BodyShape RandomShape(const BodyModel& model, std::mt19937* random) {
  std::normal_distribution<double> normal;
  BodyShape shape = BodyShape::Mean(model);
  for (int bone = 0; bone < model.NumBones(); ++bone) shape.bone_lengths_m[bone] *= 1.0 + 0.1 * normal(*random);
  for (int k = 0; k < model.NumShapeComponents(); ++k) shape.shape[k] = normal(*random);
  return shape;
}

}  // namespace mocap::testing
