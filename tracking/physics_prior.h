// The physics prior's energy terms for the per-frame tracker (issue 8): Ceres residuals on the
// frame being solved (rig parameters q_t), with the two frames before it final:
//   dynamics — inverse dynamics at t−1 by central differences of q_{t−2}, q_{t−1}, q_t (a
//              one-frame lag), with contact forces at the candidates active at t−1 as extra
//              parameters (non-negative weights of the friction pyramid's edges, so forces push
//              along world_up inside the cone). Three groups of rows:
//                root:       the root's 6 generalised forces left over after the contact
//                            forces, over the body's weight (in flight, all of it);
//                torque:     the joint torques, over weight x 1 m;
//                smoothness: the change of the joint torques since t−2, over weight x 1 m;
//   no-slip  — the displacement of every active contact point from t−1 to t, over 1 cm.
// Each group has its weight in PhysicsPriorOptions (configs/physics.json "prior"); all rows are
// dimensionless so weights compare across terms. The contact state comes from a
// ContactEstimator advanced with every final frame (tracking/contacts.h).
#pragma once

#include <array>
#include <cmath>
#include <initializer_list>
#include <memory>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <ceres/ceres.h>

#include "model/body_model.h"
#include "model/rig.h"
#include "tracking/contacts.h"
#include "tracking/inverse_dynamics.h"
#include "tracking/physics_options.h"

namespace mocap {

// A contact that holds during the solve: where it pushes (world, fixed at t−1), on which bone.
struct ActiveContact {
  int bone = 0;
  Eigen::Vector3d point_in_bone = Eigen::Vector3d::Zero();
  Eigen::Vector3d point_in_world = Eigen::Vector3d::Zero();
};

// Everything the dynamics residual holds fixed.
struct DynamicsResidualData {
  const ArticulatedBody* body = nullptr;
  Eigen::Vector3d world_up = Eigen::Vector3d::UnitZ();
  double frame_time_s = 1.0 / 30;
  // Where each contact pushes, fixed for the solve (at the middle frame).
  std::vector<ActiveContact> contacts;
  // Joint torques (entries 6.. of τ) the middle frame's are pulled towards by the smoothness
  // rows: the frame before's (the per-frame prior), or the mean of the frames either side (the
  // refiner, from its last estimates); empty leaves the rows out. In torque_units when given.
  Eigen::VectorXd previous_joint_torques;
  double friction_coefficient = 0.8;
  // The unit of each joint torque row (entries 6.. of τ, N m); empty: the body's weight x 1 m.
  Eigen::VectorXd torque_units;
  // Square roots of the terms' weights, applied to the rows.
  double root_scale = 1;
  double torque_scale = 1;
  double smoothness_scale = 1;
  // When positive, a Cauchy loss of this scale on each group of rows apart (the six root rows;
  // each coordinate's torque and smoothness rows), applied inside the residual, instead of one
  // loss on the whole block: one limb's wrong motion then no longer turns the others' rows off.
  double group_loss_scale = 0;
};

// Inverse dynamics at the middle of three consecutive frames (central differences).
// Rows: 6 root, then n−6 torque, then n−6 smoothness (when previous_joint_torques is set).
// Parameter blocks: the three frames' coordinates (n each; the tracker holds the first two
// constant, the refiner frees them) and, with contacts, the pyramid weights (4 per contact,
// >= 0, N).
struct DynamicsResidual {
  explicit DynamicsResidual(DynamicsResidualData data);

  template <typename T>
  bool operator()(T const* const* parameters, T* residuals) const;

  int NumResiduals() const;
  // τ (n values, contact forces applied) at the middle frame, from the same parameter blocks.
  template <typename T>
  void GeneralisedForces(T const* const* parameters, T* tau) const;
  // The autodiff cost function (Ceres takes ownership).
  static ceres::CostFunction* Create(DynamicsResidualData data);

  DynamicsResidualData data;
  std::array<Eigen::Vector3d, 4> edges;
};

// Rows: 3 per contact, the contact point's displacement from one frame to the next, scaled.
// Parameter blocks: the two frames' coordinates.
struct NoSlipResidual {
  NoSlipResidual(const ArticulatedBody* body, std::vector<ActiveContact> contacts, double scale);

  template <typename T>
  bool operator()(T const* const* parameters, T* residuals) const;

  static ceres::CostFunction* Create(const ArticulatedBody* body, std::vector<ActiveContact> contacts, double scale);

  const ArticulatedBody* body;
  std::vector<ActiveContact> contacts;
  double scale;
};

// The prior of one tracked sequence: the subject's body, the contact estimator and the last
// final frames. Not thread-safe; one per tracker.
class PhysicsPrior {
 public:
  PhysicsPrior(const BodyModel& model, const Rig& rig, const BodyShape& shape, const PhysicsOptions& options,
               const Eigen::Vector3d& world_up, double fps);
  // The estimator refers to the body held here: not copyable.
  PhysicsPrior(const PhysicsPrior&) = delete;
  PhysicsPrior& operator=(const PhysicsPrior&) = delete;

  // Adds the terms on `current` (rig.NumParameters() values) to `problem` once two final frames
  // are known; before that it adds nothing and returns false. The contact forces it adds are
  // parameters held by this object, warm-started from the last fit; call again for every new
  // problem of the same frame.
  bool AddResiduals(ceres::Problem* problem, double* current);

  // A frame is final: remember it, infer the contacts of the frame before it (the window's
  // middle, one-frame lag) and their forces, and the joint torques there.
  void Advance(const Eigen::VectorXd& final_parameters);

  // Forgets the frames (a lost or failed frame breaks the window).
  void Reset();

  // The contact state of the frame before the last Advance()d one, or nothing yet.
  const std::optional<ContactFrame>& LatestContacts() const { return latest_contacts_; }
  // Joint torques (entries 6.. of τ, contact forces applied) of that frame; empty when none.
  const Eigen::VectorXd& LatestJointTorques() const { return latest_joint_torques_; }
  const std::vector<ContactCandidate>& Candidates() const { return estimator_.Candidates(); }
  const ArticulatedBody& Body() const { return body_; }

 private:
  std::vector<ActiveContact> ActiveContacts() const;

  PhysicsOptions options_;
  Eigen::Vector3d world_up_;
  double fps_;
  ArticulatedBody body_;
  ContactEstimator estimator_;
  std::vector<Eigen::VectorXd> history_;  // the last final frames, oldest first (at most 3)
  std::optional<ContactFrame> latest_contacts_;
  Eigen::VectorXd latest_joint_torques_;
  std::vector<double> force_parameters_;  // pyramid weights of the active contacts
};

// ---- implementation of the templated functors ----

template <typename T>
void DynamicsResidual::GeneralisedForces(T const* const* parameters, T* tau) const {
  const ArticulatedBody& body = *data.body;
  const int n = body.num_coordinates;
  std::vector<T> v(n), a(n);
  const T* middle = parameters[1];
  DifferentiateWindow<T>(body, parameters[0], middle, parameters[2], data.frame_time_s, v.data(), a.data());
  std::vector<ExternalForce<T>> forces;
  for (size_t c = 0; c < data.contacts.size(); ++c) {
    ExternalForce<T> force;
    force.bone = data.contacts[c].bone;
    force.point_in_world = data.contacts[c].point_in_world.cast<T>();
    force.force_in_world.setZero();
    for (int k = 0; k < 4; ++k) force.force_in_world += edges[k].cast<T>() * parameters[3][4 * c + k];
    forces.push_back(force);
  }
  InverseDynamics<T>(body, middle, v.data(), a.data(), GravityAgainst(data.world_up), forces, tau);
}

template <typename T>
bool DynamicsResidual::operator()(T const* const* parameters, T* residuals) const {
  const ArticulatedBody& body = *data.body;
  const int n = body.num_coordinates;
  std::vector<T> tau(n);
  GeneralisedForces(parameters, tau.data());
  const double weight = body.total_mass_kg * 9.81;
  for (int i = 0; i < 6; ++i) residuals[i] = T(data.root_scale / weight) * tau[i];
  const bool units = data.torque_units.size() == n - 6;
  for (int i = 6; i < n; ++i) residuals[i] = T(data.torque_scale / (units ? data.torque_units[i - 6] : weight)) * tau[i];
  const bool smoothness = data.previous_joint_torques.size() == n - 6;
  if (smoothness) {
    for (int i = 6; i < n; ++i) {
      residuals[n - 6 + i] = T(data.smoothness_scale / (units ? data.torque_units[i - 6] : weight)) *
                             (tau[i] - T(data.previous_joint_torques[i - 6]));
    }
  }
  if (data.group_loss_scale > 0) {
    // r -> r · sqrt(ρ(|r|²) / |r|²) over a group, ρ(s) = c² log(1 + s / c²): the group's cost is
    // then ½ ρ(|r|²), and autodiff carries the chain rule.
    const double c2 = data.group_loss_scale * data.group_loss_scale;
    const auto robust = [&](std::initializer_list<int> rows) {
      T sum(0.0);
      for (int row : rows) sum += residuals[row] * residuals[row];
      if (!(sum > T(1e-12 * c2))) return;  // ρ(s) = s near 0
      using std::log1p;
      using std::sqrt;
      const T factor = sqrt(T(c2) * log1p(sum / T(c2)) / sum);
      for (int row : rows) residuals[row] *= factor;
    };
    robust({0, 1, 2, 3, 4, 5});
    for (int i = 6; i < n; ++i) {
      if (smoothness) {
        robust({i, n - 6 + i});
      } else {
        robust({i});
      }
    }
  }
  return true;
}

template <typename T>
bool NoSlipResidual::operator()(T const* const* parameters, T* residuals) const {
  std::vector<RigidTransform<T>> from(body->links.size()), to(body->links.size());
  BodyTransforms(*body, parameters[0], from.data());
  BodyTransforms(*body, parameters[1], to.data());
  for (size_t c = 0; c < contacts.size(); ++c) {
    const Vector3<T> point(contacts[c].point_in_bone.cast<T>());
    const Vector3<T> slide = to[contacts[c].bone] * point - from[contacts[c].bone] * point;
    for (int k = 0; k < 3; ++k) residuals[3 * c + k] = T(scale) * slide[k];
  }
  return true;
}

}  // namespace mocap
