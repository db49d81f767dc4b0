#include "capture/sequence_silhouettes.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include "capture/calibration_check.h"
#include "capture/camera_rig.h"
#include "capture/frame_source.h"
#include "capture/image_util.h"
#include "capture/mask_noise.h"
#include "capture/multi_camera_reader.h"
#include "capture/sequence.h"
#include "capture/frame_silhouettes.h"
#include "capture/visual_hull.h"
#include "core/config.h"
#include "core/error.h"
#include "core/parallel.h"
#include "core/progress.h"

namespace mocap {

namespace fs = std::filesystem;

namespace {

using SteadyTime = std::chrono::steady_clock::time_point;

double Median(std::vector<double> values) {
  if (values.empty()) return 0;
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

// One camera's bookkeeping over both passes (what its masks are made with is apart, in a
// CameraSilhouetteModel).
struct CameraWork {
  std::string name;
  BackgroundModel plate;
  BackgroundModel temporal;
  std::vector<cv::Mat> samples;   // frames for the temporal model, at the working size
  std::vector<double> decode_ms;  // per frame decoded in the first pass
  bool has_reference = false;
  double foreground_sum = 0;
  double iou_sum = 0;
  CameraSilhouetteStats stats;
};

}  // namespace

SilhouetteMethod ParseSilhouetteMethod(const std::string& text, const std::string& where) {
  if (text == "colour") return SilhouetteMethod::kColour;
  if (text == "mog2") return SilhouetteMethod::kMog2;
  throw InputError(where + ": unknown silhouette method \"" + text + "\" (expected colour or mog2)");
}

SequenceSilhouetteOptions ReadSilhouetteOptions(const fs::path& path) {
  const nlohmann::json json = ReadJsonFile(path);
  JsonObjectReader reader(json, path.string());
  SequenceSilhouetteOptions options;
  SilhouetteOptions& silhouette = options.silhouette;
  if (reader.Has("description")) {
    std::string description;
    reader.Read("description", &description);
  }
  if (reader.Has("method")) {
    std::string method;
    reader.Read("method", &method);
    options.method = ParseSilhouetteMethod(method, path.string() + ": method");
  }
  reader.Read("use_plates", &options.use_plates);
  reader.Read("use_temporal", &options.use_temporal);
  reader.Read("working_scale", &silhouette.working_scale);
  reader.Read("chroma_sigmas", &silhouette.chroma_sigmas);
  reader.Read("chroma_floor", &silhouette.chroma_floor);
  reader.Read("brightness_sigmas", &silhouette.brightness_sigmas);
  reader.Read("brightness_floor", &silhouette.brightness_floor);
  reader.Read("shadow_min_brightness", &silhouette.shadow_min_brightness);
  reader.Read("plate_noise", &silhouette.plate_noise);
  reader.Read("min_noise", &silhouette.min_noise);
  reader.Read("max_noise", &silhouette.max_noise);
  reader.Read("temporal_frames", &silhouette.temporal_frames);
  reader.Read("open_radius_px", &silhouette.open_radius_px);
  reader.Read("close_radius_px", &silhouette.close_radius_px);
  reader.Read("max_hole_fraction", &silhouette.max_hole_fraction);
  reader.Read("min_component_fraction", &silhouette.min_component_fraction);
  reader.Read("keep_fraction", &silhouette.keep_fraction);
  reader.Read("min_region_overlap", &silhouette.min_region_overlap);
  reader.Read("region_radius_m", &silhouette.region_radius_m);
  reader.Read("region_half_height_m", &silhouette.region_half_height_m);
  reader.Read("hull_voxel_m", &silhouette.hull_voxel_m);
  reader.Read("hull_allowed_misses", &silhouette.hull_allowed_misses);
  reader.Read("hull_min_views", &silhouette.hull_min_views);
  reader.Finish();
  if (!options.Check()) throw InputError(path.string() + ": invalid silhouette options (see above)");
  return options;
}

bool SequenceSilhouetteOptions::Check() const {
  bool ok = silhouette.Check();
  if (first_frame < 0 || frame_count < 0) {
    spdlog::error("SequenceSilhouetteOptions: first_frame and frame_count must not be negative");
    ok = false;
  }
  if (!use_plates && !use_temporal) {
    spdlog::error("SequenceSilhouetteOptions: at least one of the plates and the temporal model is needed");
    ok = false;
  }
  return ok;
}

SequenceSilhouetteStats ExtractSequenceSilhouettes(const fs::path& sequence, const SequenceSilhouetteOptions& options,
                                                   const fs::path& out, const fs::path& reference_masks) {
  if (!options.Check()) throw InputError("silhouette options: see the messages above");
  const SteadyTime run_start = std::chrono::steady_clock::now();
  const SequenceInfo info = ReadSequenceInfo(sequence);
  const SequenceCameras sequence_cameras = OpenSequenceCameras(sequence);
  const Calibration& calibration = sequence_cameras.calibration;
  const auto open_source = [&](int c) { return OpenFrameSource(sequence_cameras.sources[c].path, info.fps); };
  std::vector<std::string> names;
  for (const Camera& camera : calibration.cameras) names.push_back(camera.name);
  const int num_cameras = static_cast<int>(names.size());
  const Eigen::Vector3d focus_in_world = RigFocus(calibration);
  const SilhouetteOptions& silhouette = options.silhouette;
  const int last_frame_wanted = options.frame_count > 0 ? options.first_frame + options.frame_count : -1;
  const auto wanted = [&](int index) {
    return index >= options.first_frame && (last_frame_wanted < 0 || index < last_frame_wanted);
  };

  // Pass 1, a thread per camera: sizes, regions, plates, and the frames of the temporal model.
  std::vector<CameraWork> work(num_cameras);
  std::vector<CameraSilhouetteModel> models(num_cameras);
  const SteadyTime background_start = std::chrono::steady_clock::now();
  ParallelFor(num_cameras, options.threads, [&](int c) {
    CameraWork& camera = work[c];
    camera.name = names[c];
    camera.stats.name = names[c];
    std::unique_ptr<FrameSource> source = open_source(c);
    models[c] = PrepareCameraSilhouettes(calibration.cameras[c], source->FrameSize(), focus_in_world, info.world_up, silhouette);
    camera.has_reference = !reference_masks.empty() && fs::is_directory(reference_masks / names[c]);

    // Frames spread over the wanted range for the temporal model; every frame is decoded once
    // here, which also measures the decoding cost.
    const int available = source->FrameCount() > 0 ? source->FrameCount() : 0;
    const int end = last_frame_wanted < 0 ? available : std::min(available, last_frame_wanted);
    const int span = std::max(0, end - options.first_frame);
    const int samples = options.use_temporal || options.method == SilhouetteMethod::kMog2
                            ? std::min(silhouette.temporal_frames, span)
                            : 0;
    std::vector<int> sample_frames;
    for (int i = 0; i < samples; ++i) sample_frames.push_back(options.first_frame + (span - 1) * i / std::max(1, samples - 1));
    size_t next_sample = 0;
    for (;;) {
      const SteadyTime decode_start = std::chrono::steady_clock::now();
      Frame frame = source->Read();
      if (frame.status == FrameStatus::kEnd || (end > 0 && frame.index >= end)) break;
      if (frame.status != FrameStatus::kOk) continue;
      camera.decode_ms.push_back(MillisecondsSince(decode_start));
      while (next_sample < sample_frames.size() && sample_frames[next_sample] < frame.index) ++next_sample;
      if (next_sample < sample_frames.size() && sample_frames[next_sample] == frame.index) {
        camera.samples.push_back(ToWorkingSize(frame.image, models[c].working_size).clone());
        ++next_sample;
      }
    }

    std::optional<fs::path> plate_path = FindBackground(sequence, names[c]);
    if (!plate_path) plate_path = FindBackground(sequence, sequence_cameras.sources[c].source);
    if (options.use_plates && plate_path) {
      const cv::Mat image = cv::imread(plate_path->string(), cv::IMREAD_COLOR);
      if (image.empty()) throw InputError(plate_path->string() + ": unreadable background plate");
      camera.plate = BackgroundFromPlate(image, models[c].working_size, silhouette.plate_noise);
    }
    if (options.use_temporal && camera.samples.size() >= 3) {
      camera.temporal = TemporalBackground(camera.samples, silhouette.min_noise, silhouette.max_noise);
    }
  });

  // Agreement between cameras, when there are enough of them to disagree.
  const std::unique_ptr<VisualHullFilter> hull = MakeAgreementFilter(models, focus_in_world, info.world_up, silhouette);

  // Where the person was while the temporal model's frames were taken: the plate is trusted
  // there (a person who stays in a place enters the median) and the median elsewhere.
  std::vector<cv::Mat> plate_regions(num_cameras);
  const bool combine = std::all_of(work.begin(), work.end(), [](const CameraWork& camera) {
    return !camera.plate.Empty() && !camera.temporal.Empty();
  });
  if (combine && hull) {
    std::vector<std::vector<cv::Mat>> samples;
    std::vector<BackgroundModel> temporals;
    for (const CameraWork& camera : work) {
      samples.push_back(camera.samples);
      temporals.push_back(camera.temporal);
    }
    plate_regions = PersonFootprints(samples, temporals, models, *hull, silhouette, /*margin_px=*/12);
  }
  ParallelFor(num_cameras, options.threads, [&](int c) {
    CameraWork& camera = work[c];
    CameraSilhouetteModel& model = models[c];
    const cv::Mat region = !plate_regions[c].empty() ? plate_regions[c] : PersonRegionOrWhole(model);
    model.background = CombineBackgrounds(camera.plate, camera.temporal, region);
    camera.stats.background = !camera.plate.Empty() && !camera.temporal.Empty() ? "plate+temporal"
                              : !camera.plate.Empty()                           ? "plate"
                                                                                : "temporal";
    if (options.method == SilhouetteMethod::kMog2) {
      // Trained on the empty scene when there is a plate, else on the sequence's own frames.
      std::vector<cv::Mat> training = camera.samples;
      if (!camera.plate.Empty()) training.assign(5, camera.plate.colour);
      if (training.empty()) throw InputError(sequence.string() + ": camera " + names[c] + " has no frames to train MOG2 on");
      model.mog2 = std::make_unique<Mog2Silhouettes>(training, silhouette);
    } else if (model.background.Empty()) {
      throw InputError(sequence.string() + ": camera " + names[c] +
                       " has no background: no plate in background/ and too few frames for a temporal model");
    }
    camera.samples.clear();
  });
  const double background_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - background_start).count();

  // Pass 2: every frame of all cameras, cameras in parallel.
  std::vector<std::unique_ptr<FrameSource>> sources;
  for (int c = 0; c < num_cameras; ++c) sources.push_back(open_source(c));
  MultiCameraReader reader(std::move(sources), MultiCameraReaderOptions{});
  SequenceSilhouetteStats stats;
  std::vector<double> silhouette_ms;
  while (std::optional<FrameGroup> group = reader.Next()) {
    if (last_frame_wanted >= 0 && group->index >= last_frame_wanted) break;
    if (!wanted(group->index)) continue;
    const SteadyTime start = std::chrono::steady_clock::now();
    const std::vector<cv::Mat> masks = FrameMasks(group->frames, &models, hull.get(), silhouette, options.threads);
    silhouette_ms.push_back(MillisecondsSince(start));
    ParallelFor(num_cameras, options.threads, [&](int c) {
      CameraWork& camera = work[c];
      if (masks[c].empty()) {
        ++camera.stats.frames_missing;
        spdlog::warn("{}: frame {}: no mask ({})", camera.name, group->index, group->frames[c].reason);
        return;
      }
      cv::Mat full = masks[c];
      if (full.size() != models[c].frame_size) {
        cv::resize(masks[c], full, models[c].frame_size, 0, 0, cv::INTER_LINEAR);
        full = full > 127;
      }
      WritePng(full, MaskFile(out, camera.name, group->index));
      ++camera.stats.frames;
      camera.foreground_sum += cv::countNonZero(full) / static_cast<double>(full.total());
      if (camera.has_reference) {
        const cv::Mat reference =
            cv::imread(MaskFile(reference_masks, camera.name, group->index).string(), cv::IMREAD_GRAYSCALE);
        if (!reference.empty() && reference.size() == full.size()) {
          camera.iou_sum += MaskIoU(full, reference);
          ++camera.stats.iou_frames;
        }
      }
    });
    ++stats.frames;
  }
  for (const CameraReadStats& read : reader.Stats()) {
    if (read.frames_corrupt > 0) spdlog::warn("{}: {} frames could not be decoded", read.name, read.frames_corrupt);
  }

  double iou_sum = 0;
  int iou_frames = 0;
  std::vector<double> decode_ms_per_frame;
  for (CameraWork& camera : work) {
    CameraSilhouetteStats& camera_stats = camera.stats;
    if (camera_stats.frames > 0) camera_stats.foreground_fraction = camera.foreground_sum / camera_stats.frames;
    if (camera_stats.iou_frames > 0) camera_stats.mean_iou = camera.iou_sum / camera_stats.iou_frames;
    iou_sum += camera.iou_sum;
    iou_frames += camera_stats.iou_frames;
    stats.cameras.push_back(camera_stats);
  }
  // Decoding of a frame of all cameras: the sum over cameras of each one's median.
  for (const CameraWork& camera : work) stats.read_ms_per_frame += Median(camera.decode_ms);
  stats.mean_iou = iou_frames > 0 ? iou_sum / iou_frames : 0;
  stats.silhouette_ms_per_frame = Median(silhouette_ms);
  stats.background_seconds = background_seconds;
  stats.total_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - run_start).count();
  return stats;
}

}  // namespace mocap
