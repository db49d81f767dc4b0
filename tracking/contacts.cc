#include "tracking/contacts.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <ceres/ceres.h>

#include "core/log.h"
#include "model/retarget.h"
#include "model/skinning.h"

namespace mocap {

namespace {

// ‖A x − b‖² as a Ceres cost over one parameter block x (A and b fixed).
class LinearResidual : public ceres::CostFunction {
 public:
  LinearResidual(Eigen::MatrixXd a, Eigen::VectorXd b) : a_(std::move(a)), b_(std::move(b)) {
    set_num_residuals(static_cast<int>(a_.rows()));
    mutable_parameter_block_sizes()->push_back(static_cast<int>(a_.cols()));
  }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const Eigen::Map<const Eigen::VectorXd> x(parameters[0], a_.cols());
    Eigen::Map<Eigen::VectorXd>(residuals, a_.rows()) = a_ * x - b_;
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(jacobians[0], a_.rows(),
                                                                                          a_.cols()) = a_;
    }
    return true;
  }

 private:
  Eigen::MatrixXd a_;
  Eigen::VectorXd b_;
};

}  // namespace

std::array<Eigen::Vector3d, 4> FrictionPyramidEdges(const Eigen::Vector3d& world_up, double friction_coefficient) {
  const Eigen::Vector3d up = world_up.normalized();
  const Eigen::Vector3d seed = std::abs(up.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d first = up.cross(seed).normalized(), second = up.cross(first);
  const double mu = friction_coefficient;
  return {up + mu * first, up - mu * first, up + mu * second, up - mu * second};
}

bool ContactOptions::Check() const {
  bool ok = true;
  auto require = [&ok](bool condition, const char* what) {
    if (!condition) spdlog::error("contact options: {}", what), ok = false;
  };
  require(friction_coefficient > 0, "friction_coefficient must be positive");
  require(engage_speed_m_s > 0 && release_speed_m_s >= engage_speed_m_s,
          "speeds must be positive and release_speed_m_s >= engage_speed_m_s");
  require(flight_force_share >= 0 && flight_force_share < 1, "flight_force_share must be in [0, 1)");
  require(engage_force_share > 0 && release_force_share >= 0 && release_force_share <= engage_force_share,
          "engage_force_share must be positive and release_force_share in [0, engage_force_share]");
  require(moment_length_m > 0, "moment_length_m must be positive");
  require(joint_torque_weight >= 0, "joint_torque_weight must not be negative");
  require(difference_frames >= 1, "difference_frames must be at least 1");
  return ok;
}

std::vector<ContactCandidate> ContactCandidates(const BodyModel& model, const BodyShape& shape, bool hands) {
  shape.CheckFor(model);
  const Eigen::Vector3d up = model.Data().up_in_model.normalized();
  const Eigen::Vector3d forward = model.Data().forward_in_model.normalized();
  const Eigen::Vector3d lateral = up.cross(forward);
  std::vector<RigidTransformd> model_from_bone_rest(model.NumBones());
  RestSkeleton(model, shape.bone_lengths_m.data(), model_from_bone_rest.data());
  auto vertex = [&](int v) { return Eigen::Vector3d(TemplateVertex(model, v, shape.bone_lengths_m.data(), shape.shape.data())); };
  std::vector<ContactCandidate> candidates;
  auto add = [&](const std::string& name, const std::string& part, int bone, const Eigen::Vector3d& point_in_model) {
    candidates.push_back({name, part, bone, model_from_bone_rest[bone].Inverse() * point_in_model});
  };
  for (const std::string side : {"Left", "Right"}) {
    const std::vector<int> foot = FootVertices(model, side);
    if (!foot.empty()) {
      double lowest = std::numeric_limits<double>::infinity();
      for (int v : foot) lowest = std::min(lowest, up.dot(vertex(v)));
      std::vector<int> sole;
      for (int v : foot) {
        if (up.dot(vertex(v)) < lowest + 0.015) sole.push_back(v);
      }
      auto extreme = [&](const std::vector<int>& among, auto score) {
        int best = among.front();
        for (int v : among) {
          if (score(v) > score(best)) best = v;
        }
        return best;
      };
      const int heel = extreme(sole, [&](int v) { return -forward.dot(vertex(v)); });
      const int tip = extreme(sole, [&](int v) { return forward.dot(vertex(v)); });
      const double back = forward.dot(vertex(heel)), front = forward.dot(vertex(tip));
      std::vector<int> ball;
      for (int v : sole) {
        const double along = (forward.dot(vertex(v)) - back) / (front - back);
        if (along > 0.55 && along < 0.85) ball.push_back(v);
      }
      if (ball.empty()) ball = {tip};
      const int inner = extreme(ball, [&](int v) { return -std::abs(lateral.dot(vertex(v))); });
      const int outer = extreme(ball, [&](int v) { return std::abs(lateral.dot(vertex(v))); });
      const std::string part = side + "Foot";
      add(side + "Heel", part, model.MainBones()[heel], vertex(heel));
      add(side + "BallInner", part, model.MainBones()[inner], vertex(inner));
      add(side + "BallOuter", part, model.MainBones()[outer], vertex(outer));
      add(side + "ToeTip", part, model.MainBones()[tip], vertex(tip));
    }
    const std::optional<int> hand = model.Tree().Find(side + "Hand");
    if (hands && hand) {
      // Every vertex whose main bone is the hand or one of its descendants.
      std::vector<bool> in_hand(model.NumBones(), false);
      for (int bone : model.Tree().Subtree(*hand)) in_hand[bone] = true;
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      int count = 0;
      for (int v = 0; v < model.NumVertices(); ++v) {
        if (in_hand[model.MainBones()[v]]) sum += vertex(v), ++count;
      }
      if (count > 0) add(side + "Hand", side + "Hand", *hand, sum / count);
    }
  }
  return candidates;
}

std::vector<Eigen::Vector3d> FitContactForces(const std::vector<Eigen::Vector3d>& points_in_world,
                                              const Eigen::Vector3d& root_in_world,
                                              const Eigen::Vector3d& root_force_in_world,
                                              const Eigen::Vector3d& root_moment_in_world,
                                              const Eigen::MatrixXd& joint_torques, const Eigen::VectorXd& free_torques,
                                              const Eigen::Vector3d& world_up, double weight_n,
                                              const ContactOptions& options, double* unexplained) {
  const int num_points = static_cast<int>(points_in_world.size());
  const Eigen::Vector3d up = world_up.normalized();
  if (num_points == 0) {
    if (unexplained != nullptr) {
      *unexplained = std::sqrt(root_force_in_world.squaredNorm() +
                               (root_moment_in_world / options.moment_length_m).squaredNorm()) / weight_n;
    }
    return {};
  }
  const std::array<Eigen::Vector3d, 4> edges = FrictionPyramidEdges(up, options.friction_coefficient);
  // force_from_mix (3·points x 4·points) takes the edge weights to the points' forces.
  Eigen::MatrixXd force_from_mix = Eigen::MatrixXd::Zero(3 * num_points, 4 * num_points);
  for (int i = 0; i < num_points; ++i) {
    for (int k = 0; k < 4; ++k) force_from_mix.block<3, 1>(3 * i, 4 * i + k) = edges[k];
  }
  // Rows: root force (3), root moment over the moment length (3), joint torques (optional),
  // a small ridge that makes the split unique. All in shares of the weight.
  const bool torques = joint_torques.size() > 0 && options.joint_torque_weight > 0;
  const int torque_rows = torques ? static_cast<int>(joint_torques.rows()) : 0;
  const int rows = 6 + torque_rows + 4 * num_points;
  Eigen::MatrixXd wrench_from_force = Eigen::MatrixXd::Zero(6, 3 * num_points);
  for (int i = 0; i < num_points; ++i) {
    const Eigen::Vector3d lever = points_in_world[i] - root_in_world;
    wrench_from_force.block<3, 3>(0, 3 * i) = Eigen::Matrix3d::Identity();
    Eigen::Matrix3d cross;
    cross << 0, -lever.z(), lever.y(), lever.z(), 0, -lever.x(), -lever.y(), lever.x(), 0;
    wrench_from_force.block<3, 3>(3, 3 * i) = cross / options.moment_length_m;
  }
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(rows, 4 * num_points);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(rows);
  a.topRows(6) = wrench_from_force * force_from_mix / weight_n;
  b.head<3>() = root_force_in_world / weight_n;
  b.segment<3>(3) = root_moment_in_world / (options.moment_length_m * weight_n);
  if (torques) {
    const double scale = std::sqrt(options.joint_torque_weight) / (weight_n * options.moment_length_m);
    a.middleRows(6, torque_rows) = scale * joint_torques * force_from_mix;
    b.segment(6, torque_rows) = -scale * free_torques;
  }
  a.bottomRows(4 * num_points) = 1e-3 / weight_n * Eigen::MatrixXd::Identity(4 * num_points, 4 * num_points);

  Eigen::VectorXd mix = Eigen::VectorXd::Constant(4 * num_points, weight_n / (4.0 * num_points));
  ceres::Problem problem;
  problem.AddResidualBlock(new LinearResidual(a, b), nullptr, mix.data());
  for (int k = 0; k < mix.size(); ++k) problem.SetParameterLowerBound(mix.data(), k, 0.0);
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.max_num_iterations = 100;
  solver.function_tolerance = 1e-12;
  solver.gradient_tolerance = 1e-14;
  solver.parameter_tolerance = 1e-12;
  solver.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);

  const Eigen::VectorXd forces = force_from_mix * mix;
  if (unexplained != nullptr) *unexplained = (a.topRows(6) * mix - b.head<6>()).norm();
  std::vector<Eigen::Vector3d> result(num_points);
  for (int i = 0; i < num_points; ++i) result[i] = forces.segment<3>(3 * i);
  return result;
}

ContactEstimator::ContactEstimator(const ArticulatedBody& body, std::vector<ContactCandidate> candidates,
                                   const ContactOptions& options, const Eigen::Vector3d& world_up, double fps)
    : body_(body), candidates_(std::move(candidates)), options_(options), world_up_(world_up.normalized()), fps_(fps) {
  if (!options_.Check()) throw std::invalid_argument("ContactEstimator: invalid options (see above)");
  if (!(fps > 0)) throw std::invalid_argument("ContactEstimator: fps must be positive");
  for (const ContactCandidate& candidate : candidates_) {
    if (candidate.bone < 0 || candidate.bone >= static_cast<int>(body_.links.size())) {
      throw std::invalid_argument("ContactEstimator: candidate " + candidate.name + " on a bone out of range");
    }
  }
  active_.assign(candidates_.size(), false);
}

void ContactEstimator::Reset() { active_.assign(candidates_.size(), false); }

std::vector<Eigen::Vector3d> ContactEstimator::CandidatePositions(const Eigen::VectorXd& q) const {
  std::vector<RigidTransformd> world_from_bone(body_.links.size());
  BodyTransforms(body_, q.data(), world_from_bone.data());
  std::vector<Eigen::Vector3d> points;
  for (const ContactCandidate& candidate : candidates_) points.push_back(world_from_bone[candidate.bone] * candidate.point_in_bone);
  return points;
}

ContactFrame ContactEstimator::UpdateWithin(const std::vector<Eigen::VectorXd>& frames, int centre) {
  const int last = static_cast<int>(frames.size()) - 1;
  const int spacing = std::min({options_.difference_frames, centre, last - centre});
  if (spacing < 1) throw std::invalid_argument("ContactEstimator::UpdateWithin: no frame on one side of the centre");
  return Update(frames[centre - spacing], frames[centre], frames[centre + spacing], spacing);
}

ContactFrame ContactEstimator::Update(const Eigen::VectorXd& before, const Eigen::VectorXd& now,
                                      const Eigen::VectorXd& after, int spacing_frames) {
  const int n = body_.num_coordinates;
  if (before.size() != n || now.size() != n || after.size() != n) {
    throw std::invalid_argument("ContactEstimator::Update: coordinates of the wrong size");
  }
  if (spacing_frames < 1) throw std::invalid_argument("ContactEstimator::Update: spacing_frames must be at least 1");
  const int num_candidates = static_cast<int>(candidates_.size());
  const double dt = spacing_frames / fps_;
  const double weight = body_.total_mass_kg * 9.81;
  const Eigen::Vector3d gravity = GravityAgainst(world_up_);

  // 1. What the root needs, and how fast each candidate moves.
  Eigen::VectorXd v(n), a(n), tau(n);
  DifferentiateWindow<double>(body_, before.data(), now.data(), after.data(), dt, v.data(), a.data());
  InverseDynamics<double>(body_, now.data(), v.data(), a.data(), gravity, {}, tau.data());
  std::vector<RigidTransformd> world_from_bone(body_.links.size());
  BodyTransforms(body_, now.data(), world_from_bone.data());
  ContactFrame frame;
  frame.root_force_in_world = tau.head<3>();
  frame.root_moment_in_world = world_from_bone[body_.root].rotation * Eigen::Vector3d(tau.segment<3>(3));
  const Eigen::Vector3d root = world_from_bone[body_.root].translation;
  const std::vector<Eigen::Vector3d> points = CandidatePositions(now);
  const std::vector<Eigen::Vector3d> points_before = CandidatePositions(before), points_after = CandidatePositions(after);
  for (int i = 0; i < num_candidates; ++i) frame.speeds_m_s.push_back((points_after[i] - points_before[i]).norm() / (2 * dt));
  frame.active.assign(num_candidates, false);
  frame.forces_in_world.assign(num_candidates, Eigen::Vector3d::Zero());

  // 2. Flight: the centre of mass falls (nearly) freely.
  frame.flight = frame.root_force_in_world.dot(world_up_) < options_.flight_force_share * weight;
  std::vector<int> eligible;
  if (!frame.flight) {
    for (int i = 0; i < num_candidates; ++i) {
      if (frame.speeds_m_s[i] < (active_[i] ? options_.release_speed_m_s : options_.engage_speed_m_s)) eligible.push_back(i);
    }
  }

  // 3. Share the wrench among the slow candidates; the joint torques a force implies come from
  // the same inverse dynamics with that force alone (no motion, no gravity).
  auto fit = [&](const std::vector<int>& chosen, double* unexplained) {
    std::vector<Eigen::Vector3d> chosen_points;
    for (int i : chosen) chosen_points.push_back(points[i]);
    Eigen::MatrixXd joint_torques(n - 6, 3 * chosen.size());
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
    for (size_t c = 0; c < chosen.size(); ++c) {
      for (int axis = 0; axis < 3; ++axis) {
        const std::vector<ExternalForce<double>> push = {
            {candidates_[chosen[c]].bone, points[chosen[c]], Eigen::Vector3d::Unit(axis)}};
        Eigen::VectorXd column(n);
        InverseDynamics<double>(body_, now.data(), zero.data(), zero.data(), Eigen::Vector3d::Zero(), push, column.data());
        joint_torques.col(3 * c + axis) = column.tail(n - 6);
      }
    }
    return FitContactForces(chosen_points, root, frame.root_force_in_world, frame.root_moment_in_world, joint_torques,
                            tau.tail(n - 6), world_up_, weight, options_, unexplained);
  };
  std::vector<int> chosen;
  if (!eligible.empty()) {
    const std::vector<Eigen::Vector3d> forces = fit(eligible, nullptr);
    // 4. Active where the push is large enough (hysteresis on the share of the weight).
    for (size_t c = 0; c < eligible.size(); ++c) {
      const int i = eligible[c];
      const double push = forces[c].dot(world_up_) / weight;
      if (push > (active_[i] ? options_.release_force_share : options_.engage_force_share)) chosen.push_back(i);
    }
  }
  const std::vector<Eigen::Vector3d> forces = fit(chosen, &frame.unexplained_share);
  for (size_t c = 0; c < chosen.size(); ++c) {
    frame.active[chosen[c]] = true;
    frame.forces_in_world[chosen[c]] = forces[c];
  }
  for (int i = 0; i < num_candidates; ++i) {
    frame.parts[candidates_[i].part] = frame.parts[candidates_[i].part] || frame.active[i];
  }
  active_ = frame.active;
  return frame;
}

}  // namespace mocap
