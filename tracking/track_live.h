// Tracking straight from cameras: live V4L2 devices (or video files and image folders read
// the same way), silhouettes made as the frames arrive against a background of the empty
// scene, the tracker run on every group of frames, and the same output files as a recorded
// sequence (tracking/track_writer.h), each frame written as it becomes final.
#pragma once

#include <atomic>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "capture/frame_source.h"
#include "capture/silhouette.h"
#include "model/body_model.h"
#include "model/rig.h"
#include "tracking/physics_options.h"
#include "tracking/track_writer.h"
#include "tracking/tracker_options.h"

namespace mocap {

struct LiveTrackJob {
  std::filesystem::path calibration;  // calibration.toml of the cameras
  // The calibrated camera of each source, in source order; empty: the calibration's cameras in
  // their order.
  std::vector<std::string> camera_names;
  std::filesystem::path out;
  std::filesystem::path overlay_folder;  // a PNG per frame when set
  // Empty-scene plates <backgrounds>/<camera>.png (or .jpg), matched to the first
  // SilhouetteOptions::temporal_frames groups (their colour, and what changed away from the
  // person; those groups are tracked too); empty: the first `empty_frames` groups of frames are
  // taken as the empty scene (the person steps in after them).
  std::filesystem::path backgrounds;
  int empty_frames = 30;
  int max_frames = 0;  // frames tracked before stopping (0: until the sources end or `stop`)
  Eigen::Vector3d world_up = Eigen::Vector3d::UnitZ();
  const PhysicsOptions* physics = nullptr;
  // Set (e.g. from a SIGINT handler) to end the run: the frames held are made final and
  // summary.json is written.
  const std::atomic<bool>* stop = nullptr;
};

// The frame number of a group captured at `timestamp_s`: its time since the run's first group
// at the nominal `fps`, after `previous_frame` (−1 for the first group). Groups a slow tracker
// dropped leave gaps, so "time_s" and the physics prior see the capture times.
int LiveFrameNumber(double timestamp_s, double first_timestamp_s, double fps, int previous_frame);

// Tracks the sources' frames into `job.out`, numbered by LiveFrameNumber. A camera without a
// frame in a group (dropped by a slow consumer, undecodable, ended) is left out of that frame and
// recorded in summary.json "input_problems"; summary.json also gives each camera's read figures
// (frames read, corrupt, dropped) and the rates. Throws InputError naming the file or device for
// a calibration that does not match the sources (count, names, image size) or a missing plate.
SequenceTrackStats TrackLive(const LiveTrackJob& job, std::vector<std::unique_ptr<FrameSource>> sources,
                             const BodyModel& model, const Rig& rig, const TrackerOptions& options,
                             const SilhouetteOptions& silhouettes);

}  // namespace mocap
