#include "tracking/track_sequence.h"

#include <algorithm>
#include <chrono>
#include <future>
#include <map>
#include <memory>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "capture/calibration_check.h"
#include "capture/camera_rig.h"
#include "capture/image_util.h"
#include "capture/sequence.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"
#include "core/parallel.h"
#include "core/progress.h"
#include "model/pose_io.h"
#include "tracking/tracker.h"

namespace mocap {

namespace fs = std::filesystem;

SequenceTrackStats TrackSequence(const TrackJob& job, const BodyModel& model, const Rig& rig, const TrackerOptions& options) {
  const fs::path& sequence = job.sequence;
  const fs::path& out = job.out;
  const PhysicsOptions* physics = job.physics;
  if (!options.Check()) throw InputError("track: invalid tracker options (see above)");
  const fs::path masks = job.masks_dir.empty() ? sequence / "masks" : job.masks_dir;
  const auto start = std::chrono::steady_clock::now();
  const fs::path calibration_path = sequence / "calibration.toml";
  if (!fs::exists(calibration_path)) throw InputError(sequence.string() + ": no calibration.toml");
  std::vector<std::string> rejected_cameras;
  nlohmann::json early_problems = nlohmann::json::array();  // for the summary, before the writer exists
  const Calibration calibrated = ReadCalibrationToml(calibration_path, &rejected_cameras);
  for (const std::string& rejected : rejected_cameras) {
    spdlog::warn("{} (that camera is left out)", rejected);
    early_problems.push_back(nlohmann::json({{"problem", "calibration section unusable; the camera is left out"}, {"detail", rejected}}));
  }
  const SequenceInfo info = ReadSequenceInfo(sequence);

  // The cameras with masks.
  std::vector<int> cameras;
  std::map<std::string, ImageSize> mask_sizes;
  for (size_t c = 0; c < calibrated.cameras.size(); ++c) {
    const std::string& name = calibrated.cameras[c].name;
    if (fs::is_directory(masks / name)) {
      cameras.push_back(static_cast<int>(c));
      for (const fs::directory_entry& entry : fs::directory_iterator(masks / name)) {
        if (entry.path().extension() != ".png") continue;
        const cv::Mat first = cv::imread(entry.path().string(), cv::IMREAD_GRAYSCALE);
        if (!first.empty()) mask_sizes[name] = ImageSize{first.cols, first.rows};
        break;
      }
    } else {
      spdlog::warn("{}: camera {} has no {}/ folder; it is left out", sequence.string(), name, (masks / name).string());
      early_problems.push_back(nlohmann::json({{"camera", name}, {"problem", "no masks folder; the camera is left out"}, {"detail", (masks / name).string()}}));
    }
  }
  if (fs::is_directory(masks)) {
    for (const fs::directory_entry& entry : fs::directory_iterator(masks)) {
      if (entry.is_directory() && calibrated.Find(entry.path().filename().string()) == nullptr) {
        spdlog::warn("{}: {} matches no camera of the calibration; it is left out", sequence.string(),
                     entry.path().string());
      }
    }
  }
  if (cameras.empty()) {
    throw InputError(sequence.string() + ": no " + masks.string() +
                     "/<camera>/ folder for any calibrated camera (mocap silhouettes makes them from video)");
  }
  // The held-out camera: read like the others, not given to the tracker.
  int holdout = -1;
  if (!job.holdout_camera.empty()) {
    for (size_t i = 0; i < cameras.size(); ++i) {
      if (calibrated.cameras[cameras[i]].name == job.holdout_camera) holdout = static_cast<int>(i);
    }
    if (holdout < 0) {
      throw InputError(sequence.string() + ": the held-out camera '" + job.holdout_camera +
                       "' is not a calibrated camera with masks");
    }
    if (cameras.size() < 3) throw InputError(sequence.string() + ": holding a camera out needs 3 or more cameras");
  }
  // Masks made from slightly smaller videos: the calibration resampled to them.
  const std::vector<ImageSizeMismatch> mismatches = CheckImageSizes(calibrated, mask_sizes);
  for (const ImageSizeMismatch& mismatch : mismatches) spdlog::warn("{}", mismatch.explanation);
  const Calibration full = ApplyImageSizeDecisions(calibrated, mismatches);
  const Calibration working = ScaleCalibration(full, options.working_scale);
  int num_frames = info.num_frames;
  if (num_frames == 0) {
    for (const fs::directory_entry& entry : fs::directory_iterator(masks / full.cameras[cameras[0]].name)) {
      if (entry.path().extension() == ".png") num_frames = std::max(num_frames, std::stoi(entry.path().stem().string()) + 1);
    }
  }
  const int last = job.max_frames > 0 ? std::min(num_frames, job.first_frame + job.max_frames) : num_frames;
  if (job.first_frame >= last) throw InputError(sequence.string() + ": no frames from " + std::to_string(job.first_frame));

  // The cameras the tracker sees, in its view order.
  std::vector<int> fitted;
  for (size_t i = 0; i < cameras.size(); ++i) {
    if (static_cast<int>(i) != holdout) fitted.push_back(cameras[i]);
  }
  const BodyShape shape = BodyShape::Mean(model);
  Tracker tracker(model, rig, shape, options, info.world_up);
  // The per-frame prior, unless the writer refines the frames over a window instead.
  if (physics != nullptr && physics->refine.window_frames == 0) tracker.EnablePhysics(*physics, info.fps);
  TrackWriterSetup setup;
  setup.out = out;
  setup.overlay_folder = job.overlay_folder;
  setup.fps = info.fps;
  for (int c : fitted) setup.camera_names.push_back(full.cameras[c].name);
  setup.holdout_camera = job.holdout_camera;
  setup.physics = physics;
  setup.world_up = info.world_up;
  TrackWriter writer(model, rig, setup);
  for (const nlohmann::json& problem : early_problems) writer.Problems().AddWhole(problem);
  std::map<int, std::shared_ptr<const SilhouetteView>> holdout_views;  // by frame, until the frame is final
  // A frame's masks read and made into views (off the fitting thread); a problem per camera
  // (kind, detail) where its mask is missing or of the wrong size.
  struct LoadedFrame {
    std::vector<std::unique_ptr<SilhouetteView>> views;
    std::vector<std::pair<std::string, std::string>> problems;
    double milliseconds = 0;
  };
  const auto load = [&](int frame) {
    const auto stage = std::chrono::steady_clock::now();
    LoadedFrame loaded;
    loaded.views.resize(cameras.size());
    loaded.problems.resize(cameras.size());
    ParallelFor(static_cast<int>(cameras.size()), options.threads, [&](int i) {
      const Camera& camera = full.cameras[cameras[i]];
      const Camera& small = working.cameras[cameras[i]];
      const fs::path path = MaskFile(masks, camera.name, frame);
      cv::Mat mask = cv::imread(path.string(), cv::IMREAD_GRAYSCALE);
      std::pair<std::string, std::string>& problem = loaded.problems[i];
      if (mask.empty()) {
        problem = {"mask missing or unreadable", path.string()};
      } else if (mask.cols != camera.intrinsics.width_px || mask.rows != camera.intrinsics.height_px) {
        problem = {"mask of another size than the calibration's " + std::to_string(camera.intrinsics.width_px) + "x" +
                       std::to_string(camera.intrinsics.height_px),
                   path.string() + ": " + std::to_string(mask.cols) + "x" + std::to_string(mask.rows)};
      }
      if (problem.first.empty()) {
        cv::resize(mask, mask, cv::Size(small.intrinsics.width_px, small.intrinsics.height_px), 0, 0, cv::INTER_AREA);
      } else {
        mask = cv::Mat(small.intrinsics.height_px, small.intrinsics.width_px, CV_8U, cv::Scalar(0));
      }
      loaded.views[i] = std::make_unique<SilhouetteView>(small, mask, options.contour_samples);
    });
    loaded.milliseconds = MillisecondsSince(stage);
    return loaded;
  };
  std::vector<LoadedFrame> preloaded;
  if (job.preload) {
    Progress reading("read", "frames", last - job.first_frame);
    for (int frame = job.first_frame; frame < last; ++frame) {
      preloaded.push_back(load(frame));
      reading.Advance(1);
    }
    reading.Finish();
  }
  // Started after any preloading: its rate is the tracking's.
  Progress progress("track", "frames", last - job.first_frame);
  const auto write = [&](const TrackedFrame& tracked) {
    const auto held_out = holdout_views.find(tracked.frame);
    writer.Write(tracked, tracker, held_out != holdout_views.end() ? held_out->second : nullptr);
    if (held_out != holdout_views.end()) holdout_views.erase(held_out);
    progress.Advance(1);
  };
  std::future<LoadedFrame> next;
  if (job.first_frame < last && !job.preload) next = std::async(std::launch::async, load, job.first_frame);
  for (int frame = job.first_frame; frame < last; ++frame) {
    LoadedFrame current = job.preload ? std::move(preloaded[frame - job.first_frame]) : next.get();
    // The next frame's masks are read while this one is fitted.
    if (frame + 1 < last && !job.preload) next = std::async(std::launch::async, load, frame + 1);
    std::vector<std::unique_ptr<SilhouetteView>>& loaded = current.views;
    const std::vector<std::pair<std::string, std::string>>& problems = current.problems;
    std::vector<SilhouetteView> views;
    for (size_t i = 0; i < loaded.size(); ++i) {
      if (static_cast<int>(i) == holdout) {
        holdout_views.emplace(frame, std::shared_ptr<const SilhouetteView>(std::move(loaded[i])));
      } else {
        views.push_back(std::move(*loaded[i]));
      }
      if (!problems[i].first.empty()) {
        spdlog::warn("frame {}: {}: {} (view left out)", frame, problems[i].second, problems[i].first);
        writer.Problems().Add(full.cameras[cameras[i]].name, problems[i].first, problems[i].second, frame);
      }
    }
    writer.AddReadMilliseconds(current.milliseconds);

    for (const TrackedFrame& tracked : tracker.Track(frame, std::move(views))) write(tracked);
  }
  for (const TrackedFrame& tracked : tracker.Finish()) write(tracked);
  progress.Finish();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return writer.Finish(tracker, options, seconds,
                       {{"sequence", sequence.string()}, {"silhouettes", "precomputed masks (" + masks.string() + ")"}});
}

}  // namespace mocap
