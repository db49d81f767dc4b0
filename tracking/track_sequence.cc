#include "tracking/track_sequence.h"

#include <algorithm>
#include <chrono>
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

namespace {

// A frame's dynamics for the output: joint torques by bone (N m, the bone's axes; one value
// for a hinge), contact forces by candidate (N, world), what the root still needs.
nlohmann::json DynamicsJson(const BodyModel& model, const Rig& rig, const PhysicsPrior& prior, const ContactFrame& contacts,
                            const Eigen::VectorXd& joint_torques) {
  nlohmann::json torques = nlohmann::json::object();
  for (int bone = 0; bone < model.NumBones(); ++bone) {
    const int offset = rig.ParameterOffset(bone);
    if (offset < 6 || joint_torques.size() == 0) continue;
    const int count = rig.Joint(bone).type == JointType::kBall ? 3 : 1;
    std::vector<double> values;
    for (int k = 0; k < count; ++k) values.push_back(joint_torques[offset - 6 + k]);
    torques[model.Tree().Name(bone)] = values;
  }
  nlohmann::json forces = nlohmann::json::object();
  for (size_t i = 0; i < contacts.active.size(); ++i) {
    if (!contacts.active[i]) continue;
    const Eigen::Vector3d& force = contacts.forces_in_world[i];
    forces[prior.Candidates()[i].name] = {force.x(), force.y(), force.z()};
  }
  return {{"lag_frames", 1},
          {"flight", contacts.flight},
          {"joint_torques_nm", torques},
          {"contact_forces_n", forces},
          {"unexplained_root_share", contacts.unexplained_share}};
}

// The input problems of a run, for summary.json: per camera and kind, the frames it hit.
class InputProblems {
 public:
  void Add(const std::string& camera, const std::string& kind, const std::string& example, int frame) {
    Entry& entry = entries_[{camera, kind}];
    if (entry.example.empty()) entry.example = example;
    entry.frames.push_back(frame);
  }
  // A problem not tied to frames (a camera left out for the whole run, or from a frame on).
  void AddWhole(nlohmann::json entry) { whole_.push_back(std::move(entry)); }

  nlohmann::json Json() const {
    nlohmann::json list = whole_;
    for (const auto& [key, entry] : entries_) {
      nlohmann::json ranges = nlohmann::json::array();
      for (size_t i = 0; i < entry.frames.size();) {
        size_t j = i;
        while (j + 1 < entry.frames.size() && entry.frames[j + 1] == entry.frames[j] + 1) ++j;
        ranges.push_back({entry.frames[i], entry.frames[j]});
        i = j + 1;
      }
      list.push_back({{"camera", key.first},
                      {"problem", key.second + " (the view is left out of those frames)"},
                      {"example", entry.example},
                      {"frame_ranges", ranges},
                      {"frames", entry.frames.size()}});
    }
    return list;
  }

 private:
  struct Entry {
    std::string example;
    std::vector<int> frames;
  };
  std::map<std::pair<std::string, std::string>, Entry> entries_;
  nlohmann::json whole_ = nlohmann::json::array();
};

double Median(std::vector<double> values) {
  if (values.empty()) return -1;
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

}  // namespace

SequenceTrackStats TrackSequence(const TrackJob& job, const BodyModel& model, const Rig& rig, const TrackerOptions& options) {
  const fs::path& sequence = job.sequence;
  const fs::path& out = job.out;
  const PhysicsOptions* physics = job.physics;
  if (!options.Check()) throw InputError("track: invalid tracker options (see above)");
  const fs::path masks = job.masks_dir.empty() ? sequence / "masks" : job.masks_dir;
  const auto start = std::chrono::steady_clock::now();
  const fs::path calibration_path = sequence / "calibration.toml";
  if (!fs::exists(calibration_path)) throw InputError(sequence.string() + ": no calibration.toml");
  InputProblems problems_log;
  std::vector<std::string> rejected_cameras;
  const Calibration calibrated = ReadCalibrationToml(calibration_path, &rejected_cameras);
  for (const std::string& rejected : rejected_cameras) {
    spdlog::warn("{} (that camera is left out)", rejected);
    problems_log.AddWhole({{"problem", "calibration section unusable; the camera is left out"}, {"detail", rejected}});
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
      problems_log.AddWhole({{"camera", name}, {"problem", "no masks folder; the camera is left out"}, {"detail", (masks / name).string()}});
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
  if (physics != nullptr) tracker.EnablePhysics(*physics, info.fps);
  SequenceTrackStats stats;
  nlohmann::json failed = nlohmann::json::array();
  std::map<int, SilhouetteView> holdout_views;  // by frame, until the frame is final
  std::vector<double> holdout_iou, holdout_fitted_iou;
  Progress progress("track", "frames", last - job.first_frame);
  // Writes a frame the tracker has made final.
  const auto write = [&](const TrackedFrame& tracked) {
    const auto stage = std::chrono::steady_clock::now();
    const int frame = tracked.frame;
    nlohmann::json json;
    if (tracked.parameters.size() > 0) {
      json = FramePoseJson(model, FramePose{frame, frame / info.fps, tracker.Shape(), tracked.pose});
    } else {
      json = {{"frame", frame}, {"time_s", frame / info.fps}, {"units", "m"}};
    }
    nlohmann::json used = nlohmann::json::array();
    for (int v : tracked.used_views) used.push_back(full.cameras[fitted[v]].name);
    json["fit"] = {{"status", tracked.status},        {"cost", tracked.cost},
                   {"iterations", tracked.iterations}, {"views", tracked.views},
                   {"cameras", used},                  {"initialised", tracked.initialised},
                   {"silhouette_iou", tracked.silhouette_iou}, {"solve_ms", tracked.solve_ms}};
    const auto held_out = holdout_views.find(frame);
    if (held_out != holdout_views.end()) {
      if (tracked.status == "ok" && !held_out->second.Empty()) {
        const double iou = tracker.SilhouetteIoU(tracked.parameters, {&held_out->second})[0];
        json["fit"]["holdout"] = {{"camera", job.holdout_camera}, {"silhouette_iou", iou}};
        holdout_iou.push_back(iou);
        double mean = 0;
        for (double value : tracked.silhouette_iou) mean += value / static_cast<double>(tracked.silhouette_iou.size());
        holdout_fitted_iou.push_back(mean);
      }
      holdout_views.erase(held_out);
    }
    if (!tracked.contacts.empty()) json["contacts"] = tracked.contacts;
    if (physics != nullptr && physics->write_dynamics && tracked.physics && tracker.Physics() != nullptr) {
      json["dynamics"] = DynamicsJson(model, rig, *tracker.Physics(), *tracked.physics, tracked.joint_torques);
    }
    WriteFileAtomically(out / "poses" / FrameFileName(frame, "json"), json.dump(1) + "\n");
    if (!job.overlay_folder.empty()) {
      std::vector<cv::Mat> tiles;
      std::vector<std::string> labels;
      for (size_t i = 0; i < tracked.view_masks.size(); ++i) {
        cv::Mat tile;
        cv::cvtColor(tracked.view_masks[i] / 2 + 40, tile, cv::COLOR_GRAY2BGR);
        const auto used_at = std::find(tracked.used_views.begin(), tracked.used_views.end(), static_cast<int>(i));
        const size_t k = static_cast<size_t>(used_at - tracked.used_views.begin());
        if (used_at != tracked.used_views.end() && k < tracked.model_masks.size()) {
          std::vector<std::vector<cv::Point>> contours;
          cv::findContours(tracked.model_masks[k].clone(), contours, cv::RETR_LIST, cv::CHAIN_APPROX_SIMPLE);
          cv::drawContours(tile, contours, -1, cv::Scalar(40, 40, 240), 1, cv::LINE_AA);
        }
        tiles.push_back(tile);
        labels.push_back(full.cameras[fitted[i]].name);
      }
      WritePng(TileImages(tiles, static_cast<int>(tiles.size()), labels), job.overlay_folder / FrameFileName(frame, "png"));
    }
    stats.write_ms += MillisecondsSince(stage);
    stats.solve_ms += tracked.solve_ms;
    stats.iou_ms += tracked.iou_ms;
    ++stats.frames;
    if (tracked.status == "ok") {
      ++stats.tracked;
    } else {
      failed.push_back({{"frame", frame}, {"status", tracked.status}});
      (tracked.status == "lost" ? stats.lost : stats.without_silhouette)++;
    }
    progress.Advance(1);
  };
  for (int frame = job.first_frame; frame < last; ++frame) {
    auto stage = std::chrono::steady_clock::now();
    std::vector<std::unique_ptr<SilhouetteView>> loaded(cameras.size());
    std::vector<std::pair<std::string, std::string>> problems(cameras.size());  // kind, detail
    ParallelFor(static_cast<int>(cameras.size()), options.threads, [&](int i) {
      const Camera& camera = full.cameras[cameras[i]];
      const Camera& small = working.cameras[cameras[i]];
      const fs::path path = MaskFile(masks, camera.name, frame);
      cv::Mat mask = cv::imread(path.string(), cv::IMREAD_GRAYSCALE);
      if (mask.empty()) {
        problems[i] = {"mask missing or unreadable", path.string()};
      } else if (mask.cols != camera.intrinsics.width_px || mask.rows != camera.intrinsics.height_px) {
        problems[i] = {"mask of another size than the calibration's " + std::to_string(camera.intrinsics.width_px) + "x" +
                           std::to_string(camera.intrinsics.height_px),
                       path.string() + ": " + std::to_string(mask.cols) + "x" + std::to_string(mask.rows)};
      }
      if (problems[i].first.empty()) {
        cv::resize(mask, mask, cv::Size(small.intrinsics.width_px, small.intrinsics.height_px), 0, 0, cv::INTER_AREA);
      } else {
        mask = cv::Mat(small.intrinsics.height_px, small.intrinsics.width_px, CV_8U, cv::Scalar(0));
      }
      loaded[i] = std::make_unique<SilhouetteView>(small, mask, options.contour_samples);
    });
    std::vector<SilhouetteView> views;
    for (size_t i = 0; i < loaded.size(); ++i) {
      if (static_cast<int>(i) == holdout) {
        holdout_views.emplace(frame, std::move(*loaded[i]));
      } else {
        views.push_back(std::move(*loaded[i]));
      }
      if (!problems[i].first.empty()) {
        spdlog::warn("frame {}: {}: {} (view left out)", frame, problems[i].second, problems[i].first);
        problems_log.Add(full.cameras[cameras[i]].name, problems[i].first, problems[i].second, frame);
      }
    }
    stats.read_ms += MillisecondsSince(stage);

    for (const TrackedFrame& tracked : tracker.Track(frame, std::move(views))) write(tracked);
  }
  for (const TrackedFrame& tracked : tracker.Finish()) write(tracked);
  progress.Finish();
  stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const double per_frame = 1.0 / std::max(1, stats.frames);
  stats.read_ms *= per_frame;
  stats.solve_ms *= per_frame;
  stats.iou_ms *= per_frame;
  stats.write_ms *= per_frame;
  for (const Tracker::LeftOutView& view : tracker.LeftOutViews()) {
    problems_log.AddWhole({{"camera", full.cameras[fitted[view.view]].name},
                           {"problem", "its silhouettes disagree with the other cameras': the calibration is likely wrong "
                                       "(camera moved or rotated); left out from the frame it was found on"},
                           {"from_frame", view.frame},
                           {"held_out_iou", view.held_out_iou},
                           {"others_iou", view.others_iou}});
  }
  const nlohmann::json input_problems = problems_log.Json();
  stats.input_problems = static_cast<int>(input_problems.size());

  nlohmann::json lengths = nlohmann::json::object();
  const BodyShape& measured = tracker.Shape();
  for (int bone = 0; bone < model.NumBones(); ++bone) lengths[model.Tree().Name(bone)] = measured.bone_lengths_m[bone];
  nlohmann::json cameras_used = nlohmann::json::array();
  for (size_t v = 0; v < fitted.size(); ++v) {
    const bool left_out = std::any_of(tracker.LeftOutViews().begin(), tracker.LeftOutViews().end(),
                                      [v](const Tracker::LeftOutView& view) { return view.view == static_cast<int>(v); });
    if (!left_out) cameras_used.push_back(full.cameras[fitted[v]].name);
  }
  nlohmann::json summary = {
      {"sequence", sequence.string()},
      {"model", model.Name()},
      {"fps", info.fps},
      {"frames", stats.frames},
      {"tracked", stats.tracked},
      {"cameras", cameras_used},
      {"bone_lengths", lengths},
      {"shape", std::vector<double>(measured.shape.data(), measured.shape.data() + measured.shape.size())},
      {"body_estimation",
       {{"bone_length_scale", tracker.MeasuredScale()},
        {"method", tracker.BodyFitted()
                       ? "bone lengths (left and right shared) and shape fitted jointly with the poses of " +
                             std::to_string(options.body_frames) + " frames of the first " +
                             std::to_string(options.window_frames) + " tracked, after a uniform scale on the first"
                       : "uniform scale of the model's mean bone lengths, measured on the first frame found"}}},
      {"silhouettes", "precomputed masks (masks/)"},
      {"timings_ms_per_frame", {{"read_masks_and_distance_transforms", stats.read_ms}, {"solve", stats.solve_ms},
                                {"silhouette_iou", stats.iou_ms}, {"write", stats.write_ms}}},
      {"seconds", stats.seconds},
      {"failed_frames", failed},
      {"input_problems", input_problems}};
  if (holdout >= 0) {
    double mean = 0, fitted_mean = 0;
    for (size_t i = 0; i < holdout_iou.size(); ++i) {
      mean += holdout_iou[i] / static_cast<double>(holdout_iou.size());
      fitted_mean += holdout_fitted_iou[i] / static_cast<double>(holdout_iou.size());
    }
    stats.holdout_mean_iou = holdout_iou.empty() ? -1 : mean;
    stats.holdout_median_iou = Median(holdout_iou);
    stats.holdout_min_iou = holdout_iou.empty() ? -1 : *std::min_element(holdout_iou.begin(), holdout_iou.end());
    summary["holdout"] = {{"camera", job.holdout_camera},
                          {"frames", holdout_iou.size()},
                          {"mean_iou", stats.holdout_mean_iou},
                          {"median_iou", stats.holdout_median_iou},
                          {"min_iou", stats.holdout_min_iou},
                          {"fitted_cameras_mean_iou", holdout_iou.empty() ? -1 : fitted_mean},
                          {"about", "the model fitted to the other cameras, compared with this camera's silhouettes"}};
  }
  if (physics != nullptr) {
    summary["physics"] = {{"enabled", true},
                          {"contacts_lag_frames", 1},
                          {"total_mass_kg", tracker.Physics() != nullptr ? tracker.Physics()->Body().total_mass_kg : 0.0}};
  }
  WriteFileAtomically(out / "summary.json", summary.dump(1) + "\n");
  return stats;
}

}  // namespace mocap
