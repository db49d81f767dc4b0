#include "tracking/tracker.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "capture/camera_rig.h"
#include "capture/mask_noise.h"
#include "capture/mesh_render.h"
#include "core/log.h"
#include "core/parallel.h"
#include "core/progress.h"
#include "core/rotation.h"
#include "model/body_state.h"
#include "model/mesh_io.h"
#include "model/pose_io.h"
#include "model/skinning.h"
#include "tracking/body_fitter.h"

namespace mocap {

namespace {

// The direction the body faces in the world, in the plane across `up`.
Eigen::Vector3d Facing(const BodyModel& model, const Eigen::VectorXd& parameters, const Eigen::Vector3d& up) {
  const Eigen::Vector3d root_rotation = parameters.segment<3>(3);
  const Eigen::Vector3d forward = AxisAngleToQuaternion(root_rotation) * model.Data().forward_in_model;
  const Eigen::Vector3d across = forward - forward.dot(up) * up;
  return across.norm() > 1e-9 ? Eigen::Vector3d(across.normalized()) : Eigen::Vector3d::Zero();
}

bool Cheaper(const PoseFitResult& a, const PoseFitResult& b) { return a.cost < b.cost; }

// The quarter turn about `up` nearest to the turn from `facing` (Facing of another fit) to the
// way `fit` faces: 0 within 45° of it, 2 about half a turn away, 1 and 3 turned across to
// either side.
int HeadingQuarter(const BodyModel& model, const PoseFitResult& fit, const Eigen::Vector3d& facing, const Eigen::Vector3d& up) {
  const Eigen::Vector3d other = Facing(model, fit.parameters, up);
  const double turn = std::atan2(facing.cross(other).dot(up), facing.dot(other));
  return static_cast<int>(std::lround(turn / (M_PI / 2))) & 3;
}

}  // namespace

Tracker::Tracker(const BodyModel& model, const Rig& rig, const BodyShape& shape, const TrackerOptions& options,
                 const Eigen::Vector3d& world_up)
    : model_(model),
      rig_(rig),
      shape_(shape),
      options_(options),
      point_vertices_(SpreadVertices(model, options.model_points, options.model_points_per_bone)),
      world_up_(world_up.normalized()),
      mean_shape_(shape),
      fitter_(std::make_unique<PoseFitter>(model, rig, shape, options, point_vertices_)) {}

std::vector<const SilhouetteView*> Tracker::Usable(const std::vector<SilhouetteView>& views, std::vector<int>* indices) const {
  std::vector<const SilhouetteView*> usable;
  for (size_t v = 0; v < views.size(); ++v) {
    const bool left_out = std::any_of(left_out_.begin(), left_out_.end(),
                                      [v](const LeftOutView& view) { return view.view == static_cast<int>(v); });
    if (views[v].Empty() || left_out) continue;
    usable.push_back(&views[v]);
    if (indices != nullptr) indices->push_back(static_cast<int>(v));
  }
  return usable;
}

std::optional<Tracker::LeftOutView> Tracker::DisagreeingView(int frame, const std::vector<SilhouetteView>& views,
                                                            const Eigen::VectorXd& parameters, int* iterations) {
  std::vector<int> indices;
  const std::vector<const SilhouetteView*> usable = Usable(views, &indices);
  std::vector<LeftOutView> disagreeing;
  if (usable.size() < 3 || options_.camera_check_ratio <= 0) return std::nullopt;
  // Each view held out in turn: the fits without it are independent (on all threads); the
  // agreement of each fit with every view is rendered after, one fit after another.
  std::vector<std::vector<const SilhouetteView*>> others(usable.size(), usable);
  for (size_t k = 0; k < usable.size(); ++k) others[k].erase(others[k].begin() + static_cast<std::ptrdiff_t>(k));
  std::vector<PoseFitResult> fits(usable.size());
  ParallelFor(static_cast<int>(usable.size()), options_.threads,
              [&](int k) { fits[k] = fitter_->Fit(others[k], parameters, parameters, 0.0, options_.max_iterations); });
  for (size_t k = 0; k < usable.size(); ++k) {
    *iterations += fits[k].iterations;
    const std::vector<double> iou = SilhouetteIoU(fits[k].parameters, usable);
    const double held_out = iou[k];
    double others_iou = 0;
    for (size_t v = 0; v < usable.size(); ++v) {
      if (v != k) others_iou += iou[v] / static_cast<double>(others[k].size());
    }
    spdlog::debug("frame {}: view {} held out: IoU {:.3f}, the others {:.3f}", frame, indices[k], held_out, others_iou);
    if (held_out < options_.camera_check_ratio * others_iou) disagreeing.push_back(LeftOutView{indices[k], held_out, others_iou, frame});
  }
  if (2 * disagreeing.size() >= usable.size()) {
    spdlog::warn("frame {}: {} of {} views disagree with the others; none is left out", frame, disagreeing.size(), usable.size());
    return std::nullopt;
  }
  if (disagreeing.empty()) return std::nullopt;
  // One bad camera pulls the fit the others are measured with, so only the worst is named;
  // the check runs again without it.
  return *std::min_element(disagreeing.begin(), disagreeing.end(), [](const LeftOutView& a, const LeftOutView& b) {
    return a.held_out_iou / a.others_iou < b.held_out_iou / b.others_iou;
  });
}

std::vector<double> Tracker::SilhouetteIoU(const Eigen::VectorXd& parameters, const std::vector<const SilhouetteView*>& views,
                                           std::vector<cv::Mat>* model_masks) const {
  BodyState<double> state(model_);
  SetShape(model_, shape_, &state);
  SetPose(model_, rig_.ToPose(parameters), &state);
  const Mesh mesh{state.Positions(), model_.Data().faces};
  std::vector<double> iou(views.size());
  std::vector<cv::Mat> masks(views.size());
  ParallelFor(static_cast<int>(views.size()), options_.threads, [&](int v) {
    RenderMesh(mesh, views[v]->GetCamera(), MeshRenderOptions{}, nullptr, nullptr, &masks[v]);
    iou[v] = MaskIoU(masks[v], views[v]->Mask());
  });
  if (model_masks != nullptr) model_masks->insert(model_masks->end(), masks.begin(), masks.end());
  return iou;
}

std::vector<PoseFitResult> Tracker::Initialise(const std::vector<const SilhouetteView*>& views, int* iterations) const {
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
  const Pose lowered = LowerArms(model_, shape_, rest, world_up_, {"Left", "Right"});
  std::vector<Pose> starts = {rest, lowered};
  if (options_.init_stride_rad > 0) {
    for (const std::string forward : {"Left", "Right"}) starts.push_back(Stride(model_, lowered, forward, options_.init_stride_rad));
  }
  // Every start at every heading, fitted independently (on all threads), in that order.
  const int count = options_.heading_candidates * static_cast<int>(starts.size());
  std::vector<PoseFitResult> fits(count);
  ParallelFor(count, options_.threads, [&](int i) {
    const int h = i / static_cast<int>(starts.size()), s = i % static_cast<int>(starts.size());
    const double heading = 2 * M_PI * h / options_.heading_candidates;
    Pose pose = starts[s];
    pose.root_rotation_rad = QuaternionToAxisAngle(Eigen::Quaterniond(Eigen::AngleAxisd(heading, world_up_)) * upright);
    const Eigen::VectorXd start = rig_.FromPose(pose);
    fits[i] = fitter_->Fit(views, start, start, 0.0, options_.init_iterations);
    const Eigen::Vector3d facing = Facing(model_, fits[i].parameters, world_up_);
    spdlog::debug("start {} at heading {:.0f}°: cost {:.1f}, facing ({:.2f}, {:.2f}, {:.2f})", s, heading * 180 / M_PI,
                  fits[i].cost, facing.x(), facing.y(), facing.z());
  });
  *iterations = 0;
  for (const PoseFitResult& fit : fits) *iterations += fit.iterations;
  std::sort(fits.begin(), fits.end(), Cheaper);
  // The few best refitted with each arm lowered before they are ranked again: from a standing
  // start the right heading is often not the cheapest yet (a walking stride takes longer to
  // reach than legs split sideways with the body turned across the walk).
  const auto refit = [&](PoseFitResult* fit) {
    const int before = fit->iterations;
    TryArmsLowered(views, nullptr, options_.init_iterations, {}, fit);
    return fit->iterations - before;
  };
  const size_t contenders = std::min(fits.size(), static_cast<size_t>(options_.init_contenders));
  std::vector<int> refit_iterations(contenders);
  ParallelFor(static_cast<int>(contenders), options_.threads, [&](int k) { refit_iterations[k] = refit(&fits[k]); });
  for (int count_k : refit_iterations) *iterations += count_k;
  std::vector<PoseFitResult> kept(fits.begin(), fits.begin() + static_cast<std::ptrdiff_t>(contenders));
  std::sort(kept.begin(), kept.end(), Cheaper);
  const Eigen::Vector3d facing = Facing(model_, kept.front().parameters, world_up_);
  for (int quarter = 1; quarter < 4; ++quarter) {
    const auto in_quarter = [&](const PoseFitResult& fit) { return HeadingQuarter(model_, fit, facing, world_up_) == quarter; };
    if (std::any_of(kept.begin(), kept.end(), in_quarter)) continue;
    const auto other = std::find_if(fits.begin() + static_cast<std::ptrdiff_t>(contenders), fits.end(), in_quarter);
    if (other != fits.end()) {
      *iterations += refit(&*other);
      kept.push_back(*other);
    }
  }
  std::sort(kept.begin(), kept.end(), Cheaper);
  return kept;
}

std::vector<PoseFitResult> Tracker::HeadingPerQuarter(std::vector<PoseFitResult> contenders) const {
  std::stable_sort(contenders.begin(), contenders.end(), Cheaper);
  std::vector<PoseFitResult> kept = {contenders.front()};
  const Eigen::Vector3d facing = Facing(model_, kept.front().parameters, world_up_);
  for (int quarter = 1; quarter < 4; ++quarter) {
    const auto other = std::find_if(contenders.begin(), contenders.end(), [&](const PoseFitResult& fit) {
      return HeadingQuarter(model_, fit, facing, world_up_) == quarter;
    });
    if (other != contenders.end()) kept.push_back(*other);
  }
  return kept;
}

bool Tracker::RefitFromStarts(const std::vector<const SilhouetteView*>& views, const std::vector<Eigen::VectorXd>& starts,
                              const Eigen::VectorXd* prior, int max_iterations, const ExtraResiduals& extra, int threads,
                              const std::string& what, PoseFitResult* fit, int* iterations) const {
  bool replaced = false;
  std::vector<PoseFitResult> trials(starts.size());
  ParallelFor(static_cast<int>(starts.size()), threads, [&](int i) {
    trials[i] = fitter_->Fit(views, starts[i], prior != nullptr ? *prior : starts[i], prior != nullptr ? 1.0 : 0.0,
                             max_iterations, extra);
  });
  for (size_t i = 0; i < trials.size(); ++i) {
    *iterations += trials[i].iterations;
    spdlog::debug("{} start {}: cost {:.1f} against {:.1f}", what, i, trials[i].cost, fit->cost);
    if (trials[i].cost < fit->cost) {
      *fit = trials[i];
      replaced = true;
    }
  }
  return replaced;
}

std::vector<std::string> Tracker::TryArmsLowered(const std::vector<const SilhouetteView*>& views, const Eigen::VectorXd* prior,
                                                int max_iterations, const ExtraResiduals& extra, PoseFitResult* fit,
                                                const std::vector<std::string>& sides,
                                                const std::vector<double>& abductions_rad) const {
  std::vector<std::string> moved;
  int iterations = fit->iterations;
  for (const std::string& side : sides) {
    const Pose from = rig_.ToPose(fit->parameters);
    std::vector<Eigen::VectorXd> starts;
    for (double abduction : abductions_rad.empty() ? options_.arm_abductions_rad : abductions_rad) {
      starts.push_back(rig_.FromPose(LowerArms(model_, shape_, from, world_up_, {side}, abduction)));
    }
    // One after another: the callers run their own fits on all threads.
    if (RefitFromStarts(views, starts, prior, max_iterations, extra, 1, side + " arm lowered", fit, &iterations)) {
      moved.push_back(side);
    }
  }
  fit->iterations = iterations;
  return moved;
}

Eigen::VectorXd Tracker::MeasureScale(const std::vector<const SilhouetteView*>& views, const Eigen::VectorXd& parameters,
                                      int* iterations) {
  scaled_ = true;
  if (options_.scale_range <= 0) return parameters;
  const int count = options_.scale_candidates;
  std::vector<double> scales(count), costs(count);
  std::vector<Eigen::VectorXd> fits(count);
  std::vector<int> scale_iterations(count);
  ParallelFor(count, options_.threads, [&](int i) {
    scales[i] = 1.0 - options_.scale_range + 2 * options_.scale_range * i / (count - 1);
    BodyShape shape = mean_shape_;
    shape.bone_lengths_m *= scales[i];
    const PoseFitter fitter(model_, rig_, shape, options_, point_vertices_);
    // The root sits lower or higher with the legs' length.
    const PoseFitResult fit = fitter.Fit(views, parameters, parameters, 0.0, options_.max_iterations);
    costs[i] = fit.cost;
    fits[i] = fit.parameters;
    scale_iterations[i] = fit.iterations;
  });
  for (int count_i : scale_iterations) *iterations += count_i;
  const int best = static_cast<int>(std::min_element(costs.begin(), costs.end()) - costs.begin());
  double scale = scales[best];
  if (best > 0 && best < count - 1) {
    // The vertex of the parabola through the best and its neighbours.
    const double a = costs[best - 1], b = costs[best], c = costs[best + 1];
    const double denominator = a - 2 * b + c;
    if (denominator > 0) scale += 0.5 * (a - c) / denominator * (scales[1] - scales[0]);
  }
  scale_ = scale;
  spdlog::debug("body scale {:.3f} (cost {:.1f} at {:.2f}, {:.1f} at {:.2f})", scale, costs.front(), scales.front(),
                costs.back(), scales.back());
  shape_ = mean_shape_;
  shape_.bone_lengths_m *= scale_;
  fitter_ = std::make_unique<PoseFitter>(model_, rig_, shape_, options_, point_vertices_);
  const PoseFitResult fit = fitter_->Fit(views, fits[best], fits[best], 0.0, options_.max_iterations);
  *iterations += fit.iterations;
  return fit.parameters;
}

Pose LowerArms(const BodyModel& model, const BodyShape& shape, Pose pose, const Eigen::Vector3d& up,
               const std::vector<std::string>& arms, double abduction_rad) {
  const KinematicTree& tree = model.Tree();
  std::vector<RigidTransformd> model_from_bone_rest(model.NumBones()), world_from_bone(model.NumBones());
  RestSkeleton(model, shape.bone_lengths_m.data(), model_from_bone_rest.data());
  for (const std::string& side : arms) {
    const std::optional<int> bone = tree.Find(side + "Arm");
    const std::optional<int> hand = tree.Find(side + "Hand");
    if (!bone || !hand) continue;
    for (int below : tree.Subtree(*bone)) pose.bone_rotations_rad.col(below).setZero();
    ForwardKinematics(model, model_from_bone_rest.data(), pose.root_translation_m.data(), pose.root_rotation_rad.data(),
                      pose.bone_rotations_rad.data(), world_from_bone.data());
    const Eigen::Vector3d shoulder = world_from_bone[*bone].translation;
    const Eigen::Vector3d reach = (world_from_bone[*hand].translation - shoulder).normalized();
    // Outwards: from the body's middle (the root) to the shoulder, across `up`.
    Eigen::Vector3d outwards = shoulder - world_from_bone[tree.Root()].translation;
    outwards -= outwards.dot(up) * up;
    if (outwards.norm() < 1e-9) continue;
    const Eigen::Vector3d target = -std::cos(abduction_rad) * up + std::sin(abduction_rad) * outwards.normalized();
    // The world turn of the arm about the shoulder, in the arm's rest frame.
    const Eigen::Quaterniond world_turn = Eigen::Quaterniond::FromTwoVectors(reach, target);
    const Eigen::Quaterniond& world_from_arm = world_from_bone[*bone].rotation;
    pose.bone_rotations_rad.col(*bone) = QuaternionToAxisAngle(world_from_arm.inverse() * world_turn * world_from_arm);
  }
  return pose;
}

Pose TwistArm(const BodyModel& model, Pose pose, const std::string& side, double twist_rad) {
  const std::optional<int> bone = model.Tree().Find(side + "Arm");
  if (!bone) return pose;
  // The twist comes first, in the bone's own frame, whose y runs along the bone.
  const Eigen::Vector3d current = pose.bone_rotations_rad.col(*bone);
  const Eigen::Quaterniond turned =
      AxisAngleToQuaternion(current) * Eigen::Quaterniond(Eigen::AngleAxisd(twist_rad, Eigen::Vector3d::UnitY()));
  pose.bone_rotations_rad.col(*bone) = QuaternionToAxisAngle(turned);
  return pose;
}

Pose Stride(const BodyModel& model, Pose pose, const std::string& forward, double angle_rad) {
  if (angle_rad == 0) return pose;
  const KinematicTree& tree = model.Tree();
  for (const std::string side : {"Left", "Right"}) {
    const std::optional<int> thigh = tree.Find(side + "UpLeg");
    if (!thigh) continue;
    pose.bone_rotations_rad.col(*thigh) = Eigen::Vector3d(side == forward ? angle_rad : -angle_rad, 0, 0);
  }
  return pose;
}

Eigen::VectorXd PredictPose(const Eigen::VectorXd& previous, const Eigen::VectorXd* before_previous, double damping,
                            int steps, int last_step) {
  if (before_previous == nullptr) return previous;
  return previous + damping * static_cast<double>(steps) / std::max(1, last_step) * (previous - *before_previous);
}

void StopArmMotion(const BodyModel& model, const Rig& rig, const std::vector<std::string>& sides,
                   const Eigen::VectorXd& previous, Eigen::VectorXd* before_previous) {
  for (const std::string& side : sides) {
    const std::optional<int> arm = model.Tree().Find(side + "Arm");
    if (!arm) continue;
    for (int bone : model.Tree().Subtree(*arm)) {
      const int offset = rig.ParameterOffset(bone);
      if (offset < 0) continue;
      const int count = rig.Joint(bone).NumParameters();
      before_previous->segment(offset, count) = previous.segment(offset, count);
    }
  }
}

Eigen::VectorXd Tracker::Predict(const Eigen::VectorXd& previous, const Eigen::VectorXd* before_previous, int steps,
                                 int last_step) const {
  return PredictPose(previous, before_previous, options_.velocity_damping, steps, last_step);
}

TrackedFrame Tracker::Finalise(int frame, const std::vector<SilhouetteView>& views, const Eigen::VectorXd& parameters,
                               double cost, int iterations, double solve_ms, bool initialised) {
  TrackedFrame result;
  result.frame = frame;
  for (const SilhouetteView& view : views) result.view_masks.push_back(view.Mask());
  const std::vector<const SilhouetteView*> usable = Usable(views, &result.used_views);
  result.views = static_cast<int>(usable.size());
  result.parameters = parameters;
  result.pose = rig_.ToPose(parameters);
  result.cost = cost;
  result.iterations = iterations;
  result.solve_ms = solve_ms;
  result.initialised = initialised;
  const auto start = std::chrono::steady_clock::now();
  result.silhouette_iou = SilhouetteIoU(parameters, usable, &result.model_masks);
  result.iou_ms = MillisecondsSince(start);
  double mean_iou = 0;
  for (double iou : result.silhouette_iou) mean_iou += iou / static_cast<double>(result.silhouette_iou.size());
  if (mean_iou < options_.lost_iou) {
    result.status = "lost";
    previous_.reset();
    recent_costs_.clear();
    before_previous_.reset();
    if (physics_) physics_->Reset();
  } else {
    before_previous_ = previous_;
    previous_ = parameters;
    RememberCost(cost);
    before_previous_frame_ = previous_frame_;
    previous_frame_ = frame;
    // The physics prior, for the body as measured (frames are final only once it is); then
    // this frame joins its window.
    if (physics_options_ && !physics_) {
      physics_ = std::make_unique<PhysicsPrior>(model_, rig_, shape_, *physics_options_, world_up_, fps_);
    }
    if (physics_) {
      physics_->Advance(parameters);
      if (physics_->LatestContacts()) {
        result.physics = physics_->LatestContacts();
        result.contacts = result.physics->parts;
        result.joint_torques = physics_->LatestJointTorques();
      }
    }
  }
  return result;
}

void Tracker::RememberCost(double cost) {
  recent_costs_.push_back(cost);
  if (static_cast<int>(recent_costs_.size()) > options_.recheck_frames) recent_costs_.erase(recent_costs_.begin());
}

bool Tracker::CostJumped(const std::vector<double>& recent_costs, double cost) const {
  if (options_.recheck_cost_ratio <= 0 || recent_costs.empty()) return false;
  const int n = std::min(static_cast<int>(recent_costs.size()), options_.recheck_frames);
  std::vector<double> last(recent_costs.end() - n, recent_costs.end());
  std::nth_element(last.begin(), last.begin() + n / 2, last.end());
  return cost > options_.recheck_cost_ratio * last[n / 2];
}

std::vector<std::string> Tracker::RecheckArms(const std::vector<const SilhouetteView*>& views,
                                             const Eigen::VectorXd& prediction, const ExtraResiduals& extra,
                                             PoseFitResult* fit) const {
  std::vector<std::string> moved;
  const double before = fit->cost;
  int iterations = fit->iterations;
  for (const std::string side : {"Left", "Right"}) {
    const Pose from = rig_.ToPose(fit->parameters);
    std::vector<Eigen::VectorXd> starts;
    for (double abduction : options_.arm_abductions_rad) {
      starts.push_back(rig_.FromPose(LowerArms(model_, shape_, from, world_up_, {side}, abduction)));
    }
    for (double twist : {M_PI / 2, -M_PI / 2}) starts.push_back(rig_.FromPose(TwistArm(model_, from, side, twist)));
    // On all threads; one after another with extra residuals (the physics prior's contact
    // forces carry over from one fit to the next).
    if (RefitFromStarts(views, starts, &prediction, options_.max_iterations, extra, extra ? 1 : options_.threads,
                        side + " arm rechecked", fit, &iterations)) {
      moved.push_back(side);
    }
  }
  fit->iterations = iterations;
  spdlog::debug("cost {:.1f} jumped; arms rechecked: {:.1f}", before, fit->cost);
  return moved;
}

void Tracker::EnablePhysics(const PhysicsOptions& options, double fps) {
  if (!options.Check() || !(fps > 0)) throw std::invalid_argument("Tracker::EnablePhysics: invalid options or fps");
  physics_options_ = options;
  fps_ = fps;
  physics_.reset();
}

void Tracker::StartWindow(int frame, std::vector<SilhouetteView> views) {
  const auto start = std::chrono::steady_clock::now();
  const std::vector<const SilhouetteView*> usable = Usable(views);
  int iterations = 0;
  std::vector<PoseFitResult> found = Initialise(usable, &iterations);
  if (!scaled_) {
    found.front().parameters = MeasureScale(usable, found.front().parameters, &iterations);
    if (!cameras_checked_) {
      const std::optional<LeftOutView> disagreeing = DisagreeingView(frame, views, found.front().parameters, &iterations);
      if (disagreeing) {
        spdlog::warn("frame {}: view {} disagrees with the others (held out, IoU {:.2f} against their {:.2f}); "
                     "its calibration is likely wrong (camera moved or rotated): left out",
                     frame, disagreeing->view, disagreeing->held_out_iou, disagreeing->others_iou);
        left_out_.push_back(*disagreeing);
        // Found again without it: the centroid rays and the body's size were pulled by it.
        scaled_ = false;
        scale_ = 1.0;
        shape_ = mean_shape_;
        fitter_ = std::make_unique<PoseFitter>(model_, rig_, shape_, options_, point_vertices_);
        const double check_ms = MillisecondsSince(start);
        StartWindow(frame, std::move(views));
        held_.back().solve_ms += check_ms;
        return;
      }
      cameras_checked_ = true;
    }
    // The contenders refitted with the measured body and ranked again: a body of the wrong
    // size favours the wrong pose.
    ParallelFor(static_cast<int>(found.size()), options_.threads, [&](int k) {
      found[k] = fitter_->Fit(usable, found[k].parameters, found[k].parameters, 0.0, options_.max_iterations);
    });
    for (const PoseFitResult& fit : found) iterations += fit.iterations;
  }
  found = HeadingPerQuarter(std::move(found));
  std::vector<PoseFitResult> refinements(found.size());
  ParallelFor(static_cast<int>(found.size()), options_.threads, [&](int k) {
    refinements[k] = fitter_->Fit(usable, found[k].parameters, found[k].parameters, 0.0, options_.max_iterations);
  });
  hypotheses_.clear();
  for (const PoseFitResult& refined : refinements) {
    Hypothesis hypothesis;
    hypothesis.parameters.push_back(refined.parameters);
    hypothesis.costs.push_back(refined.cost);
    hypothesis.iterations.push_back(iterations + refined.iterations);
    hypothesis.total_cost = refined.cost;
    hypotheses_.push_back(std::move(hypothesis));
  }
  held_.push_back(HeldFrame{frame, std::move(views), MillisecondsSince(start)});
}

void Tracker::ExtendWindow(int frame, std::vector<SilhouetteView> views) {
  const auto start = std::chrono::steady_clock::now();
  const std::vector<const SilhouetteView*> usable = Usable(views);
  // The hypotheses are followed independently (on all threads).
  ParallelFor(static_cast<int>(hypotheses_.size()), options_.threads, [&](int h) {
    Hypothesis& hypothesis = hypotheses_[h];
    const size_t n = hypothesis.parameters.size();
    const Eigen::VectorXd prediction = Predict(hypothesis.parameters[n - 1], n >= 2 ? &hypothesis.parameters[n - 2] : nullptr);
    PoseFitResult fit = fitter_->Fit(usable, prediction, prediction, 1.0, options_.max_iterations);
    if (options_.arm_check_frames > 0 && held_.size() % options_.arm_check_frames == 0) {
      TryArmsLowered(usable, &prediction, options_.max_iterations, {}, &fit);
    }
    if (CostJumped(hypothesis.costs, fit.cost)) RecheckArms(usable, prediction, {}, &fit);
    hypothesis.parameters.push_back(fit.parameters);
    hypothesis.costs.push_back(fit.cost);
    hypothesis.iterations.push_back(fit.iterations);
    hypothesis.total_cost += fit.cost;
  });
  held_.push_back(HeldFrame{frame, std::move(views), MillisecondsSince(start)});
}

std::vector<TrackedFrame> Tracker::DecideWindow() {
  std::vector<TrackedFrame> final_frames;
  if (held_.empty()) return final_frames;
  const auto start = std::chrono::steady_clock::now();
  const auto best = std::min_element(hypotheses_.begin(), hypotheses_.end(),
                                     [](const Hypothesis& a, const Hypothesis& b) { return a.total_cost < b.total_cost; });
  WindowDecision decision;
  decision.first_frame = held_.front().frame;
  decision.frames = static_cast<int>(held_.size());
  for (const Hypothesis& hypothesis : hypotheses_) {
    const Eigen::Vector3d facing = Facing(model_, hypothesis.parameters.front(), world_up_);
    spdlog::debug("window of {} frames: hypothesis facing ({:.2f}, {:.2f}, {:.2f}) costs {:.1f}{}", held_.size(), facing.x(),
                  facing.y(), facing.z(), hypothesis.total_cost, &hypothesis == &*best ? " (chosen)" : "");
    decision.hypotheses.push_back(WindowHypothesis{facing, hypothesis.total_cost, &hypothesis == &*best});
  }
  window_decisions_.push_back(std::move(decision));
  Hypothesis chosen = *best;
  if (!body_fitted_ && options_.body_frames > 0) {
    // Frames spread evenly over the window, the first and the last included.
    const int count = std::min<int>(options_.body_frames, static_cast<int>(held_.size()));
    std::vector<int> picked;
    for (int k = 0; k < count; ++k) {
      picked.push_back(count == 1 ? 0 : static_cast<int>(std::lround(k * (held_.size() - 1.0) / (count - 1))));
    }
    std::vector<BodyFitFrame> frames;
    for (int index : picked) frames.push_back(BodyFitFrame{Usable(held_[index].views), chosen.parameters[index]});
    const BodyFitResult body = FitBody(model_, rig_, shape_, frames, options_);
    shape_ = body.shape;
    fitter_ = std::make_unique<PoseFitter>(model_, rig_, shape_, options_, point_vertices_);
    body_fitted_ = true;
    for (size_t k = 0; k < picked.size(); ++k) chosen.parameters[picked[k]] = body.parameters[k];
    chosen.iterations.back() += body.iterations;
  }
  // Every held frame refitted with the body, pulled towards the chosen hypothesis (the fits
  // independently, on all threads), then finalised in order.
  previous_.reset();
  before_previous_.reset();
  const double decide_ms = MillisecondsSince(start);
  std::vector<PoseFitResult> fits(held_.size());
  std::vector<double> fit_ms(held_.size());
  const auto refits_start = std::chrono::steady_clock::now();
  ParallelFor(static_cast<int>(held_.size()), options_.threads, [&](int k) {
    const auto frame_start = std::chrono::steady_clock::now();
    fits[k] = fitter_->Fit(Usable(held_[k].views), chosen.parameters[k], chosen.parameters[k], 1.0, options_.max_iterations);
    fit_ms[k] = MillisecondsSince(frame_start);
  });
  // Each frame's share of the refits' wall time, in proportion to its fit's own.
  double fits_ms = 0;
  for (double ms : fit_ms) fits_ms += ms;
  const double wall_share = fits_ms > 0 ? MillisecondsSince(refits_start) / fits_ms : 1.0;
  for (size_t k = 0; k < held_.size(); ++k) {
    const PoseFitResult& fit = fits[k];
    const double solve_ms = held_[k].solve_ms + fit_ms[k] * wall_share + (k + 1 == held_.size() ? decide_ms : 0);
    final_frames.push_back(Finalise(held_[k].frame, held_[k].views, fit.parameters, fit.cost,
                                    chosen.iterations[k] + fit.iterations, solve_ms, k == 0));
    final_frames.back().windowed = true;
  }
  held_.clear();
  hypotheses_.clear();
  return final_frames;
}

std::vector<TrackedFrame> Tracker::Track(int frame, std::vector<SilhouetteView> views) {
  const std::vector<const SilhouetteView*> usable = Usable(views);
  std::vector<TrackedFrame> final_frames;
  if (usable.empty()) {
    // Nothing to fit: an open window is decided with what it has, and the motion history ends.
    final_frames = DecideWindow();
    TrackedFrame empty;
    empty.frame = frame;
    empty.status = "no silhouette";
    for (const SilhouetteView& view : views) empty.view_masks.push_back(view.Mask());
    if (previous_) {
      empty.parameters = *previous_;
      empty.pose = rig_.ToPose(*previous_);
    }
    before_previous_.reset();
    if (physics_) physics_->Reset();
    final_frames.push_back(std::move(empty));
    return final_frames;
  }
  if (!held_.empty()) {
    ExtendWindow(frame, std::move(views));
  } else if (!previous_) {
    StartWindow(frame, std::move(views));
  } else {
    const auto start = std::chrono::steady_clock::now();
    // Frames a live camera dropped: the motion is extrapolated over the gap, and the per-frame
    // physics prior, whose differences assume consecutive frames, starts afresh.
    const Eigen::VectorXd prediction = Predict(*previous_, before_previous_ ? &*before_previous_ : nullptr,
                                               frame - previous_frame_, previous_frame_ - before_previous_frame_);
    if (physics_ && frame != previous_frame_ + 1) physics_->Reset();
    ExtraResiduals physics_terms;
    if (physics_) {
      physics_terms = [this](ceres::Problem* problem, double* parameters) { physics_->AddResiduals(problem, parameters); };
    }
    PoseFitResult fit = fitter_->Fit(usable, prediction, prediction, 1.0, options_.max_iterations, physics_terms);
    std::vector<std::string> moved;  // the arms a check moved
    if (options_.arm_check_frames > 0 && ++frames_since_arm_check_ >= options_.arm_check_frames) {
      frames_since_arm_check_ = 0;
      // One arm and one start a check, the left and the right in turn, each through the starts:
      // a check costs a fit, and this keeps the frames' mean cost close to their median.
      const std::vector<double>& abductions = options_.arm_abductions_rad;
      const int check = arm_checks_++;
      moved = TryArmsLowered(usable, &prediction, options_.max_iterations, physics_terms, &fit,
                             {check % 2 == 0 ? "Left" : "Right"}, {abductions[(check / 2) % abductions.size()]});
    }
    bool new_level = false;
    if (CostJumped(recent_costs_, fit.cost)) {
      for (const std::string& side : RecheckArms(usable, prediction, physics_terms, &fit)) moved.push_back(side);
      // Still above the frames before: the silhouettes cost more now, not an arm lost; the next
      // frames are compared with this one (else each would be rechecked until the median caught up).
      new_level = CostJumped(recent_costs_, fit.cost);
    }
    final_frames.push_back(Finalise(frame, views, fit.parameters, fit.cost, fit.iterations, MillisecondsSince(start), false));
    if (new_level && final_frames.back().status != "lost") recent_costs_.assign(1, fit.cost);
    // A check's jump is a correction, not motion.
    if (previous_ && before_previous_) StopArmMotion(model_, rig_, moved, *previous_, &*before_previous_);
    return final_frames;
  }
  if (static_cast<int>(held_.size()) >= options_.window_frames) return DecideWindow();
  return final_frames;
}

std::vector<TrackedFrame> Tracker::Finish() { return DecideWindow(); }

}  // namespace mocap
