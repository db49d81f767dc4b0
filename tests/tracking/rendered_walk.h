// Rendered test scenes: a posed body's views, and a short stretch of the shipped CMU walk on the
// default model's mean body rendered through a six-camera ring into a sequence folder; shared by
// the tests that fit or track them.
#pragma once

#include <filesystem>
#include <vector>

#include "capture/camera_rig.h"
#include "capture/mesh_render.h"
#include "capture/sequence_render.h"
#include "model/body_state.h"
#include "model/mesh_io.h"
#include "model/retarget.h"
#include "tracking/silhouette_view.h"
#include "tracking/tracker_options.h"
#include "tests/tracking/default_model.h"

namespace mocap::testing {

// The tests' camera ring: `cameras` cameras 3.5 m from the middle, 270x480 each.
inline Calibration TestRing(int cameras) {
  RingRigOptions ring;
  ring.num_cameras = cameras;
  ring.radius_m = 3.5;
  ring.width_px = 270;
  ring.height_px = 480;
  return RingRig(ring);
}

// The body of `shape` in `pose` rendered by each of `calibration`'s cameras, as the views a fit
// takes (exact masks, `contour_samples` contour samples each).
inline std::vector<SilhouetteView> RenderedViews(const BodyModel& model, const BodyShape& shape, const Pose& pose,
                                                 const Calibration& calibration, int contour_samples) {
  BodyState<double> state(model);
  SetShape(model, shape, &state);
  SetPose(model, pose, &state);
  const Mesh mesh{state.Positions(), model.Data().faces};
  std::vector<SilhouetteView> views;
  views.reserve(calibration.cameras.size());
  for (const Camera& camera : calibration.cameras) {
    cv::Mat image, depth, mask;
    RenderMesh(mesh, camera, MeshRenderOptions{}, &image, &depth, &mask);
    views.emplace_back(camera, mask, contour_samples);
  }
  return views;
}

// Renders frames [first, first + count) of 12_03_walk (30 fps) centred near the origin into
// `folder` (calibration.toml, masks/, groundtruth/), at 270x480 per camera of a ring of
// `cameras`, the mean body's bone lengths scaled by `length_scale`.
inline void RenderRingWalk(const std::filesystem::path& folder, int first, int count, int cameras = 6,
                           double length_scale = 1.0) {
  const BodyModel& model = DefaultModel();
  BodyShape shape = BodyShape::Mean(model);
  shape.bone_lengths_m *= length_scale;
  RetargetedClip clip = RetargetClipFile((kSource / "data" / "motion" / "cmu" / "12_03_walk.bvh").string(), model, shape, 30);
  std::vector<Pose> poses(clip.poses.begin() + first, clip.poses.begin() + first + count);
  CentreMotion(Eigen::Vector2d(0.3, -0.2), &poses);
  SequenceRenderOptions render;
  render.threads = 2;
  RenderSequence(model, shape, poses, TestRing(cameras), render, folder, false);
}

// Tracker settings that keep a test fast (it also runs under the sanitizers): fewer size
// candidates and initial iterations than the defaults, at the rendered resolution.
inline TrackerOptions FastTrackerOptions() {
  TrackerOptions options;
  options.working_scale = 1.0;
  options.heading_candidates = 8;
  options.scale_candidates = 5;
  options.init_iterations = 20;
  return options;
}

}  // namespace mocap::testing
