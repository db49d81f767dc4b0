// The articulated body as a MuJoCo model (MJCF XML), for cross-checking our inverse dynamics
// with mj_inverse and for users who want to simulate the subject (`mocap export-mjcf`).
//
// One <body> per bone, in the bone's rest frame (origin at its head, y along the bone), nested
// as the kinematic tree; the root has a free joint, rig ball joints become MuJoCo ball joints,
// hinges hinge joints about the rig's axis, fixed bones no joint (welded to their parent).
// MuJoCo's coordinates then match ours (tracking/inverse_dynamics.h): a free joint's qvel is
// the linear velocity in world axes and the angular velocity in body axes, a ball joint's the
// angular velocity in the child's axes. Inertial parameters are written as computed
// (tracking/inertia.h): mass, centre of mass and principal axes per body. Capsules along the
// bones are for looks and for contact with the optional floor only (they do not collide with
// one another and do not add mass).
#pragma once

#include <filesystem>
#include <string>

#include <Eigen/Core>

#include "model/body_model.h"
#include "model/rig.h"
#include "tracking/inverse_dynamics.h"

namespace mocap {

struct MjcfOptions {
  // The world's up direction; gravity is −9.81 m/s² along it and the body stands along it.
  Eigen::Vector3d world_up = Eigen::Vector3d::UnitZ();
  // Adds a plane at height 0 (the body's soles rest on it in the written rest pose).
  bool floor = false;
  // Writes the rig's limits: hinge ranges as they are, ball joints as the cone that holds the
  // rig's box of axis-angle limits.
  bool joint_limits = true;
  // Simulation time step, seconds.
  double timestep_s = 0.002;
  // The model's name in the file.
  std::string name = "mocap_subject";
  bool Check() const;  // logs each violated constraint and returns false
};

// The MJCF document of `body` (made with MakeArticulatedBody from the same model, rig and
// shape). The root is placed upright in its rest pose with the lowest template point at height
// 0. Throws std::invalid_argument when `body` does not belong to `model`.
std::string MjcfDocument(const BodyModel& model, const BodyShape& shape, const Rig& rig, const ArticulatedBody& body,
                         const MjcfOptions& options);

// The world_from_model rotation of the written rest pose: model up onto world up, the model's
// forward onto the horizontal direction nearest to world −y (the project's convention for a
// Z-up world: WorldFromYUp()).
Eigen::Matrix3d UprightWorldFromModel(const BodyModel& model, const Eigen::Vector3d& world_up);

// Bone lengths and shape scores read from a JSON file holding "bone_lengths" ({bone: metres})
// and "shape" ([scores]): a track's summary.json, a tracker frame or a fit-scan --json file.
// Bones it does not name keep the model's mean length; other keys are ignored (they belong to
// those files). Throws InputError naming the file and the field.
BodyShape ReadSubjectShape(const BodyModel& model, const std::filesystem::path& path);

}  // namespace mocap
