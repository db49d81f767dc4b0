#include "tracking/track_sequence.h"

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

}  // namespace

SequenceTrackStats TrackSequence(const fs::path& sequence, const fs::path& out, const BodyModel& model, const Rig& rig,
                                 const TrackerOptions& options, int first_frame, int max_frames,
                                 const fs::path& overlay_folder, const fs::path& masks_dir,
                                 const PhysicsOptions* physics) {
  if (!options.Check()) throw InputError("track: invalid tracker options (see above)");
  const fs::path masks = masks_dir.empty() ? sequence / "masks" : masks_dir;
  const auto start = std::chrono::steady_clock::now();
  const fs::path calibration_path = sequence / "calibration.toml";
  if (!fs::exists(calibration_path)) throw InputError(sequence.string() + ": no calibration.toml");
  const Calibration calibrated = ReadCalibrationToml(calibration_path);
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
  const int last = max_frames > 0 ? std::min(num_frames, first_frame + max_frames) : num_frames;
  if (first_frame >= last) throw InputError(sequence.string() + ": no frames from " + std::to_string(first_frame));

  const BodyShape shape = BodyShape::Mean(model);
  Tracker tracker(model, rig, shape, options, info.world_up);
  if (physics != nullptr) tracker.EnablePhysics(*physics, info.fps);
  SequenceTrackStats stats;
  nlohmann::json failed = nlohmann::json::array();
  Progress progress("track", "frames", last - first_frame);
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
    json["fit"] = {{"status", tracked.status},        {"cost", tracked.cost},
                   {"iterations", tracked.iterations}, {"views", tracked.views},
                   {"initialised", tracked.initialised}, {"silhouette_iou", tracked.silhouette_iou},
                   {"solve_ms", tracked.solve_ms}};
    if (!tracked.contacts.empty()) json["contacts"] = tracked.contacts;
    if (physics != nullptr && physics->write_dynamics && tracked.physics && tracker.Physics() != nullptr) {
      json["dynamics"] = DynamicsJson(model, rig, *tracker.Physics(), *tracked.physics, tracked.joint_torques);
    }
    WriteFileAtomically(out / "poses" / FrameFileName(frame, "json"), json.dump(1) + "\n");
    if (!overlay_folder.empty()) {
      std::vector<cv::Mat> tiles;
      std::vector<std::string> labels;
      size_t used = 0;
      for (size_t i = 0; i < tracked.view_masks.size(); ++i) {
        cv::Mat tile;
        cv::cvtColor(tracked.view_masks[i] / 2 + 40, tile, cv::COLOR_GRAY2BGR);
        if (cv::countNonZero(tracked.view_masks[i]) > 0 && used < tracked.model_masks.size()) {
          std::vector<std::vector<cv::Point>> contours;
          cv::findContours(tracked.model_masks[used++].clone(), contours, cv::RETR_LIST, cv::CHAIN_APPROX_SIMPLE);
          cv::drawContours(tile, contours, -1, cv::Scalar(40, 40, 240), 1, cv::LINE_AA);
        }
        tiles.push_back(tile);
        labels.push_back(full.cameras[cameras[i]].name);
      }
      WritePng(TileImages(tiles, static_cast<int>(tiles.size()), labels), overlay_folder / FrameFileName(frame, "png"));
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
  for (int frame = first_frame; frame < last; ++frame) {
    auto stage = std::chrono::steady_clock::now();
    std::vector<std::unique_ptr<SilhouetteView>> loaded(cameras.size());
    std::vector<std::string> problems(cameras.size());
    ParallelFor(static_cast<int>(cameras.size()), options.threads, [&](int i) {
      const Camera& camera = full.cameras[cameras[i]];
      const fs::path path = MaskFile(masks, camera.name, frame);
      cv::Mat mask = cv::imread(path.string(), cv::IMREAD_GRAYSCALE);
      if (mask.empty()) {
        problems[i] = path.string() + ": missing or unreadable";
        mask = cv::Mat(working.cameras[cameras[i]].intrinsics.height_px, working.cameras[cameras[i]].intrinsics.width_px, CV_8U, cv::Scalar(0));
      } else if (mask.cols != camera.intrinsics.width_px || mask.rows != camera.intrinsics.height_px) {
        problems[i] = path.string() + ": " + std::to_string(mask.cols) + "x" + std::to_string(mask.rows) +
                      ", the calibration says " + std::to_string(camera.intrinsics.width_px) + "x" +
                      std::to_string(camera.intrinsics.height_px);
        mask = cv::Mat(working.cameras[cameras[i]].intrinsics.height_px, working.cameras[cameras[i]].intrinsics.width_px, CV_8U, cv::Scalar(0));
      } else {
        const Camera& small = working.cameras[cameras[i]];
        cv::resize(mask, mask, cv::Size(small.intrinsics.width_px, small.intrinsics.height_px), 0, 0, cv::INTER_AREA);
      }
      loaded[i] = std::make_unique<SilhouetteView>(working.cameras[cameras[i]], mask, options.contour_samples);
    });
    std::vector<SilhouetteView> views;
    for (auto& view : loaded) views.push_back(std::move(*view));
    for (const std::string& problem : problems) {
      if (!problem.empty()) spdlog::warn("frame {}: {} (view left out)", frame, problem);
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

  nlohmann::json lengths = nlohmann::json::object();
  const BodyShape& measured = tracker.Shape();
  for (int bone = 0; bone < model.NumBones(); ++bone) lengths[model.Tree().Name(bone)] = measured.bone_lengths_m[bone];
  nlohmann::json cameras_used = nlohmann::json::array();
  for (int c : cameras) cameras_used.push_back(full.cameras[c].name);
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
      {"failed_frames", failed}};
  if (physics != nullptr) {
    summary["physics"] = {{"enabled", true},
                          {"contacts_lag_frames", 1},
                          {"total_mass_kg", tracker.Physics() != nullptr ? tracker.Physics()->Body().total_mass_kg : 0.0}};
  }
  WriteFileAtomically(out / "summary.json", summary.dump(1) + "\n");
  return stats;
}

}  // namespace mocap
