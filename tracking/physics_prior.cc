#include "tracking/physics_prior.h"

#include <cmath>
#include <stdexcept>
#include <utility>

namespace mocap {

namespace {

// Derivatives in chunks of this many parameters per pass (Ceres' dynamic autodiff stride).
constexpr int kStride = 70;

// A slide of one centimetre is one unit of the no-slip rows.
constexpr double kSlideUnitM = 0.01;

}  // namespace

DynamicsResidual::DynamicsResidual(DynamicsResidualData data_in)
    : data(std::move(data_in)), edges(FrictionPyramidEdges(data.world_up, data.friction_coefficient)) {
  if (data.body == nullptr) throw std::invalid_argument("DynamicsResidual: no body");
  const int n = data.body->num_coordinates;
  if (data.previous_joint_torques.size() != 0 && data.previous_joint_torques.size() != n - 6) {
    throw std::invalid_argument("DynamicsResidual: previous joint torques of the wrong size");
  }
  if (!(data.frame_time_s > 0)) throw std::invalid_argument("DynamicsResidual: frame time must be positive");
}

int DynamicsResidual::NumResiduals() const {
  const int n = data.body->num_coordinates;
  return n + (data.previous_joint_torques.size() > 0 ? n - 6 : 0);
}

ceres::CostFunction* DynamicsResidual::Create(DynamicsResidualData data) {
  auto* functor = new DynamicsResidual(std::move(data));
  auto* cost = new ceres::DynamicAutoDiffCostFunction<DynamicsResidual, kStride>(functor);
  for (int frame = 0; frame < 3; ++frame) cost->AddParameterBlock(functor->data.body->num_coordinates);
  if (!functor->data.contacts.empty()) cost->AddParameterBlock(4 * static_cast<int>(functor->data.contacts.size()));
  cost->SetNumResiduals(functor->NumResiduals());
  return cost;
}

NoSlipResidual::NoSlipResidual(const ArticulatedBody* body_in, std::vector<ActiveContact> contacts_in, double scale_in)
    : body(body_in), contacts(std::move(contacts_in)), scale(scale_in) {
  if (body == nullptr || contacts.empty()) throw std::invalid_argument("NoSlipResidual: no body or no contacts");
}

ceres::CostFunction* NoSlipResidual::Create(const ArticulatedBody* body, std::vector<ActiveContact> contacts,
                                            double scale) {
  auto* functor = new NoSlipResidual(body, std::move(contacts), scale);
  auto* cost = new ceres::DynamicAutoDiffCostFunction<NoSlipResidual, kStride>(functor);
  cost->AddParameterBlock(body->num_coordinates);
  cost->AddParameterBlock(body->num_coordinates);
  cost->SetNumResiduals(3 * static_cast<int>(functor->contacts.size()));
  return cost;
}

PhysicsPrior::PhysicsPrior(const BodyModel& model, const Rig& rig, const BodyShape& shape, const PhysicsOptions& options,
                           const Eigen::Vector3d& world_up, double fps)
    : options_(options),
      world_up_(world_up.normalized()),
      fps_(fps),
      body_(MakeArticulatedBody(model, rig, shape, ComputeBodyInertia(model, shape, options.inertia))),
      estimator_(body_, ContactCandidates(model, shape, options.contacts.hands), options.contacts, world_up_, fps) {
  if (!options_.Check()) throw std::invalid_argument("PhysicsPrior: invalid options (see above)");
}

void PhysicsPrior::Reset() {
  history_.clear();
  latest_contacts_.reset();
  latest_joint_torques_.resize(0);
  force_parameters_.clear();
  estimator_.Reset();
}

std::vector<ActiveContact> PhysicsPrior::ActiveContacts() const {
  std::vector<ActiveContact> contacts;
  if (!latest_contacts_ || history_.empty()) return contacts;
  // Where the candidates are at t−1 (the last final frame).
  const std::vector<Eigen::Vector3d> points = estimator_.CandidatePositions(history_.back());
  for (size_t i = 0; i < latest_contacts_->active.size(); ++i) {
    if (!latest_contacts_->active[i]) continue;
    const ContactCandidate& candidate = estimator_.Candidates()[i];
    contacts.push_back({candidate.bone, candidate.point_in_bone, points[i]});
  }
  return contacts;
}

void PhysicsPrior::Advance(const Eigen::VectorXd& final_parameters) {
  const int n = body_.num_coordinates;
  if (final_parameters.size() != n) throw std::invalid_argument("PhysicsPrior::Advance: wrong number of parameters");
  history_.push_back(final_parameters);
  if (history_.size() > 3) history_.erase(history_.begin());
  if (history_.size() < 3) return;

  // The window's middle: contacts with hysteresis, then the joint torques with those forces.
  latest_contacts_ = estimator_.Update(history_[0], history_[1], history_[2]);
  Eigen::VectorXd v(n), a(n), tau(n);
  DifferentiateWindow<double>(body_, history_[0].data(), history_[1].data(), history_[2].data(), 1 / fps_, v.data(),
                              a.data());
  const std::vector<Eigen::Vector3d> points = estimator_.CandidatePositions(history_[1]);
  std::vector<ExternalForce<double>> forces;
  for (size_t i = 0; i < latest_contacts_->active.size(); ++i) {
    if (latest_contacts_->active[i]) forces.push_back({estimator_.Candidates()[i].bone, points[i], latest_contacts_->forces_in_world[i]});
  }
  InverseDynamics<double>(body_, history_[1].data(), v.data(), a.data(), GravityAgainst(world_up_), forces, tau.data());
  latest_joint_torques_ = tau.tail(n - 6);

  // Warm start of the next solve's contact forces: each active contact's push split evenly over
  // its pyramid's edges.
  force_parameters_.clear();
  for (size_t i = 0; i < latest_contacts_->active.size(); ++i) {
    if (!latest_contacts_->active[i]) continue;
    const double push = std::max(0.0, latest_contacts_->forces_in_world[i].dot(world_up_));
    for (int k = 0; k < 4; ++k) force_parameters_.push_back(push / 4);
  }
}

bool PhysicsPrior::AddResiduals(ceres::Problem* problem, double* current) {
  if (history_.size() < 2 || !latest_contacts_) return false;
  const PhysicsPriorOptions& weights = options_.prior;
  DynamicsResidualData data;
  data.body = &body_;
  data.world_up = world_up_;
  data.frame_time_s = 1 / fps_;
  data.contacts = ActiveContacts();
  data.previous_joint_torques = latest_joint_torques_;
  data.friction_coefficient = options_.contacts.friction_coefficient;
  data.root_scale = std::sqrt(weights.root_weight);
  data.torque_scale = std::sqrt(weights.torque_weight);
  data.smoothness_scale = std::sqrt(weights.torque_smoothness_weight);
  const std::vector<ActiveContact> contacts = data.contacts;
  ceres::LossFunction* loss = weights.dynamics_loss_scale > 0 ? new ceres::CauchyLoss(weights.dynamics_loss_scale) : nullptr;
  // The two final frames before this one take part as constants.
  double* before = history_[history_.size() - 2].data();
  double* previous = history_.back().data();
  std::vector<double*> blocks = {before, previous, current};
  if (!contacts.empty()) {
    if (force_parameters_.size() != 4 * contacts.size()) force_parameters_.assign(4 * contacts.size(), 0.0);
    blocks.push_back(force_parameters_.data());
  }
  problem->AddResidualBlock(DynamicsResidual::Create(std::move(data)), loss, blocks);
  problem->SetParameterBlockConstant(before);
  problem->SetParameterBlockConstant(previous);
  if (!contacts.empty()) {
    for (size_t k = 0; k < force_parameters_.size(); ++k) {
      problem->SetParameterLowerBound(force_parameters_.data(), static_cast<int>(k), 0.0);
    }
    if (weights.no_slip_weight > 0) {
      problem->AddResidualBlock(
          NoSlipResidual::Create(&body_, contacts, std::sqrt(weights.no_slip_weight) / kSlideUnitM), nullptr, previous, current);
    }
  }
  return true;
}

}  // namespace mocap
