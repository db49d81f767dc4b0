#include "tracking/physics_prior.h"

#include <cmath>
#include <cstdio>
#include <memory>
#include <random>

#include <gtest/gtest.h>

#include "tests/tracking/physics_test_body.h"
#include "tracking/mjcf_export.h"

namespace mocap {
namespace {

using testing::DefaultBody;
using testing::DefaultModel;
using testing::DefaultRig;
using testing::RandomCoordinates;

const Eigen::Vector3d kUp = Eigen::Vector3d::UnitZ();
constexpr double kFps = 30;

// The rest pose standing upright, soles near height 0.
Eigen::VectorXd Standing() {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(DefaultRig().NumParameters());
  q.segment<3>(3) = QuaternionToAxisAngle(Eigen::Quaterniond(UprightWorldFromModel(DefaultModel(), kUp)));
  q[2] = 0.95;
  return q;
}

// Two feet contacts at the heels of the standing pose.
std::vector<ActiveContact> HeelContacts(const Eigen::VectorXd& q) {
  const std::vector<ContactCandidate> candidates = ContactCandidates(DefaultModel(), BodyShape::Mean(DefaultModel()), false);
  std::vector<RigidTransformd> world_from_bone(DefaultBody().links.size());
  BodyTransforms(DefaultBody(), q.data(), world_from_bone.data());
  std::vector<ActiveContact> contacts;
  for (const ContactCandidate& candidate : candidates) {
    if (candidate.name.find("Heel") == std::string::npos) continue;
    contacts.push_back({candidate.bone, candidate.point_in_bone, world_from_bone[candidate.bone] * candidate.point_in_bone});
  }
  return contacts;
}

DynamicsResidualData DataWith(std::vector<ActiveContact> contacts) {
  DynamicsResidualData data;
  data.body = &DefaultBody();
  data.world_up = kUp;
  data.frame_time_s = 1 / kFps;
  data.contacts = std::move(contacts);
  data.previous_joint_torques = Eigen::VectorXd::Constant(DefaultBody().num_coordinates - 6, 3.0);
  data.root_scale = 2, data.torque_scale = 0.5, data.smoothness_scale = 0.7;
  return data;
}

Eigen::VectorXd Evaluate(const ceres::CostFunction& cost, const std::vector<double*>& blocks) {
  Eigen::VectorXd residuals(cost.num_residuals());
  EXPECT_TRUE(cost.Evaluate(blocks.data(), residuals.data(), nullptr));
  return residuals;
}

TEST(PhysicsPriorTest, DynamicsResidualsByHand) {
  const int n = DefaultBody().num_coordinates;
  const double weight = DefaultBody().total_mass_kg * 9.81;
  // Free fall: three frames on a parabola, no contact: nothing left over anywhere.
  Eigen::VectorXd q = Standing();
  auto at = [&](int frame) {
    Eigen::VectorXd moved = q;
    const double t = frame / kFps;
    moved.head<3>() += Eigen::Vector3d(0.5, 0, 2.0) * t + 0.5 * GravityAgainst(kUp) * t * t;
    return moved;
  };
  DynamicsResidualData falling = DataWith({});
  falling.previous_joint_torques.resize(0);
  const std::unique_ptr<ceres::CostFunction> fall(DynamicsResidual::Create(falling));
  Eigen::VectorXd first = at(0), second = at(1), third = at(2);
  EXPECT_EQ(fall->num_residuals(), n);
  EXPECT_LT(Evaluate(*fall, {first.data(), second.data(), third.data()}).cwiseAbs().maxCoeff(), 1e-9);
  // Held still instead, the root needs the whole weight: the first up row is root_scale.
  const std::unique_ptr<ceres::CostFunction> still(DynamicsResidual::Create(DataWith({})));
  Eigen::VectorXd same = q;
  const Eigen::VectorXd held = Evaluate(*still, {same.data(), same.data(), same.data()});
  EXPECT_NEAR(held[2], 2.0, 1e-9);
  // Smoothness rows: torque_scale x τ and smoothness_scale x (τ − 3 N m) over the weight.
  for (int i = 6; i < n; ++i) {
    EXPECT_NEAR(held[n - 6 + i] / 0.7 * weight + 3.0, held[i] / 0.5 * weight, 1e-7);
  }
  // Standing on both heels with each carrying half the weight straight up: root force rows 0.
  const std::vector<ActiveContact> heels = HeelContacts(q);
  ASSERT_EQ(heels.size(), 2u);
  const std::unique_ptr<ceres::CostFunction> supported(DynamicsResidual::Create(DataWith(heels)));
  // Pyramid weights: the four edges' tangential parts cancel when equal.
  std::vector<double> mix(8, weight / 8);
  const Eigen::VectorXd left_over = Evaluate(*supported, {same.data(), same.data(), same.data(), mix.data()});
  EXPECT_LT(left_over.head<3>().norm(), 1e-9);
}

// With group_loss_scale c, each group of rows r (the six root rows; a coordinate's torque and
// smoothness rows) comes out scaled so that its squared norm is ρ(|r|²) = c² log(1 + |r|²/c²):
// small rows stay as they are, large ones are bounded per group, and one large group leaves
// the others untouched.
TEST(PhysicsPriorTest, GroupLossBoundsEachGroupApart) {
  const int n = DefaultBody().num_coordinates;
  Eigen::VectorXd q = Standing(), bent = Standing();
  bent[10] += 0.4;  // one joint bent: its torque rows grow
  DynamicsResidualData plain = DataWith({});
  plain.torque_units = Eigen::VectorXd::Constant(n - 6, 2.0);  // N m: torque rows of a few units
  DynamicsResidualData robust = plain;
  robust.group_loss_scale = 0.8;
  const std::unique_ptr<ceres::CostFunction> raw(DynamicsResidual::Create(plain)), bounded(DynamicsResidual::Create(robust));
  const Eigen::VectorXd r = Evaluate(*raw, {q.data(), q.data(), bent.data()});
  const Eigen::VectorXd g = Evaluate(*bounded, {q.data(), q.data(), bent.data()});
  const double c2 = 0.8 * 0.8;
  auto rho = [c2](double s) { return c2 * std::log1p(s / c2); };
  EXPECT_NEAR(g.head<6>().squaredNorm(), rho(r.head<6>().squaredNorm()), 1e-9);
  int bounded_groups = 0;
  for (int i = 6; i < n; ++i) {
    const double raw_norm = r[i] * r[i] + r[n - 6 + i] * r[n - 6 + i];
    const double out_norm = g[i] * g[i] + g[n - 6 + i] * g[n - 6 + i];
    EXPECT_NEAR(out_norm, rho(raw_norm), 1e-9 * std::max(1.0, raw_norm)) << i;
    // Same direction within the group.
    EXPECT_GE(r[i] * g[i], 0.0) << i;
    bounded_groups += raw_norm > 4 * c2;
  }
  EXPECT_GE(bounded_groups, 1);  // the check reaches the loss's bounded part
}

TEST(PhysicsPriorTest, NoSlipResidualByHand) {
  const Eigen::VectorXd q = Standing();
  const std::vector<ActiveContact> heels = HeelContacts(q);
  const std::unique_ptr<ceres::CostFunction> cost(NoSlipResidual::Create(&DefaultBody(), heels, 100.0));
  Eigen::VectorXd from = q, moved = q;
  EXPECT_LT(Evaluate(*cost, {from.data(), moved.data()}).norm(), 1e-12);
  moved[0] += 0.01;  // the whole body 1 cm along x: every contact slides 1 cm
  const Eigen::VectorXd slide = Evaluate(*cost, {from.data(), moved.data()});
  EXPECT_NEAR(slide[0], 1.0, 1e-9);
  EXPECT_NEAR(slide[3], 1.0, 1e-9);
  EXPECT_NEAR(slide[1], 0.0, 1e-9);
}

// A CostFunction whose Jacobian is off by 1 % in one column, to show the check can fail.
class SkewedJacobian : public ceres::CostFunction {
 public:
  explicit SkewedJacobian(const ceres::CostFunction* inner) : inner_(inner) {
    set_num_residuals(inner->num_residuals());
    *mutable_parameter_block_sizes() = inner->parameter_block_sizes();
  }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    if (!inner_->Evaluate(parameters, residuals, jacobians)) return false;
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      const int columns = parameter_block_sizes()[0];
      for (int row = 0; row < num_residuals(); ++row) jacobians[0][row * columns + 10] *= 1.01;
    }
    return true;
  }

 private:
  const ceres::CostFunction* inner_;
};

// Largest difference between a cost function's Jacobians and central differences of its
// residuals, relative to the largest Jacobian entry of the same block.
double WorstJacobianError(const ceres::CostFunction& cost, const std::vector<double*>& blocks) {
  const int rows = cost.num_residuals();
  const std::vector<int32_t>& sizes = cost.parameter_block_sizes();
  std::vector<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> jacobians;
  std::vector<double*> pointers;
  for (int32_t size : sizes) jacobians.emplace_back(rows, size);
  for (auto& jacobian : jacobians) pointers.push_back(jacobian.data());
  Eigen::VectorXd residuals(rows), plus(rows), minus(rows);
  EXPECT_TRUE(cost.Evaluate(blocks.data(), residuals.data(), pointers.data()));
  double worst = 0;
  for (size_t b = 0; b < sizes.size(); ++b) {
    const double scale = std::max(1e-12, jacobians[b].cwiseAbs().maxCoeff());
    for (int k = 0; k < sizes[b]; ++k) {
      double& x = blocks[b][k];
      const double original = x, step = 1e-6 * std::max(1.0, std::abs(original));
      x = original + step;
      cost.Evaluate(blocks.data(), plus.data(), nullptr);
      x = original - step;
      cost.Evaluate(blocks.data(), minus.data(), nullptr);
      x = original;
      const Eigen::VectorXd numeric = (plus - minus) / (2 * step);
      worst = std::max(worst, (jacobians[b].col(k) - numeric).cwiseAbs().maxCoeff() / scale);
    }
  }
  return worst;
}

TEST(PhysicsPriorTest, GradientsMatchCentralDifferences) {
  std::mt19937 random(21);
  std::uniform_real_distribution<double> push(50, 400);
  double worst = 0, worst_skewed = 1;
  for (int trial = 0; trial < 3; ++trial) {
    Eigen::VectorXd before = RandomCoordinates(&random, 0.4);
    Eigen::VectorXd previous = before, current = before;
    const Eigen::VectorXd step = 0.03 * (RandomCoordinates(&random, 0.4) - before);
    previous += step;
    current += 2.1 * step;
    DynamicsResidualData data = DataWith(HeelContacts(previous));
    // Per-joint torque units (the refiner's) on one trial: they scale the torque and smoothness rows.
    if (trial == 1) data.torque_units = Eigen::VectorXd::LinSpaced(DefaultBody().num_coordinates - 6, 2.0, 80.0);
    // The refiner's Cauchy loss per row group, inside the residual, on another.
    if (trial == 2) data.group_loss_scale = 0.8;
    const std::unique_ptr<ceres::CostFunction> dynamics(DynamicsResidual::Create(std::move(data)));
    std::vector<double> mix(8);
    for (double& value : mix) value = push(random);
    const std::vector<double*> blocks = {before.data(), previous.data(), current.data(), mix.data()};
    worst = std::max(worst, WorstJacobianError(*dynamics, blocks));
    const std::unique_ptr<ceres::CostFunction> slip(NoSlipResidual::Create(&DefaultBody(), HeelContacts(previous), 100.0));
    worst = std::max(worst, WorstJacobianError(*slip, {previous.data(), current.data()}));
    // The same check sees a Jacobian that is 1 % wrong in one column.
    const SkewedJacobian skewed(dynamics.get());
    worst_skewed = std::min(worst_skewed, WorstJacobianError(skewed, blocks));
  }
  std::printf("physics residuals: max error of autodiff Jacobians vs central differences %.3g of the largest entry "
              "(a 1 %% skewed column: %.3g)\n", worst, worst_skewed);
  // Central differences with a 1e-6 step carry about 1e-9 of error here (truncation and
  // round-off of the dt² in the accelerations); a wrong derivative shows as 1e-4 and more.
  EXPECT_LT(worst, 1e-6);
  EXPECT_GT(worst_skewed, 1e-4);
}

// The prior alone pulls a disturbed frame back: a standing body is advanced for three frames,
// then the next frame starts 3 cm low and 2 cm aside; root residual (it would have to be
// falling), torque smoothness and no-slip bring it back.
TEST(PhysicsPriorTest, PriorAloneRestoresADisturbedStandingFrame) {
  PhysicsOptions options;
  PhysicsPrior prior(DefaultModel(), DefaultRig(), BodyShape::Mean(DefaultModel()), options, kUp, kFps);
  const Eigen::VectorXd q = Standing();
  ceres::Problem early;
  Eigen::VectorXd current = q;
  EXPECT_FALSE(prior.AddResiduals(&early, current.data())) << "no window yet";
  for (int i = 0; i < 3; ++i) prior.Advance(q);
  ASSERT_TRUE(prior.LatestContacts().has_value());
  EXPECT_TRUE(prior.LatestContacts()->parts.at("LeftFoot"));
  EXPECT_TRUE(prior.LatestContacts()->parts.at("RightFoot"));
  current = q;
  current[2] -= 0.03;
  current[0] += 0.02;
  ceres::Problem problem;
  ASSERT_TRUE(prior.AddResiduals(&problem, current.data()));
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.max_num_iterations = 50;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  const double error_m = (current.head<3>() - q.head<3>()).norm();
  std::printf("disturbed by %.1f mm, after the physics terms alone %.2f mm (%s)\n", 1000 * std::hypot(0.03, 0.02),
              1000 * error_m, summary.BriefReport().c_str());
  EXPECT_LT(error_m, 0.1 * std::hypot(0.03, 0.02));
}

}  // namespace
}  // namespace mocap
