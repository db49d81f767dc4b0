#include "tracking/track_writer.h"

#include <algorithm>
#include <chrono>
#include <numeric>

#include <opencv2/imgproc.hpp>

#include "capture/image_util.h"
#include "capture/sequence.h"
#include "core/file_util.h"
#include "core/progress.h"
#include "model/pose_io.h"
#include "tracking/inertia.h"

namespace mocap {

namespace fs = std::filesystem;

namespace {

// A frame's dynamics for the output: joint torques by bone (N m, the bone's axes; one value
// for a hinge), contact forces by candidate (N, world), what the root still needs.
nlohmann::json DynamicsJson(const BodyModel& model, const Rig& rig, const std::vector<ContactCandidate>& candidates,
                            int lag_frames, const ContactFrame& contacts, const Eigen::VectorXd& joint_torques) {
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
    forces[candidates[i].name] = {force.x(), force.y(), force.z()};
  }
  return {{"lag_frames", lag_frames},
          {"flight", contacts.flight},
          {"joint_torques_nm", torques},
          {"contact_forces_n", forces},
          {"unexplained_root_share", contacts.unexplained_share}};
}

double Median(std::vector<double> values) {
  if (values.empty()) return -1;
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

}  // namespace

void InputProblems::Add(const std::string& camera, const std::string& kind, const std::string& example, int frame) {
  Entry& entry = entries_[{camera, kind}];
  if (entry.example.empty()) entry.example = example;
  entry.frames.push_back(frame);
}

nlohmann::json InputProblems::Json() const {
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

TrackWriter::TrackWriter(const BodyModel& model, const Rig& rig, TrackWriterSetup setup)
    : model_(model),
      rig_(rig),
      setup_(std::move(setup)),
      refine_(setup_.physics != nullptr && setup_.physics->refine.window_frames > 0) {}

void TrackWriter::Write(const TrackedFrame& tracked, Tracker& tracker, std::shared_ptr<const SilhouetteView> holdout) {
  if (!refine_) {
    WriteNow(tracked, tracker, holdout.get());
    return;
  }
  const auto start = std::chrono::steady_clock::now();
  if (tracked.status != "ok" || tracked.parameters.size() == 0) {
    if (refiner_) WriteRefined(refiner_->Flush(), tracker);
    WriteNow(tracked, tracker, holdout.get());
    return;
  }
  if (!refiner_) {
    // The body is final once the tracker gives out frames.
    const PhysicsOptions& physics = *setup_.physics;
    body_ = std::make_unique<ArticulatedBody>(
        MakeArticulatedBody(model_, rig_, tracker.Shape(), ComputeBodyInertia(model_, tracker.Shape(), physics.inertia)));
    candidates_ = ContactCandidates(model_, tracker.Shape(), physics.contacts.hands);
    refiner_ = std::make_unique<PhysicsRefiner>(*body_, candidates_, physics, setup_.world_up, setup_.fps);
  }
  Held& held = held_[tracked.frame];
  held.tracked = tracked;
  held.holdout = std::move(holdout);
  const std::vector<RefinedFrame> refined = refiner_->Push(tracked.frame, tracked.parameters);
  refine_ms_ += MillisecondsSince(start);
  WriteRefined(refined, tracker);
}

void TrackWriter::WriteRefined(const std::vector<RefinedFrame>& refined, Tracker& tracker) {
  for (const RefinedFrame& frame : refined) {
    const auto found = held_.find(frame.frame);
    if (found == held_.end()) continue;
    Held held = std::move(found->second);
    held_.erase(found);
    held.tracked.parameters = frame.parameters;
    held.tracked.pose = rig_.ToPose(frame.parameters);
    held.tracked.contacts.clear();
    held.tracked.physics = frame.contacts;
    held.tracked.joint_torques.resize(0);
    if (frame.contacts) held.tracked.contacts = frame.contacts->parts;
    WriteNow(held.tracked, tracker, held.holdout.get());
  }
}

void TrackWriter::WriteNow(const TrackedFrame& tracked, Tracker& tracker, const SilhouetteView* holdout) {
  const auto stage = std::chrono::steady_clock::now();
  const int frame = tracked.frame;
  const double fps = setup_.fps;
  nlohmann::json json;
  if (tracked.parameters.size() > 0) {
    json = FramePoseJson(model_, FramePose{frame, frame / fps, tracker.Shape(), tracked.pose});
  } else {
    json = {{"frame", frame}, {"time_s", frame / fps}, {"units", "m"}};
  }
  nlohmann::json used = nlohmann::json::array();
  for (int v : tracked.used_views) used.push_back(setup_.camera_names[v]);
  json["fit"] = {{"status", tracked.status},        {"cost", tracked.cost},
                 {"iterations", tracked.iterations}, {"views", tracked.views},
                 {"cameras", used},                  {"initialised", tracked.initialised},
                 {"silhouette_iou", tracked.silhouette_iou}, {"solve_ms", tracked.solve_ms}};
  if (holdout != nullptr && tracked.status == "ok" && !holdout->Empty()) {
    const double iou = tracker.SilhouetteIoU(tracked.parameters, {holdout})[0];
    json["fit"]["holdout"] = {{"camera", setup_.holdout_camera}, {"silhouette_iou", iou}};
    holdout_iou_.push_back(iou);
    double mean = 0;
    for (double value : tracked.silhouette_iou) mean += value / static_cast<double>(tracked.silhouette_iou.size());
    holdout_fitted_iou_.push_back(mean);
  }
  if (!tracked.contacts.empty()) json["contacts"] = tracked.contacts;
  const PhysicsOptions* physics = setup_.physics;
  if (physics != nullptr && physics->write_dynamics && tracked.physics) {
    const std::vector<ContactCandidate>& candidates =
        refine_ ? candidates_ : (tracker.Physics() != nullptr ? tracker.Physics()->Candidates() : candidates_);
    json["dynamics"] = DynamicsJson(model_, rig_, candidates, refine_ ? refiner_->LagFrames() : 1, *tracked.physics,
                                    tracked.joint_torques);
  }
  if (refine_ && tracked.status == "ok" && tracked.parameters.size() > 0) json["refined"] = true;
  WriteFileAtomically(setup_.out / "poses" / FrameFileName(frame, "json"), json.dump(1) + "\n");
  if (!setup_.overlay_folder.empty()) {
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
      labels.push_back(setup_.camera_names[i]);
    }
    WritePng(TileImages(tiles, static_cast<int>(tiles.size()), labels), setup_.overlay_folder / FrameFileName(frame, "png"));
  }
  stats_.write_ms += MillisecondsSince(stage);
  stats_.solve_ms += tracked.solve_ms;
  if (!tracked.windowed && tracked.status == "ok") single_solve_ms_.push_back(tracked.solve_ms);
  stats_.iou_ms += tracked.iou_ms;
  ++stats_.frames;
  if (tracked.status == "ok") {
    ++stats_.tracked;
  } else {
    failed_.push_back({{"frame", frame}, {"status", tracked.status}});
    (tracked.status == "lost" ? stats_.lost : stats_.without_silhouette)++;
  }
}

SequenceTrackStats TrackWriter::Finish(Tracker& tracker, const TrackerOptions& options, double seconds,
                                       const nlohmann::json& extra) {
  if (refiner_) WriteRefined(refiner_->Flush(), tracker);
  SequenceTrackStats stats = stats_;
  stats.seconds = seconds;
  const double per_frame = 1.0 / std::max(1, stats.frames);
  stats.read_ms *= per_frame;
  stats.solve_ms *= per_frame;
  stats.iou_ms *= per_frame;
  stats.write_ms *= per_frame;
  stats.single_frames = static_cast<int>(single_solve_ms_.size());
  if (!single_solve_ms_.empty()) {
    stats.single_solve_ms_median = Median(single_solve_ms_);
    stats.single_solve_ms_mean =
        std::accumulate(single_solve_ms_.begin(), single_solve_ms_.end(), 0.0) / static_cast<double>(single_solve_ms_.size());
  }
  for (const Tracker::LeftOutView& view : tracker.LeftOutViews()) {
    problems_.AddWhole({{"camera", setup_.camera_names[view.view]},
                        {"problem", "its silhouettes disagree with the other cameras': the calibration is likely wrong "
                                    "(camera moved or rotated); left out from the frame it was found on"},
                        {"from_frame", view.frame},
                        {"held_out_iou", view.held_out_iou},
                        {"others_iou", view.others_iou}});
  }
  const nlohmann::json input_problems = problems_.Json();
  stats.input_problems = static_cast<int>(input_problems.size());

  nlohmann::json lengths = nlohmann::json::object();
  const BodyShape& measured = tracker.Shape();
  for (int bone = 0; bone < model_.NumBones(); ++bone) lengths[model_.Tree().Name(bone)] = measured.bone_lengths_m[bone];
  nlohmann::json cameras_used = nlohmann::json::array();
  for (size_t v = 0; v < setup_.camera_names.size(); ++v) {
    const bool left_out = std::any_of(tracker.LeftOutViews().begin(), tracker.LeftOutViews().end(),
                                      [v](const Tracker::LeftOutView& view) { return view.view == static_cast<int>(v); });
    if (!left_out) cameras_used.push_back(setup_.camera_names[v]);
  }
  nlohmann::json windows = nlohmann::json::array();
  for (const Tracker::WindowDecision& decision : tracker.WindowDecisions()) {
    nlohmann::json hypotheses = nlohmann::json::array();
    for (const Tracker::WindowHypothesis& hypothesis : decision.hypotheses) {
      hypotheses.push_back({{"facing", {hypothesis.facing.x(), hypothesis.facing.y(), hypothesis.facing.z()}},
                            {"cost", hypothesis.cost},
                            {"chosen", hypothesis.chosen}});
    }
    windows.push_back({{"first_frame", decision.first_frame}, {"frames", decision.frames}, {"hypotheses", hypotheses}});
  }
  nlohmann::json summary = {
      {"model", model_.Name()},
      {"fps", setup_.fps},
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
                             std::to_string(options.window_frames) + " tracked, after a uniform scale on the first" +
                             (options.body_proportion_prior_weight > 0 && model_.LengthComponents().cols() > 0
                                  ? ", the lengths held near that start along the model's " +
                                        std::to_string(model_.LengthComponents().cols()) +
                                        " length components (proportion prior)"
                                  : ", each length held near that start")
                       : "uniform scale of the model's mean bone lengths, measured on the first frame found"}}},
      {"timings_ms_per_frame", {{"read", stats.read_ms}, {"solve", stats.solve_ms},
                                {"silhouette_iou", stats.iou_ms}, {"write", stats.write_ms}}},
      {"after_window",
       {{"about", "frames tracked one by one, outside the initial window and any re-initialisation's; the mean gives "
                  "the rate a live run keeps up"},
        {"frames", stats.single_frames},
        {"solve_ms_median", stats.single_solve_ms_median >= 0 ? nlohmann::json(stats.single_solve_ms_median)
                                                              : nlohmann::json(nullptr)},
        {"solve_ms_mean", stats.single_solve_ms_mean >= 0 ? nlohmann::json(stats.single_solve_ms_mean)
                                                          : nlohmann::json(nullptr)}}},
      {"windows", windows},
      {"seconds", stats.seconds},
      {"failed_frames", failed_},
      {"input_problems", input_problems}};
  if (!setup_.holdout_camera.empty()) {
    double mean = 0, fitted_mean = 0;
    for (size_t i = 0; i < holdout_iou_.size(); ++i) {
      mean += holdout_iou_[i] / static_cast<double>(holdout_iou_.size());
      fitted_mean += holdout_fitted_iou_[i] / static_cast<double>(holdout_iou_.size());
    }
    stats.holdout_mean_iou = holdout_iou_.empty() ? -1 : mean;
    stats.holdout_median_iou = Median(holdout_iou_);
    stats.holdout_min_iou = holdout_iou_.empty() ? -1 : *std::min_element(holdout_iou_.begin(), holdout_iou_.end());
    summary["holdout"] = {{"camera", setup_.holdout_camera},
                          {"frames", holdout_iou_.size()},
                          {"mean_iou", stats.holdout_mean_iou},
                          {"median_iou", stats.holdout_median_iou},
                          {"min_iou", stats.holdout_min_iou},
                          {"fitted_cameras_mean_iou", holdout_iou_.empty() ? -1 : fitted_mean},
                          {"about", "the model fitted to the other cameras, compared with this camera's silhouettes"}};
  }
  if (setup_.physics != nullptr) {
    const double mass = body_ ? body_->total_mass_kg : tracker.Physics() != nullptr ? tracker.Physics()->Body().total_mass_kg : 0.0;
    if (refine_) {
      const PhysicsRefineOptions& refine = setup_.physics->refine;
      summary["physics"] = {{"enabled", true},
                            {"mode", "windowed refinement of the tracker's fits (tracking/physics_refiner.h)"},
                            {"lag_frames", PhysicsRefiner::LagFrames(refine)},
                            {"refine_ms_per_frame", refine_ms_ / std::max(1, stats.tracked)},
                            {"silhouette_iou", "of the tracker's fit, before the refinement"},
                            {"total_mass_kg", mass}};
    } else {
      summary["physics"] = {{"enabled", true}, {"mode", "per-frame prior in the tracker (tracking/physics_prior.h)"},
                            {"contacts_lag_frames", 1}, {"total_mass_kg", mass}};
    }
    summary["physics"]["settings"] = PhysicsOptionsJson(*setup_.physics);
  }
  for (const auto& [key, value] : extra.items()) summary[key] = value;
  WriteFileAtomically(setup_.out / "summary.json", summary.dump(1) + "\n");
  return stats;
}

}  // namespace mocap
