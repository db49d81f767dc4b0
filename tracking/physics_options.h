// The physics prior's settings as one plain struct, read strictly from configs/physics.json
// (every key known, every value checked; errors name the file and the key).
#pragma once

#include <filesystem>

#include "tracking/contacts.h"
#include "tracking/inertia.h"

namespace mocap {

struct PhysicsOptions {
  // Density and voxel size of the inertial parameters from the mesh.
  InertiaOptions inertia;
  // Candidates, thresholds and hysteresis of the contact inference.
  ContactOptions contacts;
  bool Check() const;  // logs each violated constraint and returns false
};

// Reads a physics config; absent keys keep the defaults. Throws InputError naming the file and
// the key of an unknown key, a wrong type or a value out of range.
PhysicsOptions ReadPhysicsOptions(const std::filesystem::path& path);

}  // namespace mocap
