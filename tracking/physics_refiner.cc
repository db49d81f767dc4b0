#include "tracking/physics_refiner.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <utility>

#include <ceres/ceres.h>

#include "tracking/physics_prior.h"
#include "tracking/prior_residual.h"

namespace mocap {

namespace {

// A slide of one centimetre is one unit of the no-slip rows (as in the per-frame prior).
constexpr double kSlideUnitM = 0.01;

// (head_b(q) − head_b(fit)) / sigma for every bone head b: the fit's joints, which is what the
// silhouettes pinned down, while rotations that move no joint stay free.
struct JointFitResidual {
  JointFitResidual(const ArticulatedBody* body_in, const Eigen::VectorXd& fit, double sigma_m)
      : body(body_in), inverse_sigma(1 / sigma_m), heads(3, static_cast<Eigen::Index>(body_in->links.size())) {
    std::vector<RigidTransformd> world_from_bone(body->links.size());
    BodyTransforms(*body, fit.data(), world_from_bone.data());
    for (size_t b = 0; b < world_from_bone.size(); ++b) heads.col(static_cast<Eigen::Index>(b)) = world_from_bone[b].translation;
  }
  template <typename T>
  bool operator()(T const* const* parameters, T* residuals) const {
    std::vector<RigidTransform<T>> world_from_bone(body->links.size());
    BodyTransforms(*body, parameters[0], world_from_bone.data());
    for (size_t b = 0; b < world_from_bone.size(); ++b) {
      for (int k = 0; k < 3; ++k) {
        residuals[3 * b + k] = T(inverse_sigma) * (world_from_bone[b].translation[k] - T(heads(k, static_cast<Eigen::Index>(b))));
      }
    }
    return true;
  }
  static ceres::CostFunction* Create(const ArticulatedBody* body, const Eigen::VectorXd& fit, double sigma_m) {
    auto* cost = new ceres::DynamicAutoDiffCostFunction<JointFitResidual, 64>(new JointFitResidual(body, fit, sigma_m));
    cost->AddParameterBlock(body->num_coordinates);
    cost->SetNumResiduals(3 * static_cast<int>(body->links.size()));
    return cost;
  }
  const ArticulatedBody* body;
  double inverse_sigma;
  Eigen::Matrix3Xd heads;
};

// Each joint's own torque scale at coordinates q: the weight of everything it carries times the
// distance from the joint to that load's centre of mass (at least 5 cm), so a wrist's torque is
// measured against the hand's weight, not the body's.
Eigen::VectorXd JointTorqueUnits(const ArticulatedBody& body, const Eigen::VectorXd& q) {
  const int bones = static_cast<int>(body.links.size());
  std::vector<RigidTransformd> world_from_bone(bones);
  BodyTransforms(body, q.data(), world_from_bone.data());
  std::vector<double> mass(bones, 0.0);
  std::vector<Eigen::Vector3d> moment(bones, Eigen::Vector3d::Zero());  // Σ m·c, world
  for (auto it = body.order.rbegin(); it != body.order.rend(); ++it) {
    const int bone = *it;
    const ArticulatedBody::Link& link = body.links[bone];
    mass[bone] += link.inertia.mass_kg;
    moment[bone] += link.inertia.mass_kg * (world_from_bone[bone] * link.inertia.centre_of_mass_m);
    if (link.parent >= 0) {
      mass[link.parent] += mass[bone];
      moment[link.parent] += moment[bone];
    }
  }
  Eigen::VectorXd units = Eigen::VectorXd::Constant(body.num_coordinates - 6, body.total_mass_kg * 9.81);
  for (int bone = 0; bone < bones; ++bone) {
    const ArticulatedBody::Link& link = body.links[bone];
    if (link.offset < 6 || mass[bone] <= 0) continue;
    const int dof = link.joint == JointType::kBall ? 3 : 1;
    const Eigen::Vector3d centre = moment[bone] / mass[bone];
    const double reach = std::max(0.05, (centre - world_from_bone[bone].translation).norm());
    for (int k = 0; k < dof; ++k) units[link.offset - 6 + k] = mass[bone] * 9.81 * reach;
  }
  return units;
}

}  // namespace

PhysicsRefiner::PhysicsRefiner(const ArticulatedBody& body, std::vector<ContactCandidate> candidates,
                               const PhysicsOptions& options, const Eigen::Vector3d& world_up, double fps)
    : body_(body),
      options_(options),
      world_up_(world_up.normalized()),
      fps_(fps),
      estimator_(body, candidates, options.contacts, world_up_, fps),
      final_estimator_(body, std::move(candidates), options.contacts, world_up_, fps) {
  if (!options_.Check() || options_.refine.window_frames < 3 || !(fps > 0)) {
    throw std::invalid_argument("PhysicsRefiner: invalid options (a window of at least 3 frames) or fps");
  }
}

std::vector<bool> PhysicsRefiner::ActiveAt(size_t index) const {
  for (size_t k = index + 1; k-- > 0;) {
    if (!frames_[k].active.empty()) return frames_[k].active;
  }
  return std::vector<bool>(estimator_.Candidates().size(), false);
}

void PhysicsRefiner::Finalise(size_t index, bool run_ends, std::vector<RefinedFrame>* out) {
  const Slot& slot = frames_[index];
  RefinedFrame refined{slot.frame, slot.estimate, std::nullopt};
  const int reach = options_.contacts.difference_frames;
  // The final frames before this one, this one, then the later estimates (up to 2·reach: what
  // the first full span of a run needs).
  std::vector<Eigen::VectorXd> around(finals_.begin(), finals_.end());
  const int centre = static_cast<int>(around.size());
  around.push_back(slot.estimate);
  for (size_t k = index + 1; k < frames_.size() && k <= index + 2 * static_cast<size_t>(reach); ++k) {
    around.push_back(frames_[k].estimate);
  }
  const int later = static_cast<int>(around.size()) - centre - 1;
  const int full_span = 2 * reach + 1;
  if (centre >= reach && later >= reach) {
    // Differenced over the full span.
    around.resize(static_cast<size_t>(centre + reach + 1));
    refined.contacts = final_estimator_.UpdateWithin(around, centre);
    last_full_span_contacts_ = refined.contacts;
  } else if (centre < reach && static_cast<int>(around.size()) >= full_span) {
    // Near a run's start: the first frame whose span fits, estimated ahead on a copy, on the
    // later frames as they stand now (the estimator itself meets that frame in order).
    ContactEstimator ahead = final_estimator_;
    refined.contacts = ahead.UpdateWithin(std::vector<Eigen::VectorXd>(around.begin(), around.begin() + full_span), reach);
  } else if (run_ends && later < reach && last_full_span_contacts_) {
    // Near a run's end: the last frame whose span fit.
    refined.contacts = last_full_span_contacts_;
  } else if (centre > 0 && later > 0) {
    // A run too short for a full span: over as many frames as there are.
    refined.contacts = final_estimator_.UpdateWithin(around, centre);
  }
  out->push_back(std::move(refined));
  finals_.push_back(slot.estimate);
  if (finals_.size() > static_cast<size_t>(reach)) finals_.pop_front();
}

std::vector<RefinedFrame> PhysicsRefiner::Flush() {
  std::vector<RefinedFrame> out;
  for (size_t k = static_cast<size_t>(num_fixed_); k < frames_.size(); ++k) Finalise(k, true, &out);
  frames_.clear();
  last_full_span_contacts_.reset();
  num_fixed_ = 0;
  recent_fits_.clear();
  finals_.clear();
  estimator_.Reset();
  final_estimator_.Reset();
  return out;
}

void PhysicsRefiner::DecideContacts(int newest) {
  const int reach = options_.contacts.difference_frames;
  const std::vector<Eigen::VectorXd> fits(recent_fits_.begin(), recent_fits_.end());
  const int first = newest - static_cast<int>(fits.size()) + 1;
  // In order, for the hysteresis; each frame over as many frames either side as it will ever
  // have (fewer only at the start of a run).
  for (; next_undecided_ < newest && newest - next_undecided_ >= std::min(reach, next_undecided_ - run_start_);
       ++next_undecided_) {
    const std::vector<bool> active = estimator_.UpdateWithin(fits, next_undecided_ - first).active;
    const int index = next_undecided_ - frames_.front().frame;
    if (index >= 0 && index < static_cast<int>(frames_.size())) frames_[static_cast<size_t>(index)].active = active;
  }
}

std::vector<RefinedFrame> PhysicsRefiner::Push(int frame, const Eigen::VectorXd& fit) {
  if (fit.size() != body_.num_coordinates) throw std::invalid_argument("PhysicsRefiner::Push: wrong number of coordinates");
  std::vector<RefinedFrame> out;
  if (!frames_.empty() && frame != frames_.back().frame + 1) out = Flush();
  if (frames_.empty()) run_start_ = frame, next_undecided_ = frame + 1;  // the first frame has no frame before it
  recent_fits_.push_back(fit);
  if (recent_fits_.size() > static_cast<size_t>(2 * options_.contacts.difference_frames + 1)) recent_fits_.pop_front();
  frames_.push_back(Slot{frame, fit, fit, {}, {}});
  DecideContacts(frame);
  Solve();
  const int window = static_cast<int>(frames_.size()) - num_fixed_;
  if (window >= options_.refine.window_frames) {
    Finalise(static_cast<size_t>(num_fixed_), false, &out);
    ++num_fixed_;
    while (num_fixed_ > 2) {
      frames_.pop_front();
      --num_fixed_;
    }
  }
  return out;
}

void PhysicsRefiner::Solve() {
  const int count = static_cast<int>(frames_.size());
  if (count < 3) return;
  const int n = body_.num_coordinates;
  const PhysicsRefineOptions& refine = options_.refine;
  const PhysicsPriorOptions& weights = options_.prior;
  ceres::Problem::Options problem_options;
  ceres::Problem problem(problem_options);
  Eigen::VectorXd inverse_sigma = Eigen::VectorXd::Constant(n, 1 / refine.rotation_sigma_rad);
  inverse_sigma.head<3>().setConstant(1 / refine.translation_sigma_m);
  for (int k = 0; k < count; ++k) {
    Slot& slot = frames_[k];
    if (k < num_fixed_) {
      problem.AddParameterBlock(slot.estimate.data(), n);
      problem.SetParameterBlockConstant(slot.estimate.data());
    } else {
      problem.AddResidualBlock(new PriorResidual(slot.fit, inverse_sigma), nullptr, slot.estimate.data());  // (q − fit) / sigma
      if (refine.joint_sigma_m > 0) {
        problem.AddResidualBlock(JointFitResidual::Create(&body_, slot.fit, refine.joint_sigma_m), nullptr, slot.estimate.data());
      }
    }
  }
  const double scale = refine.physics_scale;
  const std::vector<ContactCandidate>& candidates = estimator_.Candidates();
  // Every frame with a frame either side: its dynamics residual's data and blocks, and its
  // joint torques at the current estimates (for the smoothness rows of its neighbours).
  struct Dynamics {
    int k = 0;
    DynamicsResidualData data;
    std::vector<double*> blocks;
    Eigen::VectorXd joint_torques;
  };
  std::vector<Dynamics> dynamics;
  for (int k = 1; k + 1 < count; ++k) {
    if (k + 1 < num_fixed_) continue;  // all three frames constant
    Slot& slot = frames_[k];
    const std::vector<bool> active = ActiveAt(static_cast<size_t>(k));
    const std::vector<Eigen::Vector3d> points = estimator_.CandidatePositions(slot.estimate);
    Dynamics frame;
    frame.k = k;
    DynamicsResidualData& data = frame.data;
    data.body = &body_;
    data.world_up = world_up_;
    data.frame_time_s = 1 / fps_;
    for (size_t i = 0; i < active.size(); ++i) {
      if (active[i]) data.contacts.push_back({candidates[i].bone, candidates[i].point_in_bone, points[i]});
    }
    data.friction_coefficient = options_.contacts.friction_coefficient;
    if (options_.refine.joint_torque_units) data.torque_units = JointTorqueUnits(body_, slot.estimate);
    data.root_scale = std::sqrt(weights.root_weight * scale);
    data.torque_scale = std::sqrt(weights.torque_weight * scale);
    data.smoothness_scale = std::sqrt(refine.torque_smoothness_weight * scale);
    const size_t num_forces = 4 * data.contacts.size();
    frame.blocks = {frames_[k - 1].estimate.data(), slot.estimate.data(), frames_[k + 1].estimate.data()};
    if (num_forces > 0) {
      if (slot.forces.size() != num_forces) {
        slot.forces.assign(num_forces, body_.total_mass_kg * 9.81 / static_cast<double>(num_forces));
      }
      frame.blocks.push_back(slot.forces.data());
    }
    if (refine.torque_smoothness_weight > 0) {
      Eigen::VectorXd tau(n);
      DynamicsResidual(data).GeneralisedForces(frame.blocks.data(), tau.data());
      frame.joint_torques = tau.tail(n - 6);
    }
    dynamics.push_back(std::move(frame));
  }
  for (size_t d = 0; d < dynamics.size(); ++d) {
    Dynamics& frame = dynamics[d];
    // Smoothness: towards the mean of the neighbours' torques (held for this solve; each frame
    // is solved in several windows, so they follow).
    std::vector<const Eigen::VectorXd*> neighbours;
    if (d > 0 && dynamics[d - 1].k == frame.k - 1) neighbours.push_back(&dynamics[d - 1].joint_torques);
    if (d + 1 < dynamics.size() && dynamics[d + 1].k == frame.k + 1) neighbours.push_back(&dynamics[d + 1].joint_torques);
    if (refine.torque_smoothness_weight > 0 && !neighbours.empty()) {
      frame.data.previous_joint_torques = Eigen::VectorXd::Zero(n - 6);
      for (const Eigen::VectorXd* torques : neighbours) frame.data.previous_joint_torques += *torques / static_cast<double>(neighbours.size());
    }
    const size_t num_forces = 4 * frame.data.contacts.size();
    double* forces = num_forces > 0 ? frame.blocks.back() : nullptr;
    // One robust loss per row group inside the residual, or one on the frame's rows together.
    frame.data.group_loss_scale = refine.dynamics_group_loss_scale;
    const bool block_loss = refine.dynamics_group_loss_scale == 0 && weights.dynamics_loss_scale > 0;
    ceres::LossFunction* loss = block_loss ? new ceres::CauchyLoss(weights.dynamics_loss_scale) : nullptr;
    problem.AddResidualBlock(DynamicsResidual::Create(std::move(frame.data)), loss, frame.blocks);
    for (size_t i = 0; i < num_forces; ++i) problem.SetParameterLowerBound(forces, static_cast<int>(i), 0.0);
  }
  if (weights.no_slip_weight > 0) {
    for (int k = 0; k + 1 < count; ++k) {
      if (k + 1 < num_fixed_) continue;
      const std::vector<bool> now = ActiveAt(static_cast<size_t>(k)), next = ActiveAt(static_cast<size_t>(k + 1));
      std::vector<ActiveContact> held;
      for (size_t i = 0; i < now.size(); ++i) {
        if (now[i] && next[i]) held.push_back({candidates[i].bone, candidates[i].point_in_bone, Eigen::Vector3d::Zero()});
      }
      if (held.empty()) continue;
      problem.AddResidualBlock(
          NoSlipResidual::Create(&body_, std::move(held), std::sqrt(weights.no_slip_weight * scale) / kSlideUnitM), nullptr,
          frames_[k].estimate.data(), frames_[k + 1].estimate.data());
    }
  }
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.max_num_iterations = refine.max_iterations;
  solver.num_threads = 1;
  solver.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
}

}  // namespace mocap
