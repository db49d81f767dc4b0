// The physics prior's settings as one plain struct, read strictly from configs/physics.json
// (every key known, every value checked; errors name the file and the key).
#pragma once

#include <filesystem>

#include <nlohmann/json.hpp>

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

// The windowed refinement (tracking/physics_refiner.h): the last window_frames frames'
// poses optimised together, each held near the tracker's fit of it, with the dynamics terms
// between them (the weights of `prior`, scaled by physics_scale, since here they sit next to
// the data term's rows in units of the fit's uncertainty rather than silhouette pixels).
struct PhysicsRefineOptions {
  // Frames optimised together; the oldest leaves final, so frames are written this many minus
  // one frames late. 0: no refinement (the per-frame prior alone).
  int window_frames = 0;
  // The fit's uncertainty: root translation (m), every rotation parameter (rad).
  double translation_sigma_m = 0.01;
  double rotation_sigma_rad = 0.05;
  // The fit's uncertainty of every joint's position (m); 0 leaves the joints term out.
  double joint_sigma_m = 0;
  double physics_scale = 1.0;
  // Each joint torque row in units of that joint's own load (the weight it carries times the
  // distance to its centre of mass) instead of the body's weight x 1 m: light limbs count.
  bool joint_torque_units = true;
  // Weight of the rows that pull each frame's joint torques towards the mean of its neighbours'
  // (in the units above; times physics_scale): smooth torques are what a body does.
  double torque_smoothness_weight = 10;
  // When positive, the dynamics rows get a Cauchy loss of this scale per group (the six root
  // rows; each coordinate's torque and smoothness rows) instead of prior.dynamics_loss_scale on
  // a frame's rows together: a lost limb's torques then no longer switch off the smoothing of
  // the rest of the body.
  double dynamics_group_loss_scale = 0;
  int max_iterations = 3;
  bool Check() const;  // logs each violated constraint and returns false
};

struct PhysicsOptions {
  // Density and voxel size of the inertial parameters from the mesh.
  InertiaOptions inertia;
  // Candidates, thresholds and hysteresis of the contact inference.
  ContactOptions contacts;
  // Weights of the tracker's terms.
  PhysicsPriorOptions prior;
  // The windowed refinement.
  PhysicsRefineOptions refine;
  // The tracker writes each frame's joint torques and contact forces ("dynamics").
  bool write_dynamics = false;
  bool Check() const;  // logs each violated constraint and returns false
};

// Reads a physics config; absent keys keep the defaults. Throws InputError naming the file and
// the key of an unknown key, a wrong type or a value out of range.
PhysicsOptions ReadPhysicsOptions(const std::filesystem::path& path);

// Every setting as the config file spells it (sections and keys of configs/physics.json, no
// "description"): what a run records in its summary.json, and what ReadPhysicsOptions reads
// back to the same options.
nlohmann::json PhysicsOptionsJson(const PhysicsOptions& options);

}  // namespace mocap
