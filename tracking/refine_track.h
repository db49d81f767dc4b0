// A written track refined with the physics prior over a sliding window (tracking/physics_refiner.h),
// as a step after tracking: `mocap refine`. The output is a track folder like the input (poses/,
// summary.json), each frame's pose refined and its contacts inferred on the refined motion.
#pragma once

#include <filesystem>

#include <Eigen/Core>

#include "model/body_model.h"
#include "model/rig.h"
#include "tracking/physics_options.h"

namespace mocap {

struct RefineTrackStats {
  int frames = 0;   // frames read
  int refined = 0;  // frames with a pose, refined
  double ms_per_frame = 0;
};

// Reads the track in `track` (with its subject from summary.json), refines every run of
// consecutive frames with status "ok", and writes the result to `out` (each file atomically).
// Frames without a pose, or not "ok", are copied as they are. Throws InputError naming the file
// for a malformed track, and when options.refine.window_frames is 0.
RefineTrackStats RefineTrack(const BodyModel& model, const Rig& rig, const std::filesystem::path& track,
                             const std::filesystem::path& out, const PhysicsOptions& options,
                             const Eigen::Vector3d& world_up);

}  // namespace mocap
