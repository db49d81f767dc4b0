// Where a clean silhouette fit's error comes from, joint by joint: a CMU clip on a body rendered
// through the benchmark's six-camera ring (3.5 m, 540x960) or a calibrated rig (exact masks at the
// tracker's working scale), and for every sampled frame
//   floor — the rig parameters closest to the true joints (tracking/joint_fit.h): what no fit
//           with this rig and the true bone lengths can beat (hinges, limits, fixed fingers);
//   fit   — the pose fit (tracking/pose_fitter.h) started from the floor (--start) with no temporal
//           prior: where the silhouette cost's own minimum lies, with the lengths known and no
//           tracking at all; with --fit-body the window's body fit (tracking/body_fitter.h) over
//           the sampled frames instead, lengths and shape fitted with the poses;
// both against the true joints. A track's error beyond "fit" is the tracker's (search, body
// estimate, prediction); "fit" beyond "floor" is the silhouette cost's; "floor" is the rig's.
// The body is the default model's mean (as the benchmark's *_mean_* sequences) or a MakeHuman
// subject (as its female and male ones); the fit always uses the default model, with the
// subject's true bone lengths and the mean shape.
//
// Run: build/bench/fit_floor [--clip BVH] [--body makehuman --gender G --height H ...]
//      [--calibration calibration.toml --scale S]
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/imgproc.hpp>

#include "capture/camera_rig.h"
#include "capture/mesh_render.h"
#include "capture/sequence_render.h"
#include "core/calibration.h"
#include "model/body_state.h"
#include "model/makehuman.h"
#include "model/makehuman_assets.h"
#include "model/makehuman_subject.h"
#include "model/model_io.h"
#include "model/pose_io.h"
#include "model/retarget.h"
#include "model/rig.h"
#include "tracking/body_fitter.h"
#include "tracking/joint_fit.h"
#include "tracking/pose_fitter.h"
#include "tracking/silhouette_view.h"
#include "tracking/tracker_options.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;

struct Options {
  std::string clip = (fs::path(MOCAP_DATA_DIR) / "motion" / "cmu" / "12_03_walk.bvh").string();
  std::string config = (fs::path(MOCAP_CONFIG_DIR) / "tracker.json").string();
  std::string rig = (fs::path(MOCAP_CONFIG_DIR) / "rigs" / "cmu_mb.json").string();
  std::string calibration;  // empty: the six-camera ring
  double scale = 1.0;
  std::string body = "model";
  MakeHumanAttributes attributes;
  int first = 10;
  int frames = 9;
  int stride = 5;
  int iterations = 30;
  std::string start = "floor";
  bool fit_body = false;
  std::string from_track;  // also fit from a track's poses (its frame k the k-th sampled)
  int track_first = 10;     // the clip frame of the track's frame 0
};

// The exact masks of `mesh`, made at the ring's size and resized to the working size as
// mocap track does with mask files.
std::vector<SilhouetteView> Views(const Mesh& mesh, const Calibration& full, const Calibration& working, int contour_samples) {
  std::vector<SilhouetteView> views;
  views.reserve(full.cameras.size());
  for (size_t c = 0; c < full.cameras.size(); ++c) {
    cv::Mat mask;
    RenderMesh(mesh, full.cameras[c], MeshRenderOptions{}, nullptr, nullptr, &mask);
    const CameraIntrinsics& small = working.cameras[c].intrinsics;
    if (mask.cols != small.width_px) cv::resize(mask, mask, cv::Size(small.width_px, small.height_px), 0, 0, cv::INTER_AREA);
    views.emplace_back(working.cameras[c], mask, contour_samples);
  }
  return views;
}

int Run(const Options& options) {
  const BodyModel model = ReadBodyModel(fs::path(MOCAP_DATA_DIR) / "models" / "default.mbm");
  const TrackerOptions tracker = ReadTrackerOptions(options.config);
  const Rig rig(model, ReadRigConfig(options.rig));
  // The rendered body, its poses and true joints.
  const BodyModel subject = options.body == "model" ? model : [&] {
    const MakeHumanAssets assets = MakeHumanAssets::ReadPack(ShippedMakeHumanPack(MOCAP_DATA_DIR));
    return MakeHumanSubjectModel(assets, assets.ShapedVertices(options.attributes), "MakeHuman subject");
  }();
  if (subject.NumBones() != model.NumBones()) throw std::runtime_error("the subject's skeleton is not the model's");
  for (int b = 0; b < model.NumBones(); ++b) {
    if (subject.Tree().Name(b) != model.Tree().Name(b)) throw std::runtime_error("the subject's bones are not in the model's order");
  }
  const BodyShape subject_shape = BodyShape::Mean(subject);
  BodyShape shape = BodyShape::Mean(model);
  shape.bone_lengths_m = subject_shape.bone_lengths_m;
  const RetargetedClip clip = RetargetClipFile(options.clip, subject, subject_shape, 30);
  // The sampled stretch in the middle of the ring, as mocap render puts what it renders.
  const int last = options.first + (options.frames - 1) * options.stride;
  if (options.first < 0 || last >= static_cast<int>(clip.poses.size())) {
    throw std::runtime_error("frames " + std::to_string(options.first) + " to " + std::to_string(last) + ": the clip has " +
                             std::to_string(clip.poses.size()));
  }
  std::vector<Pose> poses(clip.poses.begin() + options.first, clip.poses.begin() + last + 1);
  // The rig, and where mocap render puts the person in it: the ring's middle, or the calibrated
  // rig's focus.
  Calibration full;
  Eigen::Vector2d centre_xy = Eigen::Vector2d::Zero();
  if (options.calibration.empty()) {
    RingRigOptions ring;
    ring.num_cameras = 6;
    ring.radius_m = 3.5;
    full = RingRig(ring);
  } else {
    full = ScaleCalibration(ReadCalibrationToml(options.calibration), options.scale);
    centre_xy = RigFocus(full).head<2>();
  }
  CentreMotion(centre_xy, &poses);
  const Calibration working = ScaleCalibration(full, tracker.working_scale);
  BodyState<double> state(subject);
  SetShape(subject, subject_shape, &state);

  const int bones = model.NumBones();
  const int count = options.frames;
  std::printf("%s on %s, frames %d + %d x %d, %s%s\n", fs::path(options.clip).filename().c_str(), subject.Name().c_str(),
              options.first, options.stride, options.frames, options.rig.c_str(),
              options.fit_body ? ", bone lengths and shape fitted over the frames" : "");
  // Every frame's views, truth and floor first: the body fit takes the frames together.
  std::vector<std::vector<SilhouetteView>> views(count);
  std::vector<Eigen::Matrix3Xd> truths(count);
  std::vector<JointFitResult> floors(count);
  std::vector<BodyFitFrame> frames(count);
  for (int k = 0; k < count; ++k) {
    const Pose& pose = poses[k * options.stride];
    SetPose(subject, pose, &state);
    views[k] = Views(Mesh{state.Positions(), subject.Data().faces}, full, working, tracker.contour_samples);
    for (const SilhouetteView& view : views[k]) frames[k].views.push_back(&view);
    truths[k] = JointPositions(subject, subject_shape, pose);
    const Eigen::VectorXd clamped = rig.FromPose(pose);
    floors[k] = FitRigToJoints(model, shape, rig, truths[k], clamped);
    frames[k].parameters = options.start == "floor" ? floors[k].parameters : clamped;
  }
  // The fits: each frame alone with the true lengths, or all with the body fitted to them.
  std::vector<Eigen::VectorXd> fitted(count);
  BodyShape fitted_shape = shape;
  if (options.fit_body) {
    const BodyFitResult body = FitBody(model, rig, shape, frames, tracker);
    fitted = body.parameters;
    fitted_shape = body.shape;
  } else {
    const PoseFitter fitter(model, rig, shape, tracker);
    for (int k = 0; k < count; ++k) {
      const PoseFitResult fit = fitter.Fit(frames[k].views, frames[k].parameters, frames[k].parameters, 0.0, options.iterations);
      fitted[k] = fit.parameters;
      if (options.from_track.empty()) continue;
      // The same frame fitted from where the track put it: which of the two the cost prefers.
      const int clip_frame = options.first + k * options.stride;
      char name[32];
      std::snprintf(name, sizeof(name), "%06d.json", clip_frame - options.track_first);
      const Pose tracked = ReadFramePose(model, fs::path(options.from_track) / "poses" / name).pose;
      const Eigen::VectorXd start = rig.FromPose(tracked);
      const PoseFitResult from_track = fitter.Fit(frames[k].views, start, start, 0.0, options.iterations);
      const auto error_mm = [&](const Eigen::VectorXd& parameters) {
        return 1000 * (JointPositions(model, shape, rig.ToPose(parameters)) - truths[k]).colwise().norm().mean();
      };
      std::printf("frame %3d: from the floor cost %8.1f, %5.1f mm; from the track cost %8.1f, %5.1f mm (the track %5.1f mm)\n",
                  clip_frame, fit.cost, error_mm(fit.parameters), from_track.cost, error_mm(from_track.parameters), error_mm(start));
    }
  }
  Eigen::VectorXd floor_sum = Eigen::VectorXd::Zero(bones), fit_sum = Eigen::VectorXd::Zero(bones);
  for (int k = 0; k < count; ++k) {
    const Eigen::VectorXd fit_errors = (JointPositions(model, fitted_shape, rig.ToPose(fitted[k])) - truths[k]).colwise().norm();
    const Eigen::VectorXd floor_errors = (floors[k].joints - truths[k]).colwise().norm();
    std::printf("frame %3d: floor %5.1f mm, fit %5.1f mm\n", options.first + k * options.stride, 1000 * floor_errors.mean(),
                1000 * fit_errors.mean());
    floor_sum += floor_errors;
    fit_sum += fit_errors;
  }
  if (options.fit_body) {
    std::printf("bone lengths fitted: mean error %.1f mm (started at the truth)\n",
                1000 * (fitted_shape.bone_lengths_m - subject_shape.bone_lengths_m).cwiseAbs().mean());
  }
  std::printf("%-18s %8s %8s   (mm, mean over %d frames)\n", "joint", "floor", "fit", count);
  double hands_floor = 0, hands_fit = 0;
  for (int b = 0; b < bones; ++b) {
    const std::string& name = model.Tree().Name(b);
    std::printf("%-18s %8.1f %8.1f\n", name.c_str(), 1000 * floor_sum[b] / count, 1000 * fit_sum[b] / count);
    // The hands and what hangs from them: the wrists (the Hand bones' heads) and the fingers.
    if (name.find("Hand") != std::string::npos || name.find("Thumb") != std::string::npos ||
        name.find("Finger") != std::string::npos) {
      hands_floor += floor_sum[b];
      hands_fit += fit_sum[b];
    }
  }
  std::printf("%-18s %8.1f %8.1f\n", "MPJPE", 1000 * floor_sum.mean() / count, 1000 * fit_sum.mean() / count);
  std::printf("%-18s %8.1f %8.1f   (the MPJPE's share from the wrists and fingers)\n", "  hands' share",
              1000 * hands_floor / bones / count, 1000 * hands_fit / bones / count);
  return 0;
}

}  // namespace
}  // namespace mocap

int main(int argc, char** argv) {
  mocap::Options options;
  options.attributes.african = options.attributes.asian = options.attributes.caucasian = 1.0 / 3.0;
  CLI::App app{"Splits a clean silhouette fit's joint error into the rig's floor and the silhouette cost's share"};
  app.add_option("--clip", options.clip, "CMU BVH clip (default: the shipped walk)");
  app.add_option("--config", options.config, "Tracker settings (default: configs/tracker.json)");
  app.add_option("--rig", options.rig, "Joint limits (default: configs/rigs/cmu_mb.json)");
  app.add_option("--calibration", options.calibration, "A calibrated rig (calibration.toml) instead of the six-camera ring");
  app.add_option("--scale", options.scale, "With --calibration: its images scaled by this (the benchmark's Pose2Sim rig: 0.5)")
      ->check(CLI::PositiveNumber);
  app.add_option("--body", options.body, "model: the default model's mean body; makehuman: a MakeHuman subject")
      ->check(CLI::IsMember({"model", "makehuman"}));
  app.add_option("--gender", options.attributes.gender, "MakeHuman: 0 female, 1 male");
  app.add_option("--height", options.attributes.height, "MakeHuman: height slider");
  app.add_option("--weight", options.attributes.weight, "MakeHuman: weight slider");
  app.add_option("--muscle", options.attributes.muscle, "MakeHuman: muscle slider");
  app.add_option("--first", options.first, "First clip frame (30 fps)");
  app.add_option("--frames", options.frames, "Frames sampled")->check(CLI::PositiveNumber);
  app.add_option("--stride", options.stride, "Clip frames between samples")->check(CLI::PositiveNumber);
  app.add_option("--start", options.start, "The fit's start: floor, or clamped (the true pose as Rig::FromPose clamps it)")
      ->check(CLI::IsMember({"floor", "clamped"}));
  app.add_flag("--fit-body", options.fit_body,
               "Fit the bone lengths and shape over the frames with their poses (the tracker's window body fit, "
               "tracking/body_fitter.h), started at the true lengths and the mean shape");
  app.add_option("--from-track", options.from_track,
                 "A track of the same frames (mocap track's --out, as rendered by mocap render from --track-first): each "
                 "frame is also fitted from its tracked pose, and both fits' costs printed");
  app.add_option("--track-first", options.track_first, "The clip frame of the track's frame 0 (the benchmark's: 10)");
  app.add_option("--iterations", options.iterations, "Solver iterations of each fit")->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);
  try {
    if (!options.attributes.Check()) throw std::runtime_error("invalid MakeHuman attributes (see above)");
    return mocap::Run(options);
  } catch (const std::exception& error) {
    std::fprintf(stderr, "fit_floor: %s\n", error.what());
    return 1;
  }
}
