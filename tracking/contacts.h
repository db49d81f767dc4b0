// Contacts inferred from the motion itself (issue 8, DESIGN.md "The physics prior"): no ground
// plane, no floor height; a contact can be on stairs, a platform or a box.
//
// The six root components of the generalised force (tracking/inverse_dynamics.h) are what no
// joint can produce. They must come from contact forces at candidate points (heels, the balls
// and tips of the feet, the hands), each pushing along world_up and inside a friction cone
// (linearised as a four-sided pyramid), or be zero in flight, when the centre of mass falls
// freely. Per frame:
//   1. the window's root wrench and the candidates' speeds come from the poses;
//   2. flight when the wrench asks for less than `flight_force_share` of the body's weight
//      along up: no contact;
//   3. otherwise the candidates slow enough (`engage_speed`, or `release_speed` for one that is
//      already active: hysteresis) share the wrench by a bounded least-squares fit (Ceres) that
//      also keeps the joint torques the forces imply small;
//   4. a candidate is active when its fitted push along up exceeds `engage_force_share` of the
//      weight (`release_force_share` to stay active: hysteresis).
// An active contact point does not slide; the tracker's prior holds it (tracking/physics_prior.h).
#pragma once

#include <array>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "model/body_model.h"
#include "tracking/inverse_dynamics.h"

namespace mocap {

// A point fixed on a bone that may touch the environment.
struct ContactCandidate {
  // "LeftHeel", "LeftBallInner", "LeftBallOuter", "LeftToeTip", "LeftHand", ...
  std::string name;
  // The body part reported in a frame's "contacts": "LeftFoot", "RightFoot", "LeftHand", ...
  std::string part;
  int bone = 0;
  Eigen::Vector3d point_in_bone = Eigen::Vector3d::Zero();
};

// The candidates of a subject, from its template mesh: per foot the heel (rearmost sole
// vertex), the inner and outer ball (widest sole vertices of the front half) and the toe tip
// (foremost sole vertex), "sole" meaning within 15 mm of the foot's lowest vertex in the rest
// pose; per hand the centre of its vertices. Sides without those bones are left out.
std::vector<ContactCandidate> ContactCandidates(const BodyModel& model, const BodyShape& shape, bool hands);

struct ContactOptions {
  // Friction coefficient of the cone (pyramid) every contact force stays in.
  double friction_coefficient = 0.8;
  // A candidate may engage while slower than this (m/s) and stays eligible while slower than
  // release_speed_m_s (> engage).
  double engage_speed_m_s = 0.35;
  double release_speed_m_s = 0.6;
  // Flight when the root needs less than this share of the body's weight along up.
  double flight_force_share = 0.2;
  // A candidate engages when its fitted push along up exceeds this share of the weight and
  // stays active while above release_force_share (< engage).
  double engage_force_share = 0.06;
  double release_force_share = 0.02;
  // In the fit, the root's moment (N m) is compared with its force (N) over this length (m).
  double moment_length_m = 0.5;
  // Weight of the joint torques the contact forces imply, relative to the root wrench's.
  double joint_torque_weight = 0.05;
  // Hands are candidates too.
  bool hands = true;
  // The frames either side that a frame's velocities and accelerations are differenced over
  // (ContactEstimator::UpdateWithin): tracked motion jitters, and its accelerations, differenced
  // over one frame, swing by more than the body's weight; over h frames that noise falls by h²,
  // while a free fall (a quadratic) is still differenced exactly.
  int difference_frames = 3;
  bool Check() const;  // logs each violated constraint and returns false
};

// One frame's contact state.
struct ContactFrame {
  std::vector<bool> active;                      // per candidate
  std::vector<Eigen::Vector3d> forces_in_world;  // per candidate, N (zero when inactive)
  std::vector<double> speeds_m_s;                // per candidate
  Eigen::Vector3d root_force_in_world = Eigen::Vector3d::Zero();   // what the root needs, N
  Eigen::Vector3d root_moment_in_world = Eigen::Vector3d::Zero();  // about the root's head, N m
  // |root wrench − contact wrench| over the weight (moments over moment_length_m).
  double unexplained_share = 0;
  bool flight = false;
  // Per body part: any of its candidates active.
  std::map<std::string, bool> parts;
};

// The four edges of the friction pyramid (world): up ± μ·tangent along two tangents; a force
// inside the pyramid is a non-negative mix of them.
std::array<Eigen::Vector3d, 4> FrictionPyramidEdges(const Eigen::Vector3d& world_up, double friction_coefficient);

// Contact forces at `points` (world) pushing along up inside the pyramid that best give the
// root wrench (force, moment about `root_in_world`), with `joint_torques` (num_coordinates x
// 3·points: how the joint torques change per unit force, or empty) kept small. Returns the
// forces (N, world) and, through `unexplained`, the residual as ContactFrame defines it.
std::vector<Eigen::Vector3d> FitContactForces(const std::vector<Eigen::Vector3d>& points_in_world,
                                              const Eigen::Vector3d& root_in_world,
                                              const Eigen::Vector3d& root_force_in_world,
                                              const Eigen::Vector3d& root_moment_in_world,
                                              const Eigen::MatrixXd& joint_torques, const Eigen::VectorXd& free_torques,
                                              const Eigen::Vector3d& world_up, double weight_n,
                                              const ContactOptions& options, double* unexplained);

// Contact inference along a trajectory, one frame at a time, with hysteresis.
class ContactEstimator {
 public:
  // `fps` is the frame rate of the coordinates passed to Update(); `body` must outlive the
  // estimator.
  ContactEstimator(const ArticulatedBody& body, std::vector<ContactCandidate> candidates, const ContactOptions& options,
                   const Eigen::Vector3d& world_up, double fps);

  // The contact state at `now` from the frames `spacing_frames` either side (rig coordinates),
  // given the state of the frame before; advances the hysteresis.
  ContactFrame Update(const Eigen::VectorXd& before, const Eigen::VectorXd& now, const Eigen::VectorXd& after,
                      int spacing_frames = 1);
  // The contact state of frames[centre] of consecutive frames, differenced over
  // options.difference_frames either side, or over fewer near the ends of `frames` (at least one
  // frame either side is needed).
  ContactFrame UpdateWithin(const std::vector<Eigen::VectorXd>& frames, int centre);

  // Forgets the hysteresis (e.g. after a lost frame).
  void Reset();

  const std::vector<ContactCandidate>& Candidates() const { return candidates_; }
  // Per candidate, active after the last Update().
  const std::vector<bool>& Active() const { return active_; }
  // Candidate positions (world) for coordinates q.
  std::vector<Eigen::Vector3d> CandidatePositions(const Eigen::VectorXd& q) const;

 private:
  const ArticulatedBody& body_;
  std::vector<ContactCandidate> candidates_;
  ContactOptions options_;
  Eigen::Vector3d world_up_;
  double fps_;
  std::vector<bool> active_;
};

}  // namespace mocap
