// A sequence folder tracked into an output folder: masks read per frame (in parallel over
// cameras), the tracker run on them, and the contract files written (DESIGN.md): poses/<frame>.json
// atomically as each frame becomes final, then summary.json.
#pragma once

#include <filesystem>

#include "model/body_model.h"
#include "model/rig.h"
#include "tracking/physics_options.h"
#include "tracking/tracker_options.h"

namespace mocap {

struct SequenceTrackStats {
  int frames = 0;
  int tracked = 0;
  int lost = 0;
  int without_silhouette = 0;
  double read_ms = 0;    // per frame: masks read and distance transforms
  double solve_ms = 0;   // per frame: fitting
  double iou_ms = 0;     // per frame: model silhouettes for the IoU check
  double write_ms = 0;   // per frame: JSON
  double seconds = 0;
};

// Tracks a sequence folder's masks (<masks_dir>/<camera>/<frame>.png, by default the
// sequence's masks/; `mocap silhouettes` makes them from video) into `out`: poses/<frame>.json
// written atomically as each frame is done, then summary.json. A camera whose masks are slightly
// smaller than its calibrated image (or uniformly scaled) is resampled to them
// (capture/calibration_check.h). With `physics`, the physics prior joins the fit and each frame
// gains "contacts" (and "dynamics": joint torques and contact forces, when physics->write_dynamics).
// With `overlay_folder`, a PNG per frame shows every view's
// silhouette (grey) with the fitted model's outline (red). Throws InputError naming the folder
// when it has no calibration or masks.
SequenceTrackStats TrackSequence(const std::filesystem::path& sequence, const std::filesystem::path& out,
                                 const BodyModel& model, const Rig& rig, const TrackerOptions& options,
                                 int first_frame, int max_frames, const std::filesystem::path& overlay_folder = {},
                                 const std::filesystem::path& masks_dir = {}, const PhysicsOptions* physics = nullptr);

}  // namespace mocap
