// The physics prior's settings as one plain struct, read strictly from configs/physics.json
// (every key known, every value checked; errors name the file and the key).
#pragma once

#include <filesystem>

#include "tracking/contacts.h"
#include "tracking/inertia.h"

namespace mocap {

// Weights of the tracker's physics terms (tracking/physics_prior.h). Every term's rows are
// dimensionless (forces over the body's weight, torques over weight x 1 m, slides over 1 cm);
// its cost is weight x ½ Σ rows², next to the silhouette terms' pixels.
struct PhysicsPriorOptions {
  // The root's generalised force no contact explains.
  double root_weight = 200;
  // Joint torque magnitude.
  double torque_weight = 10;
  // Change of the joint torques from one frame to the next.
  double torque_smoothness_weight = 200;
  // Slide of an active contact point between frames.
  double no_slip_weight = 4;
  // Cauchy scale of the dynamics rows (root, torque, smoothness together), in their units: a
  // frame whose contacts are wrong pulls with bounded force. 0 turns the robust loss off.
  // The defaults were picked on walk_ring6_mean_noisy from five settings (README, "The physics
  // prior"); ten times stronger dynamics weights made the track worse.
  double dynamics_loss_scale = 10;
  bool Check() const;  // logs each violated constraint and returns false
};

struct PhysicsOptions {
  // Density and voxel size of the inertial parameters from the mesh.
  InertiaOptions inertia;
  // Candidates, thresholds and hysteresis of the contact inference.
  ContactOptions contacts;
  // Weights of the tracker's terms.
  PhysicsPriorOptions prior;
  // The tracker writes each frame's joint torques and contact forces ("dynamics").
  bool write_dynamics = false;
  bool Check() const;  // logs each violated constraint and returns false
};

// Reads a physics config; absent keys keep the defaults. Throws InputError naming the file and
// the key of an unknown key, a wrong type or a value out of range.
PhysicsOptions ReadPhysicsOptions(const std::filesystem::path& path);

}  // namespace mocap
