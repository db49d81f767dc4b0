#include "tracking/pose_fitter.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <utility>

#include <ceres/ceres.h>

#include "core/worker_pool.h"
#include "model/skinning.h"
#include "tracking/prior_residual.h"
#include "tracking/silhouette_terms.h"

namespace mocap {
namespace {

using Matrix34 = Eigen::Matrix<double, 3, 4>;

// Builds the frame's problem over `parameters` (not owned).
std::unique_ptr<ceres::Problem> BuildProblem(const PoseFitter& fitter, const std::vector<const SilhouetteView*>& views,
                                             const TrackerOptions& options, const Eigen::VectorXd& prior,
                                             double prior_scale, double coverage_loss_px, double* parameters) {
  const int n = fitter.GetRig().NumParameters();
  Eigen::Matrix3Xd normals;
  const Eigen::Matrix3Xd points = fitter.ModelPoints(Eigen::Map<const Eigen::VectorXd>(parameters, n), &normals);
  auto problem = std::make_unique<ceres::Problem>();
  if (!views.empty() && (options.inside_weight > 0 || options.coverage_weight > 0)) {
    problem->AddResidualBlock(
        MakeSilhouetteCost([&fitter](const double* p, Eigen::Matrix3Xd* points_out,
                                     Eigen::MatrixXd* jacobian) { fitter.PointsAndJacobian(p, points_out, jacobian); },
                           {n}, views, points, normals, options, coverage_loss_px),
        nullptr, parameters);
  }
  if (prior_scale > 0 && prior.size() == n) {
    Eigen::VectorXd weights = Eigen::VectorXd::Constant(n, prior_scale * options.prior_rotation_weight);
    weights.head<3>().setConstant(prior_scale * options.prior_translation_weight);
    problem->AddResidualBlock(new PriorResidual(prior, weights), nullptr, parameters);
  }
  if (problem->NumResidualBlocks() == 0) return problem;
  if (ceres::CostFunction* joint_prior = NewJointPrior(fitter.GetRig(), options)) {
    problem->AddResidualBlock(joint_prior, nullptr, parameters);
  }
  Eigen::VectorXd lower, upper;
  fitter.GetRig().Bounds(&lower, &upper);
  for (int i = 0; i < n; ++i) {
    if (std::isfinite(lower[i])) problem->SetParameterLowerBound(parameters, i, lower[i]);
    if (std::isfinite(upper[i])) problem->SetParameterUpperBound(parameters, i, upper[i]);
  }
  return problem;
}

}  // namespace

ceres::CostFunction* NewJointPrior(const Rig& rig, const TrackerOptions& options) {
  Eigen::VectorXd weights = Eigen::VectorXd::Zero(rig.NumParameters());
  for (int index : rig.TwistParameters()) weights[index] = options.twist_prior_weight;
  for (int index : rig.BendParameters()) weights[index] = options.bend_prior_weight;
  if (!(weights.maxCoeff() > 0)) return nullptr;
  return new PriorResidual(rig.NeutralParameters(), weights);
}

std::vector<int> SpreadVertices(const BodyModel& model, int count, int per_bone) {
  const Eigen::Matrix3Xd& vertices = model.Data().mean_vertices_m;
  const int n = static_cast<int>(vertices.cols());
  std::vector<int> picked;
  if (count <= 0 || n == 0) return picked;
  Eigen::ArrayXd nearest = Eigen::ArrayXd::Constant(n, std::numeric_limits<double>::infinity());
  const auto pick = [&](int v) {
    picked.push_back(v);
    nearest = nearest.min((vertices.colwise() - vertices.col(v)).colwise().squaredNorm().transpose().array());
  };
  // Each bone's share first, over the vertices it moves most (smaller when the bones' shares
  // would come to more than `count`).
  if (per_bone > 0) {
    std::vector<std::vector<int>> by_bone(model.NumBones());
    for (int v = 0; v < n; ++v) by_bone[model.MainBones()[v]].push_back(v);
    const int owners = static_cast<int>(
        std::count_if(by_bone.begin(), by_bone.end(), [](const std::vector<int>& own) { return !own.empty(); }));
    per_bone = std::min(per_bone, count / std::max(1, owners));
    for (const std::vector<int>& own : by_bone) {
      for (int k = 0; k < per_bone && k < static_cast<int>(own.size()); ++k) {
        int farthest = own.front();
        for (int v : own) if (nearest[v] > nearest[farthest]) farthest = v;
        if (!(nearest[farthest] > 0)) break;
        pick(farthest);
      }
    }
  }
  int next = 0;
  nearest.maxCoeff(&next);
  while (static_cast<int>(picked.size()) < std::min(count, n) && nearest[next] > 0) {
    pick(next);
    nearest.maxCoeff(&next);
  }
  std::sort(picked.begin(), picked.end());
  return picked;
}

PoseFitter::PoseFitter(const BodyModel& model, const Rig& rig, const BodyShape& shape, const TrackerOptions& options)
    : PoseFitter(model, rig, shape, options, SpreadVertices(model, options.model_points, options.model_points_per_bone)) {}

PoseFitter::PoseFitter(const BodyModel& model, const Rig& rig, const BodyShape& shape, const TrackerOptions& options,
                       const std::vector<int>& point_vertices)
    : model_(model), rig_(rig), shape_(shape), options_(options) {
  shape_.CheckFor(model);
  rest_.resize(model.NumBones());
  RestSkeleton(model, shape_.bone_lengths_m.data(), rest_.data());
  point_vertices_ = point_vertices;
  // Points moved by the same bones side by side: they share their Jacobian's non-zero columns,
  // which the silhouette block's normal equations sum over once per run of such points.
  const BodyModelData& data = model.Data();
  std::vector<std::pair<std::vector<int>, int>> by_bones;
  for (int v : point_vertices_) {
    std::vector<int> bones(data.weight_bones.begin() + data.weight_offsets[v], data.weight_bones.begin() + data.weight_offsets[v + 1]);
    std::sort(bones.begin(), bones.end());
    by_bones.emplace_back(std::move(bones), v);
  }
  std::sort(by_bones.begin(), by_bones.end());
  for (size_t i = 0; i < by_bones.size(); ++i) point_vertices_[i] = by_bones[i].second;
  // The template of every vertex (for normals), then the sampled ones.
  Eigen::Matrix3Xd template_m(3, model.NumVertices());
  for (int v = 0; v < model.NumVertices(); ++v) {
    template_m.col(v) = TemplateVertex(model, v, shape_.bone_lengths_m.data(), shape_.shape.data());
  }
  Eigen::Matrix3Xd vertex_normals = Eigen::Matrix3Xd::Zero(3, model.NumVertices());
  for (const std::vector<int>& face : model.Data().faces) {
    for (size_t k = 1; k + 1 < face.size(); ++k) {
      const Eigen::Vector3d a = template_m.col(face[0]), b = template_m.col(face[k]), c = template_m.col(face[k + 1]);
      const Eigen::Vector3d area_normal = (b - a).cross(c - a);
      for (int v : {face[0], face[k], face[k + 1]}) vertex_normals.col(v) += area_normal;
    }
  }
  point_templates_.resize(3, static_cast<Eigen::Index>(point_vertices_.size()));
  point_normals_.resize(3, static_cast<Eigen::Index>(point_vertices_.size()));
  for (size_t i = 0; i < point_vertices_.size(); ++i) {
    const Eigen::Index column = static_cast<Eigen::Index>(i);
    point_templates_.col(column) = template_m.col(point_vertices_[i]);
    const Eigen::Vector3d normal = vertex_normals.col(point_vertices_[i]);
    point_normals_.col(column) = normal.norm() > 0 ? Eigen::Vector3d(normal.normalized()) : Eigen::Vector3d::UnitZ();
  }
  // The rotation parameters (the root's, then each joint's) and, per bone, those that move it:
  // the root's and those of the joints from the root down to the bone itself.
  const KinematicTree& tree = model.Tree();
  for (int c = 0; c < 3; ++c) rotation_parameters_.push_back({3 + c, tree.Root(), c});
  for (int bone = 0; bone < model.NumBones(); ++bone) {
    const int offset = rig.ParameterOffset(bone);
    if (offset < 0 || bone == tree.Root()) continue;  // the kinematics ignore the root's own entry
    if (rig.Joint(bone).type == JointType::kBall) {
      for (int c = 0; c < 3; ++c) rotation_parameters_.push_back({offset + c, bone, c});
    } else {
      rotation_parameters_.push_back({offset, bone, -1});
    }
  }
  // Per bone, the rotation parameters that move it; per point, those that move any of its bones.
  std::vector<std::vector<int>> movers(model.NumBones());
  for (int bone = 0; bone < model.NumBones(); ++bone) {
    for (size_t r = 0; r < rotation_parameters_.size(); ++r) {
      for (int above = bone; above >= 0; above = tree.Parent(above)) {
        if (above == rotation_parameters_[r].bone) {
          movers[bone].push_back(static_cast<int>(r));
          break;
        }
      }
    }
  }
  if (model.MaxWeightsPerVertex() > 64) {
    throw std::invalid_argument("PoseFitter: more than 64 skinning weights on a vertex");
  }
  mover_offsets_.push_back(0);
  for (int vertex : point_vertices_) {
    const int begin = data.weight_offsets[vertex], end = data.weight_offsets[vertex + 1];
    double total = 0;
    for (int w = begin; w < end; ++w) total += data.weight_values[w];
    point_weights_.push_back(total);
    std::vector<PointMover> point(rotation_parameters_.size(), PointMover{-1, 0, 0.0, false});
    for (int w = begin; w < end; ++w) {
      for (int r : movers[data.weight_bones[w]]) {
        point[r].parameter = r;
        point[r].entries |= uint64_t{1} << (w - begin);
        point[r].weight += data.weight_values[w];
      }
    }
    const uint64_t all = end - begin == 64 ? ~uint64_t{0} : (uint64_t{1} << (end - begin)) - 1;
    for (PointMover& mover : point) {
      if (mover.parameter < 0) continue;
      mover.whole = mover.entries == all;
      if (mover.whole) mover.weight = total;
      point_movers_.push_back(mover);
    }
    mover_offsets_.push_back(static_cast<int>(point_movers_.size()));
  }
}

void PoseFitter::SkinningTransformsAt(const double* parameters, Matrix34* transforms,
                                      std::vector<RigidTransformd>* world_from_bone_out,
                                      std::vector<double>* rotations_out) const {
  const int num_bones = model_.NumBones();
  double root_translation[3], root_rotation[3];
  std::vector<double> rotations(3 * num_bones);
  rig_.ExpandParameters(parameters, root_translation, root_rotation, rotations.data());
  std::vector<RigidTransformd> world_from_bone(num_bones);
  ForwardKinematics(model_, rest_.data(), root_translation, root_rotation, rotations.data(), world_from_bone.data());
  SkinningTransforms(model_, rest_.data(), world_from_bone.data(), transforms);
  if (world_from_bone_out != nullptr) *world_from_bone_out = std::move(world_from_bone);
  if (rotations_out != nullptr) {
    // The root's entry of the expanded rotations is ignored by the kinematics; it carries the
    // root rotation here.
    std::copy_n(root_rotation, 3, rotations.begin() + 3 * model_.Tree().Root());
    *rotations_out = std::move(rotations);
  }
}

namespace {

// The left Jacobian of SO(3) at axis-angle θ: d exp(θ) = (J dθ)^ exp(θ).
Eigen::Matrix3d LeftJacobian(const Eigen::Vector3d& theta) {
  const double angle = theta.norm();
  Eigen::Matrix3d hat;
  hat << 0, -theta.z(), theta.y(), theta.z(), 0, -theta.x(), -theta.y(), theta.x(), 0;
  if (angle < 1e-6) return Eigen::Matrix3d::Identity() + 0.5 * hat + hat * hat / 6.0;
  const double angle2 = angle * angle;
  return Eigen::Matrix3d::Identity() + (1 - std::cos(angle)) / angle2 * hat + (angle - std::sin(angle)) / (angle2 * angle) * hat * hat;
}

}  // namespace

void PoseFitter::PointsAndJacobian(const double* parameters, Eigen::Matrix3Xd* points, Eigen::MatrixXd* jacobian) const {
  const int num_bones = model_.NumBones();
  const int n = rig_.NumParameters();
  const BodyModelData& data = model_.Data();
  const Eigen::Index num_points = point_templates_.cols();
  std::vector<Matrix34> transforms(num_bones);
  std::vector<RigidTransformd> world_from_bone;
  std::vector<double> rotations;
  SkinningTransformsAt(parameters, transforms.data(), jacobian != nullptr ? &world_from_bone : nullptr,
                       jacobian != nullptr ? &rotations : nullptr);
  points->resize(3, num_points);
  // The points in two halves on the shared worker pool: each point's values and Jacobian rows
  // are its own, so the result does not depend on the thread count.
  constexpr int kPieces = 2;
  const auto piece_points = [num_points](int piece) { return EvenShare(static_cast<int>(num_points), piece, kPieces); };
  if (jacobian == nullptr) {
    WorkerPool::Shared().Run(kPieces, options_.threads, [&](int piece) {
      const auto [first, last] = piece_points(piece);
      for (Eigen::Index i = first; i < last; ++i) {
        points->col(i) = SkinVertex(model_, point_vertices_[i], Eigen::Vector3d(point_templates_.col(i)), transforms.data());
      }
    });
    return;
  }
  // A rotation parameter of joint j turns every bone below j about j's origin c_j with angular
  // velocity ω (world): d y = ω × (y − c_j) for a point y moved by such a bone. With the joint
  // frame G_j = rot(W_j) R_jᵀ (the parent's frame and the rest offset), ω = G_j J(θ_j) e for a
  // ball's component e and ω = G_j a for a hinge about a (J: the left Jacobian of exp).
  const int root = model_.Tree().Root();
  std::vector<Eigen::Vector3d> omega(rotation_parameters_.size()), centre(rotation_parameters_.size());
  for (size_t r = 0; r < rotation_parameters_.size(); ++r) {
    const RotationParameter& parameter = rotation_parameters_[r];
    const Eigen::Vector3d theta = Eigen::Map<const Eigen::Vector3d>(rotations.data() + 3 * parameter.bone);
    const Eigen::Vector3d local = parameter.component < 0 ? rig_.Joint(parameter.bone).hinge_axis
                                                          : Eigen::Vector3d(LeftJacobian(theta).col(parameter.component));
    if (parameter.bone == root) {
      omega[r] = local;  // the root turns in the world frame about world_from_model's origin
      centre[r] = (world_from_bone[root] * rest_[root].Inverse()).translation;
    } else {
      const RigidTransformd& joint = world_from_bone[parameter.bone];
      omega[r] = joint.rotation * (AxisAngleToQuaternion(theta).conjugate() * local);
      centre[r] = joint.translation;
    }
  }
  jacobian->resize(3 * num_points, n);
  WorkerPool::Shared().Run(kPieces, options_.threads, [&](int piece) {
    const auto [first, last] = piece_points(piece);
    jacobian->middleRows(3 * first, 3 * (last - first)).setZero();
    std::vector<Eigen::Vector3d> moved(model_.MaxWeightsPerVertex());
    for (Eigen::Index i = first; i < last; ++i) {
      points->col(i) = SkinVertex(model_, point_vertices_[i], Eigen::Vector3d(point_templates_.col(i)), transforms.data());
      const int vertex = point_vertices_[i];
      const int begin = data.weight_offsets[vertex], end = data.weight_offsets[vertex + 1];
      const Eigen::Vector3d point = points->col(i);
      bool have_moved = false;
      auto rows = jacobian->middleRows<3>(3 * i);
      rows.leftCols<3>().diagonal().setConstant(point_weights_[i]);  // the root translation
      // Through every entry, the point turns as a whole: ω × (y − w c); through some, only the
      // part those entries carry: ω × (Σ_k w_k y_k − w c).
      for (int m = mover_offsets_[i]; m < mover_offsets_[i + 1]; ++m) {
        const PointMover& mover = point_movers_[m];
        Eigen::Vector3d carried = point;
        if (!mover.whole) {
          if (!have_moved) {
            const Eigen::Vector4d homogeneous = point_templates_.col(i).homogeneous();
            for (int w = begin; w < end; ++w) moved[w - begin] = transforms[data.weight_bones[w]] * homogeneous;
            have_moved = true;
          }
          carried.setZero();
          for (int w = begin; w < end; ++w) {
            if ((mover.entries >> (w - begin)) & 1) carried += static_cast<double>(data.weight_values[w]) * moved[w - begin];
          }
        }
        const int r = mover.parameter;
        rows.col(rotation_parameters_[r].parameter) = omega[r].cross(carried - mover.weight * centre[r]);
      }
    }
  });
}

Eigen::Matrix3Xd PoseFitter::ModelPoints(const Eigen::VectorXd& parameters, Eigen::Matrix3Xd* normals) const {
  Eigen::Matrix3Xd points;
  PointsAndJacobian(parameters.data(), &points, nullptr);
  if (normals != nullptr) {
    std::vector<Matrix34> transforms(model_.NumBones());
    SkinningTransformsAt(parameters.data(), transforms.data(), nullptr, nullptr);
    const BodyModelData& data = model_.Data();
    normals->resize(3, points.cols());
    for (Eigen::Index i = 0; i < points.cols(); ++i) {
      Eigen::Matrix3d blended = Eigen::Matrix3d::Zero();
      const int vertex = point_vertices_[i];
      for (int w = data.weight_offsets[vertex]; w < data.weight_offsets[vertex + 1]; ++w) {
        blended += static_cast<double>(data.weight_values[w]) * transforms[data.weight_bones[w]].leftCols<3>();
      }
      normals->col(i) = (blended * point_normals_.col(i)).normalized();
    }
  }
  return points;
}

double PoseFitter::Cost(const std::vector<const SilhouetteView*>& views, const Eigen::VectorXd& parameters,
                        Eigen::VectorXd* gradient, const Eigen::VectorXd* correspondences_at) const {
  Eigen::VectorXd copy = correspondences_at != nullptr ? *correspondences_at : parameters;
  const std::unique_ptr<ceres::Problem> problem = BuildProblem(*this, views, options_, Eigen::VectorXd(), 0.0, options_.coverage_loss_px, copy.data());
  copy = parameters;  // the problem reads its parameter block from here
  double cost = 0;
  std::vector<double> values;
  problem->Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, gradient != nullptr ? &values : nullptr, nullptr);
  if (gradient != nullptr) *gradient = Eigen::Map<const Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size()));
  return cost;
}

PoseFitResult PoseFitter::Fit(const std::vector<const SilhouetteView*>& views, const Eigen::VectorXd& start,
                              const Eigen::VectorXd& prior, double prior_scale, int max_iterations,
                              const ExtraResiduals& extra) const {
  Eigen::VectorXd lower, upper;
  rig_.Bounds(&lower, &upper);
  PoseFitResult result;
  result.parameters = start.cwiseMax(lower).cwiseMin(upper);
  double trust_region_radius = options_.trust_region_radius;
  for (int round = 0; round < options_.correspondence_rounds; ++round) {
    // Coarse to fine: the first half of the rounds with the wide coverage loss, which still pulls
    // limbs far from their silhouette, the rest with the narrow one, which ignores outliers.
    const double coverage_loss_px =
        2 * round < options_.correspondence_rounds ? options_.coverage_loss_coarse_px : options_.coverage_loss_px;
    const std::unique_ptr<ceres::Problem> problem =
        BuildProblem(*this, views, options_, prior, prior_scale, coverage_loss_px, result.parameters.data());
    if (problem->NumResidualBlocks() == 0) break;
    if (extra) extra(problem.get(), result.parameters.data());
    ceres::Solver::Options solver;
    solver.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
    solver.max_num_iterations = max_iterations;
    solver.num_threads = 1;
    solver.logging_type = ceres::SILENT;
    solver.function_tolerance = 1e-5;
    solver.initial_trust_region_radius = trust_region_radius;
    if (!options_.bounds_line_search) solver.max_num_line_search_step_size_iterations = 0;
    ceres::Solver::Summary summary;
    ceres::Solve(solver, problem.get(), &summary);
    result.cost = summary.final_cost;
    result.iterations += static_cast<int>(summary.iterations.size()) - 1;
    for (size_t i = 1; i < summary.iterations.size(); ++i) result.rejected_steps += !summary.iterations[i].step_is_successful;
    result.converged = summary.termination_type == ceres::CONVERGENCE;
    if (!summary.iterations.empty()) trust_region_radius = summary.iterations.back().trust_region_radius;
  }
  return result;
}

}  // namespace mocap
