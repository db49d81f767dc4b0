// A sequence folder tracked into an output folder: masks read per frame (in parallel over
// cameras), the tracker run on them, and the contract files written (DESIGN.md): poses/<frame>.json
// atomically as each frame becomes final, then summary.json.
#pragma once

#include <filesystem>

#include "model/body_model.h"
#include "model/rig.h"
#include "tracking/physics_options.h"
#include "tracking/tracker_options.h"
#include "tracking/track_writer.h"

namespace mocap {

// What to track and where to write it.
struct TrackJob {
  std::filesystem::path sequence;        // calibration.toml, sequence.json, masks/<camera>/
  std::filesystem::path out;             // poses/<frame>.json, summary.json
  std::filesystem::path masks_dir;       // default: sequence/masks
  std::filesystem::path overlay_folder;  // a PNG per frame when set
  int first_frame = 0;
  int max_frames = 0;  // 0: all
  // A camera left out of the fit: its masks are read, and each final frame's model silhouette
  // is compared with them (fit.holdout_iou; summary "holdout"). Empty: every camera fits.
  std::string holdout_camera;
  const PhysicsOptions* physics = nullptr;  // the physics prior when set
  // Every frame's masks read before the first is tracked, so that the tracking stage is timed
  // alone (silhouettes given), not beside the reading; holds all the frames' views in memory
  // (about 10 MB a frame for 4 cameras at 540x960).
  bool preload = false;
};

// Tracks a sequence folder's masks (<masks_dir>/<camera>/<frame>.png, by default the
// sequence's masks/; `mocap silhouettes` makes them from video) into `job.out`: poses/<frame>.json
// written atomically as each frame is done, then summary.json. A camera whose masks are slightly
// smaller than its calibrated image (or uniformly scaled) is resampled to them
// (capture/calibration_check.h). With `physics`, the physics prior joins the fit and each frame
// gains "contacts" (and "dynamics": joint torques and contact forces, when physics->write_dynamics).
// With `overlay_folder`, a PNG per frame shows every view's silhouette (grey) with the fitted
// model's outline (red).
// Bad input is survived and recorded in summary.json "input_problems": a camera whose
// calibration section is broken (NaN, missing key) or whose silhouettes disagree with the others
// (a moved or rotated camera; tracking/tracker.h) is left out; a missing, unreadable or
// wrongly sized mask leaves its view out of that frame. Throws InputError naming the folder
// when it has no calibration or no masks at all.
SequenceTrackStats TrackSequence(const TrackJob& job, const BodyModel& model, const Rig& rig, const TrackerOptions& options);

}  // namespace mocap
