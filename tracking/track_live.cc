#include "tracking/track_live.h"

#include <algorithm>
#include <chrono>
#include <climits>
#include <cmath>
#include <deque>
#include <map>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "capture/background_model.h"
#include "capture/calibration_check.h"
#include "capture/camera_rig.h"
#include "capture/frame_silhouettes.h"
#include "capture/multi_camera_reader.h"
#include "core/calibration.h"
#include "core/error.h"
#include "core/log.h"
#include "core/parallel.h"
#include "core/progress.h"
#include "tracking/tracker.h"

namespace mocap {

namespace fs = std::filesystem;

namespace {

// The calibrated camera of each source, sized to the source's frames where the difference is a
// resampling (capture/calibration_check.h decides, as for recorded sequences).
std::vector<Camera> MatchCameras(const LiveTrackJob& job, const Calibration& calibration,
                                 const std::vector<std::unique_ptr<FrameSource>>& sources) {
  const std::string file = job.calibration.string();
  if (!job.camera_names.empty() && job.camera_names.size() != sources.size()) {
    throw InputError("track: " + std::to_string(sources.size()) + " cameras but " + std::to_string(job.camera_names.size()) +
                     " names given for them");
  }
  if (job.camera_names.empty() && sources.size() > calibration.cameras.size()) {
    throw InputError(file + ": " + std::to_string(calibration.cameras.size()) + " cameras calibrated, " +
                     std::to_string(sources.size()) + " given");
  }
  Calibration chosen;
  std::map<std::string, ImageSize> sizes;
  std::map<std::string, std::string> source_of;
  for (size_t i = 0; i < sources.size(); ++i) {
    const Camera* camera = job.camera_names.empty() ? &calibration.cameras[i] : calibration.Find(job.camera_names[i]);
    if (camera == nullptr) throw InputError(file + ": no camera named '" + job.camera_names[i] + "'");
    chosen.cameras.push_back(*camera);
    const cv::Size size = sources[i]->FrameSize();
    sizes[camera->name] = ImageSize{size.width, size.height};
    source_of[camera->name] = sources[i]->Name();
  }
  const std::vector<ImageSizeMismatch> mismatches = CheckImageSizes(chosen, sizes);
  for (const ImageSizeMismatch& mismatch : mismatches) {
    if (mismatch.decision == ImageSizeDecision::kUnresolved) {
      throw InputError(source_of[mismatch.camera] + " against " + file + ": " + mismatch.explanation);
    }
    spdlog::warn("{}", mismatch.explanation);
  }
  return ApplyImageSizeDecisions(chosen, mismatches).cameras;
}

std::optional<fs::path> FindPlate(const fs::path& folder, const std::string& camera) {
  for (const char* extension : {".png", ".jpg", ".jpeg"}) {
    const fs::path path = folder / (camera + extension);
    if (fs::exists(path)) return path;
  }
  return std::nullopt;
}

}  // namespace

int LiveFrameNumber(double timestamp_s, double first_timestamp_s, double fps, int previous_frame) {
  const long nominal = std::lround((timestamp_s - first_timestamp_s) * fps);
  return std::max(previous_frame + 1, static_cast<int>(std::clamp(nominal, 0L, static_cast<long>(INT_MAX / 2))));
}

SequenceTrackStats TrackLive(const LiveTrackJob& job, std::vector<std::unique_ptr<FrameSource>> sources,
                             const BodyModel& model, const Rig& rig, const TrackerOptions& options,
                             const SilhouetteOptions& silhouettes) {
  if (!options.Check() || !silhouettes.Check()) throw InputError("track: invalid tracker or silhouette options (see above)");
  if (sources.empty()) throw InputError("track: no cameras given");
  if (job.backgrounds.empty() && job.empty_frames < 3) {
    throw InputError("track: without background plates at least 3 empty-scene frames are needed");
  }
  const auto start = std::chrono::steady_clock::now();
  std::vector<std::string> rejected;
  const Calibration calibration = ReadCalibrationToml(job.calibration, &rejected);
  for (const std::string& problem : rejected) spdlog::warn("{} (that camera cannot be used)", problem);
  Calibration cameras;
  cameras.cameras = MatchCameras(job, calibration, sources);
  const int num_cameras = static_cast<int>(sources.size());
  std::vector<std::string> names, sources_named;
  for (const Camera& camera : cameras.cameras) names.push_back(camera.name);
  for (const auto& source : sources) sources_named.push_back(source->Name());
  const Eigen::Vector3d up = job.world_up.normalized();
  const Eigen::Vector3d focus = RigFocus(cameras);

  std::vector<CameraSilhouetteModel> models(num_cameras);
  for (int c = 0; c < num_cameras; ++c) {
    models[c] = PrepareCameraSilhouettes(cameras.cameras[c], sources[c]->FrameSize(), focus, up, silhouettes);
  }
  MultiCameraReader reader(std::move(sources), MultiCameraReaderOptions{});
  const double fps = reader.Fps() > 0 ? reader.Fps() : 30;

  const std::unique_ptr<VisualHullFilter> agreement = MakeAgreementFilter(models, focus, up, silhouettes);

  // The empty scene: plates, or the first frames.
  std::string background;
  std::deque<FrameGroup> held;  // groups read for the background, tracked first
  if (!job.backgrounds.empty()) {
    std::vector<BackgroundModel> plates(num_cameras);
    for (int c = 0; c < num_cameras; ++c) {
      const std::optional<fs::path> plate = FindPlate(job.backgrounds, names[c]);
      if (!plate) throw InputError(job.backgrounds.string() + ": no plate " + names[c] + ".png or .jpg of the empty scene");
      const cv::Mat image = cv::imread(plate->string(), cv::IMREAD_COLOR);
      if (image.empty()) throw InputError(plate->string() + ": unreadable background plate");
      plates[c] = BackgroundFromPlate(image, models[c].working_size, silhouettes.plate_noise);
    }
    // The first frames as well, the person in them: their median corrects the plate's colour to
    // the cameras' exposure now and, away from where the person was (where the plate holds),
    // takes in what moved or stepped in since the plate was taken (CombineBackgrounds, as
    // `mocap silhouettes` does with a whole recording's frames). Where the person was: the
    // cameras' agreement on those frames' silhouettes against the plate so matched, within the
    // region the person can be in (PersonFootprints). Not against the median, as `mocap
    // silhouettes` does: a fraction of a second holds a person who hardly moves, and the median
    // would take them in (measured on a rendered walk's 8 frames: 333 mm against 27 mm).
    std::vector<std::vector<cv::Mat>> first(num_cameras);
    for (int k = 0; k < silhouettes.temporal_frames; ++k) {
      std::optional<FrameGroup> group = reader.Next();
      if (!group) break;
      const bool complete = std::all_of(group->frames.begin(), group->frames.end(),
                                        [](const Frame& frame) { return frame.status == FrameStatus::kOk; });
      for (int c = 0; complete && c < num_cameras; ++c) {
        first[c].push_back(ToWorkingSize(group->frames[c].image, models[c].working_size).clone());
      }
      held.push_back(std::move(*group));
    }
    const size_t moments = first.front().size();
    if (moments >= 3) {
      std::vector<BackgroundModel> temporals(num_cameras), in_region(num_cameras);
      for (int c = 0; c < num_cameras; ++c) {
        temporals[c] = TemporalBackground(first[c], silhouettes.min_noise, silhouettes.max_noise);
        in_region[c] = CombineBackgrounds(plates[c], temporals[c], PersonRegionOrWhole(models[c]));
      }
      std::vector<cv::Mat> footprints(num_cameras);
      if (agreement) footprints = PersonFootprints(first, in_region, models, *agreement, silhouettes, /*margin_px=*/12);
      for (int c = 0; c < num_cameras; ++c) {
        models[c].background = footprints[c].empty() ? in_region[c] : CombineBackgrounds(plates[c], temporals[c], footprints[c]);
      }
    } else {
      for (int c = 0; c < num_cameras; ++c) models[c].background = plates[c];
    }
    background = "plates in " + job.backgrounds.string() +
                 (moments >= 3 ? ", matched to the first " + std::to_string(moments) + " frames" : "");
  } else {
    spdlog::info("track: keep the scene empty: the first {} frames are its background", job.empty_frames);
    std::vector<std::vector<cv::Mat>> empty(num_cameras);
    for (int k = 0; k < job.empty_frames; ++k) {
      const std::optional<FrameGroup> group = reader.Next();
      if (!group) break;
      for (int c = 0; c < num_cameras; ++c) {
        if (group->frames[c].status == FrameStatus::kOk) {
          empty[c].push_back(ToWorkingSize(group->frames[c].image, models[c].working_size).clone());
        }
      }
    }
    for (int c = 0; c < num_cameras; ++c) {
      if (empty[c].size() < 3) {
        throw InputError(sources_named[c] + ": fewer than 3 frames of the empty scene (" + std::to_string(empty[c].size()) + ")");
      }
      models[c].background = TemporalBackground(empty[c], silhouettes.min_noise, silhouettes.max_noise);
    }
    background = "the first " + std::to_string(job.empty_frames) + " frames, taken as the empty scene";
  }

  const Calibration working = ScaleCalibration(cameras, options.working_scale);
  Tracker tracker(model, rig, BodyShape::Mean(model), options, up);
  // The per-frame prior, unless the writer refines the frames over a window instead.
  if (job.physics != nullptr && job.physics->refine.window_frames == 0) tracker.EnablePhysics(*job.physics, fps);
  TrackWriterSetup setup;
  setup.out = job.out;
  setup.overlay_folder = job.overlay_folder;
  setup.fps = fps;
  setup.camera_names = names;
  setup.physics = job.physics;
  setup.world_up = up;
  TrackWriter writer(model, rig, setup);
  for (const std::string& problem : rejected) {
    writer.Problems().AddWhole({{"problem", "calibration section unusable"}, {"detail", problem}});
  }
  Progress progress("track", "frames", job.max_frames);
  const auto write = [&](const TrackedFrame& tracked) {
    writer.Write(tracked, tracker);
    progress.Advance(1);
  };
  int frame = -1, tracked_frames = 0;
  double first_timestamp_s = 0;
  const auto tracking_start = std::chrono::steady_clock::now();
  while (job.max_frames <= 0 || tracked_frames < job.max_frames) {
    if (job.stop != nullptr && job.stop->load()) {
      spdlog::info("track: stopped after {} frames", tracked_frames);
      break;
    }
    std::optional<FrameGroup> group;
    if (!held.empty()) {
      group = std::move(held.front());
      held.pop_front();
    } else {
      group = reader.Next();
    }
    if (!group) break;
    if (frame < 0) first_timestamp_s = group->timestamp_s;
    frame = LiveFrameNumber(group->timestamp_s, first_timestamp_s, fps, frame);
    const auto stage = std::chrono::steady_clock::now();
    const std::vector<cv::Mat> masks = FrameMasks(group->frames, &models, agreement.get(), silhouettes, options.threads);
    std::vector<std::unique_ptr<SilhouetteView>> loaded(num_cameras);
    ParallelFor(num_cameras, options.threads, [&](int c) {
      const Camera& small = working.cameras[c];
      cv::Mat mask(small.intrinsics.height_px, small.intrinsics.width_px, CV_8U, cv::Scalar(0));
      if (!masks[c].empty()) cv::resize(masks[c], mask, mask.size(), 0, 0, cv::INTER_AREA);
      loaded[c] = std::make_unique<SilhouetteView>(small, mask, options.contour_samples);
    });
    std::vector<SilhouetteView> views;
    for (int c = 0; c < num_cameras; ++c) {
      views.push_back(std::move(*loaded[c]));
      const Frame& delivered = group->frames[c];
      if (delivered.status != FrameStatus::kOk) {
        writer.Problems().Add(names[c], "no frame from the camera", delivered.reason, frame);
      }
    }
    writer.AddReadMilliseconds(MillisecondsSince(stage));
    for (const TrackedFrame& tracked : tracker.Track(frame, std::move(views))) write(tracked);
    ++tracked_frames;
  }
  for (const TrackedFrame& tracked : tracker.Finish()) write(tracked);
  progress.Finish();
  const double tracking_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - tracking_start).count();
  reader.Stop();
  nlohmann::json read = nlohmann::json::array();
  for (const CameraReadStats& camera : reader.Stats()) {
    read.push_back({{"camera", camera.name},
                    {"frames_read", camera.frames_read},
                    {"frames_corrupt", camera.frames_corrupt},
                    {"frames_dropped", camera.frames_dropped},
                    {"groups_missing", camera.groups_missing},
                    {"end", camera.end_reason}});
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return writer.Finish(tracker, options, seconds,
                       {{"sources", sources_named},
                        {"live", reader.IsLive()},
                        {"calibration", job.calibration.string()},
                        {"silhouettes", "made while tracking; background: " + background},
                        {"reading", read},
                        {"rates", {{"camera_fps", fps}, {"tracked_fps", tracked_frames / std::max(1e-9, tracking_seconds)}}}});
}

}  // namespace mocap
