#include "tracking/tracker.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "capture/calibration_check.h"
#include "capture/camera_rig.h"
#include "capture/image_util.h"
#include "capture/mask_noise.h"
#include "capture/mesh_render.h"
#include "capture/sequence.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"
#include "core/parallel.h"
#include "core/progress.h"
#include "core/rotation.h"
#include "model/body_state.h"
#include "model/pose_io.h"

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


std::vector<const SilhouetteView*> Usable(const std::vector<SilhouetteView>& views) {
  std::vector<const SilhouetteView*> usable;
  for (const SilhouetteView& view : views) {
    if (!view.Empty()) usable.push_back(&view);
  }
  return usable;
}

}  // namespace

Tracker::Tracker(const BodyModel& model, const Rig& rig, const BodyShape& shape, const TrackerOptions& options,
                 const Eigen::Vector3d& world_up)
    : model_(model),
      rig_(rig),
      shape_(shape),
      options_(options),
      world_up_(world_up.normalized()),
      mean_shape_(shape),
      fitter_(std::make_unique<PoseFitter>(model, rig, shape, options)),
      mesh_{Eigen::Matrix3Xd(), model.Data().faces} {}

std::vector<double> Tracker::SilhouetteIoU(const Eigen::VectorXd& parameters, const std::vector<const SilhouetteView*>& views,
                                           std::vector<cv::Mat>* model_masks) {
  BodyState<double> state(model_);
  SetShape(model_, shape_, &state);
  SetPose(model_, rig_.ToPose(parameters), &state);
  mesh_.vertices = state.Positions();
  std::vector<double> iou;
  for (const SilhouetteView* view : views) {
    cv::Mat image, depth, mask;
    RenderMesh(mesh_, view->GetCamera(), MeshRenderOptions{}, &image, &depth, &mask);
    iou.push_back(MaskIoU(mask, view->Mask()));
    if (model_masks != nullptr) model_masks->push_back(mask);
  }
  return iou;
}

Eigen::VectorXd Tracker::Initialise(const std::vector<const SilhouetteView*>& views, double* cost, int* iterations) const {
  // Where the silhouettes' centroid rays meet.
  std::vector<Eigen::Vector3d> centres, rays;
  for (const SilhouetteView* view : views) {
    const cv::Moments moments = cv::moments(view->Mask(), true);
    const Eigen::Vector2d centroid(moments.m10 / moments.m00, moments.m01 / moments.m00);
    centres.push_back(CameraCenterInWorld(view->GetCamera()));
    rays.push_back(BackProjectRayInWorld(view->GetCamera(), centroid));
  }
  const Eigen::Vector3d centre = ClosestPointToLines(centres, rays);
  // The model is Y-up; turn its up onto the world's, then try headings about it, each with the
  // arms as the model rests and lowered to the sides (people mostly stand with arms down, and
  // arms raised from a T-pose tend to fold into the torso's silhouette).
  const Eigen::Quaterniond upright = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitY(), world_up_);
  Pose rest = Pose::Rest(model_);
  rest.root_translation_m = centre;
  rest.root_rotation_rad = QuaternionToAxisAngle(upright);
  std::vector<Pose> starts = {rest, rest};
  for (const char* arm : {"LeftArm", "RightArm"}) {
    const std::optional<int> bone = model_.Tree().Find(arm);
    const std::optional<int> hand = model_.Tree().Find(std::string(arm).substr(0, std::string(arm).size() - 3) + "Hand");
    if (!bone || !hand) continue;
    // Of the two turns about the bone's forward axis, the one that brings the hand lower.
    double lowest = std::numeric_limits<double>::infinity();
    for (double angle : {-1.2, 1.2}) {
      Pose trial = starts[1];
      trial.bone_rotations_rad.col(*bone) = Eigen::Vector3d(0, 0, angle);
      const double height = JointPositions(model_, shape_, trial).col(*hand).dot(world_up_);
      if (height < lowest) {
        lowest = height;
        starts[1].bone_rotations_rad.col(*bone) = trial.bone_rotations_rad.col(*bone);
      }
    }
  }
  Eigen::VectorXd best;
  *cost = std::numeric_limits<double>::infinity();
  *iterations = 0;
  for (int h = 0; h < options_.heading_candidates; ++h) {
    const double heading = 2 * M_PI * h / options_.heading_candidates;
    for (Pose pose : starts) {
      pose.root_rotation_rad = QuaternionToAxisAngle(Eigen::Quaterniond(Eigen::AngleAxisd(heading, world_up_)) * upright);
      const Eigen::VectorXd start = rig_.FromPose(pose);
      const PoseFitResult fit = fitter_->Fit(views, start, start, 0.0, options_.init_iterations);
      *iterations += fit.iterations;
      if (fit.cost < *cost) {
        *cost = fit.cost;
        best = fit.parameters;
      }
    }
  }
  return best;
}

Eigen::VectorXd Tracker::MeasureScale(const std::vector<const SilhouetteView*>& views, const Eigen::VectorXd& parameters,
                                      int* iterations) {
  measured_ = true;
  if (options_.scale_range <= 0) return parameters;
  const int count = options_.scale_candidates;
  std::vector<double> scales(count), costs(count);
  std::vector<Eigen::VectorXd> fits(count);
  for (int i = 0; i < count; ++i) {
    scales[i] = 1.0 - options_.scale_range + 2 * options_.scale_range * i / (count - 1);
    BodyShape shape = mean_shape_;
    shape.bone_lengths_m *= scales[i];
    const PoseFitter fitter(model_, rig_, shape, options_);
    // The root sits lower or higher with the legs' length.
    Eigen::VectorXd start = parameters;
    const PoseFitResult fit = fitter.Fit(views, start, start, 0.0, options_.max_iterations);
    costs[i] = fit.cost;
    fits[i] = fit.parameters;
    *iterations += fit.iterations;
  }
  const int best = static_cast<int>(std::min_element(costs.begin(), costs.end()) - costs.begin());
  double scale = scales[best];
  if (best > 0 && best < count - 1) {
    // The vertex of the parabola through the best and its neighbours.
    const double a = costs[best - 1], b = costs[best], c = costs[best + 1];
    const double denominator = a - 2 * b + c;
    if (denominator > 0) scale += 0.5 * (a - c) / denominator * (scales[1] - scales[0]);
  }
  scale_ = scale;
  shape_ = mean_shape_;
  shape_.bone_lengths_m *= scale_;
  fitter_ = std::make_unique<PoseFitter>(model_, rig_, shape_, options_);
  const PoseFitResult fit = fitter_->Fit(views, fits[best], fits[best], 0.0, options_.max_iterations);
  *iterations += fit.iterations;
  return fit.parameters;
}

void Tracker::EnablePhysics(const PhysicsOptions& options, double fps) {
  if (!options.Check() || !(fps > 0)) throw std::invalid_argument("Tracker::EnablePhysics: invalid options or fps");
  physics_options_ = options;
  fps_ = fps;
  physics_.reset();
}

TrackedFrame Tracker::Track(int frame, const std::vector<SilhouetteView>& views) {
  TrackedFrame result;
  result.frame = frame;
  const std::vector<const SilhouetteView*> usable = Usable(views);
  result.views = static_cast<int>(usable.size());
  const auto start = std::chrono::steady_clock::now();
  if (usable.empty()) {
    result.status = "no silhouette";
    before_previous_.reset();
    if (physics_) physics_->Reset();
    if (previous_) {
      result.parameters = *previous_;
      result.pose = rig_.ToPose(*previous_);
    }
    return result;
  }
  if (!previous_) {
    double cost = 0;
    int iterations = 0;
    const Eigen::VectorXd found = Initialise(usable, &cost, &iterations);
    PoseFitResult fit = fitter_->Fit(usable, found, found, 0.0, options_.max_iterations);
    result.iterations = iterations + fit.iterations;
    if (!measured_) {
      fit.parameters = MeasureScale(usable, fit.parameters, &result.iterations);
      fit.cost = fitter_->Cost(usable, fit.parameters);
    }
    result.parameters = fit.parameters;
    result.cost = fit.cost;
    result.initialised = true;
  } else {
    Eigen::VectorXd prediction = *previous_;
    if (before_previous_) prediction += options_.velocity_damping * (*previous_ - *before_previous_);
    ExtraResiduals physics_terms;
    if (physics_) physics_terms = [this](ceres::Problem* problem, double* parameters) { physics_->AddResiduals(problem, parameters); };
    const PoseFitResult fit = fitter_->Fit(usable, prediction, prediction, 1.0, options_.max_iterations, physics_terms);
    result.parameters = fit.parameters;
    result.cost = fit.cost;
    result.iterations = fit.iterations;
  }
  result.solve_ms = MillisecondsSince(start);
  result.pose = rig_.ToPose(result.parameters);
  result.silhouette_iou = SilhouetteIoU(result.parameters, usable, &result.model_masks);
  double mean_iou = 0;
  for (double iou : result.silhouette_iou) mean_iou += iou / static_cast<double>(result.silhouette_iou.size());
  if (mean_iou < options_.lost_iou) {
    result.status = "lost";
    previous_.reset();
    before_previous_.reset();
    if (physics_) physics_->Reset();
  } else {
    before_previous_ = previous_;
    previous_ = result.parameters;
    // The physics prior, for the body as measured; then this frame joins its window.
    if (physics_options_ && measured_ && !physics_) {
      physics_ = std::make_unique<PhysicsPrior>(model_, rig_, shape_, *physics_options_, world_up_, fps_);
    }
    if (physics_) {
      physics_->Advance(result.parameters);
      if (physics_->LatestContacts()) {
        result.physics = physics_->LatestContacts();
        result.contacts = result.physics->parts;
        result.joint_torques = physics_->LatestJointTorques();
      }
    }
  }
  return result;
}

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

    stage = std::chrono::steady_clock::now();
    const TrackedFrame tracked = tracker.Track(frame, views);
    stats.solve_ms += tracked.solve_ms;
    stats.iou_ms += MillisecondsSince(stage) - tracked.solve_ms;

    stage = std::chrono::steady_clock::now();
    nlohmann::json json;
    if (tracked.parameters.size() > 0) {
      json = FramePoseJson(model, FramePose{frame, frame / info.fps, tracker.Shape(), tracked.pose});
    } else {
      json = {{"frame", frame}, {"time_s", frame / info.fps}, {"units", "m"}};
    }
    json["fit"] = {{"status", tracked.status},        {"cost", tracked.cost},
                   {"iterations", tracked.iterations}, {"views", tracked.views},
                   {"initialised", tracked.initialised}, {"silhouette_iou", tracked.silhouette_iou}};
    if (!tracked.contacts.empty()) json["contacts"] = tracked.contacts;
    if (physics != nullptr && physics->write_dynamics && tracked.physics && tracker.Physics() != nullptr) {
      json["dynamics"] = DynamicsJson(model, rig, *tracker.Physics(), *tracked.physics, tracked.joint_torques);
    }
    WriteFileAtomically(out / "poses" / FrameFileName(frame, "json"), json.dump(1) + "\n");
    if (!overlay_folder.empty()) {
      std::vector<cv::Mat> tiles;
      std::vector<std::string> labels;
      size_t used = 0;
      for (size_t i = 0; i < views.size(); ++i) {
        cv::Mat tile;
        cv::cvtColor(views[i].Mask() / 2 + 40, tile, cv::COLOR_GRAY2BGR);
        if (!views[i].Empty() && used < tracked.model_masks.size()) {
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
    ++stats.frames;
    if (tracked.status == "ok") {
      ++stats.tracked;
    } else {
      failed.push_back({{"frame", frame}, {"status", tracked.status}});
      (tracked.status == "lost" ? stats.lost : stats.without_silhouette)++;
    }
    progress.Advance(1);
  }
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
        {"method", "uniform scale of the model's mean bone lengths, measured on the first frame found; shape "
                   "(beta) and per-bone lengths are not estimated yet"}}},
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
