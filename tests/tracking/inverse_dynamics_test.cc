#include "tracking/inverse_dynamics.h"

#include <random>

#include <gtest/gtest.h>

#include "tests/tracking/physics_test_body.h"

namespace mocap {
namespace {

using testing::DefaultBody;
using testing::RandomCoordinates;

const Eigen::Vector3d kUp = Eigen::Vector3d::UnitZ();

Eigen::VectorXd Tau(const Eigen::VectorXd& q, const Eigen::VectorXd& v, const Eigen::VectorXd& a,
                    const Eigen::Vector3d& up = kUp) {
  Eigen::VectorXd tau(q.size());
  InverseDynamics<double>(DefaultBody(), q.data(), v.data(), a.data(), GravityAgainst(up), {}, tau.data());
  return tau;
}

TEST(InverseDynamicsTest, FallingRigidBodyNeedsNoForceAnywhere) {
  const ArticulatedBody& body = DefaultBody();
  std::mt19937 random(5);
  const double dt = 1.0 / 30;
  // Any up direction: gravity is only ever −9.81 · world_up.
  for (const Eigen::Vector3d& up : {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0.3, -0.5, 0.8).normalized()}) {
    const Eigen::VectorXd q = RandomCoordinates(&random, 0.5);
    const Eigen::Vector3d launch(0.4, -0.2, 1.5);  // m/s
    auto at = [&](double t) {
      Eigen::VectorXd moved = q;
      moved.head<3>() += launch * t + 0.5 * GravityAgainst(up) * t * t;
      return moved;
    };
    Eigen::VectorXd v(q.size()), a(q.size());
    DifferentiateWindow<double>(body, at(-dt).data(), at(0).data(), at(dt).data(), dt, v.data(), a.data());
    EXPECT_LT((v.head<3>() - launch).norm(), 1e-9);
    const Eigen::VectorXd tau = Tau(q, v, a, up);
    const double weight = body.total_mass_kg * 9.81;
    // Round-off only: the body's weight is about 600 N.
    EXPECT_LT(tau.cwiseAbs().maxCoeff(), 1e-9 * weight) << tau.transpose();
    // The same body held still needs its weight at the root.
    EXPECT_GT(Tau(q, Eigen::VectorXd::Zero(q.size()), Eigen::VectorXd::Zero(q.size()), up).head<3>().norm(), 0.99 * weight);
  }
}

TEST(InverseDynamicsTest, StandingBodyRootCarriesItsWeight) {
  const ArticulatedBody& body = DefaultBody();
  std::mt19937 random(6);
  const Eigen::VectorXd q = RandomCoordinates(&random, 0.3);
  Eigen::VectorXd v(q.size()), a(q.size());
  DifferentiateWindow<double>(body, q.data(), q.data(), q.data(), 1.0 / 60, v.data(), a.data());
  EXPECT_LT(v.cwiseAbs().maxCoeff(), 1e-12);  // log(Q⁻¹Q) is zero up to round-off
  const Eigen::VectorXd tau = Tau(q, v, a);
  const double weight = body.total_mass_kg * 9.81;
  EXPECT_GT(body.total_mass_kg, 45);
  EXPECT_LT((tau.head<3>() - weight * kUp).norm(), 1e-9 * weight);
  // Its torque about the root's head is the weight's moment arm there, in root bone axes.
  std::vector<RigidTransformd> world_from_bone(body.links.size());
  BodyTransforms(body, q.data(), world_from_bone.data());
  const Eigen::Vector3d lever = CentreOfMass(body, q) - world_from_bone[body.root].translation;
  const Eigen::Vector3d torque = world_from_bone[body.root].rotation.conjugate() * lever.cross(weight * kUp);
  EXPECT_LT((tau.segment<3>(3) - torque).norm(), 1e-9 * weight);
  // A contact force under the centre of mass carrying the weight leaves nothing for the root.
  const std::vector<ExternalForce<double>> support = {
      {body.root, CentreOfMass(body, q) - 0.9 * kUp, weight * kUp}};
  Eigen::VectorXd supported(q.size());
  InverseDynamics<double>(body, q.data(), v.data(), a.data(), GravityAgainst(kUp), support, supported.data());
  EXPECT_LT(supported.head<6>().norm(), 1e-9 * weight);
  // ... and the joints still hold the limbs: a standing body's joint torques are not zero.
  EXPECT_GT(supported.tail(q.size() - 6).norm(), 1.0);
}

// The window's velocities are the body-frame ones InverseDynamics takes: a joint turning as
// Q(t) = Q₀ exp(ω t + α t²/2) has velocity ω and acceleration α at t = 0.
TEST(InverseDynamicsTest, WindowDifferencesGiveBodyFrameVelocities) {
  const ArticulatedBody& body = DefaultBody();
  std::mt19937 random(7);
  const Eigen::VectorXd q0 = RandomCoordinates(&random, 0.6);
  std::normal_distribution<double> normal(0, 1);
  Eigen::VectorXd velocity(q0.size()), acceleration(q0.size());
  for (Eigen::Index i = 0; i < q0.size(); ++i) velocity[i] = normal(random), acceleration[i] = 5 * normal(random);
  auto turned = [](const Eigen::Vector3d& start, const Eigen::Vector3d& omega, const Eigen::Vector3d& alpha, double t,
                   const Eigen::Quaterniond& frame) {
    // Axis-angle of Q₀ exp(...) where Q₀ = exp(start) and the exponent is in `frame`'s axes.
    const Eigen::Quaterniond q = AxisAngleToQuaternion(start) * frame *
                                 AxisAngleToQuaternion(Eigen::Vector3d(omega * t + 0.5 * alpha * t * t)) *
                                 frame.conjugate();
    return QuaternionToAxisAngle(q);
  };
  const Eigen::Quaterniond rest_root = body.links[body.root].parent_from_bone_rest.rotation;
  auto at = [&](double t) {
    Eigen::VectorXd q = q0;
    q.head<3>() += velocity.head<3>() * t + 0.5 * acceleration.head<3>() * t * t;
    // The root's angular velocity is in its bone axes: world_from_model = world_from_bone · rest⁻¹.
    q.segment<3>(3) = turned(q0.segment<3>(3), velocity.segment<3>(3), acceleration.segment<3>(3), t, rest_root);
    for (const ArticulatedBody::Link& link : body.links) {
      if (link.parent < 0 || link.offset < 0) continue;
      if (link.joint == JointType::kBall) {
        q.segment<3>(link.offset) = turned(q0.segment<3>(link.offset), velocity.segment<3>(link.offset),
                                           acceleration.segment<3>(link.offset), t, Eigen::Quaterniond::Identity());
      } else {
        q[link.offset] += velocity[link.offset] * t + 0.5 * acceleration[link.offset] * t * t;
      }
    }
    return q;
  };
  const double dt = 1e-3;
  Eigen::VectorXd v(q0.size()), a(q0.size());
  DifferentiateWindow<double>(body, at(-dt).data(), at(0).data(), at(dt).data(), dt, v.data(), a.data());
  // Truncation is O(dt²) ~ 1e-6 times the derivatives' scale; round-off in a is ~1e-16 / dt².
  EXPECT_LT((v - velocity).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_LT((a - acceleration).cwiseAbs().maxCoeff(), 1e-3);
}

}  // namespace
}  // namespace mocap
