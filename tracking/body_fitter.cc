#include "tracking/body_fitter.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include <ceres/ceres.h>

#include "core/parallel.h"
#include "core/rigid_transform.h"
#include "model/skinning.h"
#include "tracking/pose_fitter.h"
#include "tracking/prior_residual.h"
#include "tracking/silhouette_terms.h"

namespace mocap {
namespace {

using Matrix34 = Eigen::Matrix<double, 3, 4>;

// The bone's mirror twin's name: Left… ↔ Right…, L… ↔ R… (LHipJoint, LThumb); "" for none.
std::string MirrorName(const std::string& name) {
  if (name.rfind("Left", 0) == 0) return "Right" + name.substr(4);
  if (name.rfind("Right", 0) == 0) return "Left" + name.substr(5);
  if (name.size() > 1 && name[0] == 'L' && std::isupper(static_cast<unsigned char>(name[1]))) return "R" + name.substr(1);
  if (name.size() > 1 && name[0] == 'R' && std::isupper(static_cast<unsigned char>(name[1]))) return "L" + name.substr(1);
  return "";
}

// Expands the body vector into per-bone lengths and β.
void ExpandBody(const BodyModel& model, const std::vector<std::vector<int>>& groups, const double* body,
                Eigen::VectorXd* lengths, Eigen::VectorXd* shape) {
  lengths->resize(model.NumBones());
  for (size_t g = 0; g < groups.size(); ++g) {
    for (int bone : groups[g]) (*lengths)[bone] = body[g];
  }
  *shape = Eigen::Map<const Eigen::VectorXd>(body + groups.size(), model.NumShapeComponents());
}

void BodyPoints(const BodyModel& model, const Rig& rig, const std::vector<std::vector<int>>& groups,
                const std::vector<int>& vertices, const Eigen::VectorXd& parameters, const double* body,
                Eigen::Matrix3Xd* points) {
  const int num_bones = model.NumBones();
  Eigen::VectorXd lengths, shape;
  ExpandBody(model, groups, body, &lengths, &shape);
  std::vector<RigidTransformd> rest(num_bones), posed(num_bones);
  std::vector<Matrix34> transforms(num_bones);
  RestSkeleton(model, lengths.data(), rest.data());
  double root_translation[3], root_rotation[3];
  std::vector<double> rotations(3 * num_bones);
  rig.ExpandParameters(parameters.data(), root_translation, root_rotation, rotations.data());
  ForwardKinematics(model, rest.data(), root_translation, root_rotation, rotations.data(), posed.data());
  SkinningTransforms(model, rest.data(), posed.data(), transforms.data());
  points->resize(3, static_cast<Eigen::Index>(vertices.size()));
  for (size_t i = 0; i < vertices.size(); ++i) {
    const Eigen::Vector3d template_vertex = TemplateVertex(model, vertices[i], lengths.data(), shape.data());
    points->col(static_cast<Eigen::Index>(i)) = SkinVertex(model, vertices[i], template_vertex, transforms.data());
  }
}

// Neighbouring bones change together: r = w (ℓ_g/ℓ0_g − ℓ_p/ℓ0_p) for each group g and the group
// p of its parent bone. Silhouettes see a limb's whole length far better than where along it a
// joint sits (a straight arm hides its elbow), and this keeps the split of a chain's length
// near the start's.
class ChainPriorResidual : public ceres::CostFunction {
 public:
  ChainPriorResidual(std::vector<std::pair<int, int>> links, Eigen::VectorXd start, double weight, int num_parameters)
      : links_(std::move(links)), start_(std::move(start)), weight_(weight) {
    set_num_residuals(static_cast<int>(links_.size()));
    mutable_parameter_block_sizes()->assign(1, num_parameters);
  }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const int n = parameter_block_sizes()[0];
    if (jacobians != nullptr && jacobians[0] != nullptr) std::fill(jacobians[0], jacobians[0] + links_.size() * n, 0.0);
    for (size_t k = 0; k < links_.size(); ++k) {
      const auto [group, parent] = links_[k];
      residuals[k] = weight_ * (parameters[0][group] / start_[group] - parameters[0][parent] / start_[parent]);
      if (jacobians != nullptr && jacobians[0] != nullptr) {
        jacobians[0][k * n + group] = weight_ / start_[group];
        jacobians[0][k * n + parent] = -weight_ / start_[parent];
      }
    }
    return true;
  }

 private:
  std::vector<std::pair<int, int>> links_;
  Eigen::VectorXd start_;
  double weight_;
};

// The length prior with moves along the model's length components: for group g,
// r_g = w_g (ℓ_g − ℓ̄_g − U_g c), and r_j = w_c c_j for each score, over the body block and the
// score block c (ℓ̄: the model's mean lengths, U: the components, each averaged over the group's
// bones, G x k).
class ProportionPriorResidual : public ceres::CostFunction {
 public:
  ProportionPriorResidual(Eigen::VectorXd centre, Eigen::VectorXd weights, Eigen::MatrixXd components, double score_weight,
                          int num_parameters)
      : centre_(std::move(centre)), weights_(std::move(weights)), components_(std::move(components)), score_weight_(score_weight) {
    set_num_residuals(static_cast<int>(components_.rows() + components_.cols()));
    mutable_parameter_block_sizes()->push_back(num_parameters);
    mutable_parameter_block_sizes()->push_back(static_cast<int>(components_.cols()));
  }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const Eigen::Index groups = components_.rows(), scores = components_.cols();
    const int n = parameter_block_sizes()[0];
    const Eigen::Map<const Eigen::VectorXd> body(parameters[0], groups), c(parameters[1], scores);
    Eigen::Map<Eigen::VectorXd> r(residuals, groups + scores);
    r.head(groups) = weights_.cwiseProduct(body - centre_ - components_ * c);
    r.tail(scores) = score_weight_ * c;
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> jacobian(jacobians[0], groups + scores, n);
      jacobian.setZero();
      jacobian.topLeftCorner(groups, groups).diagonal() = weights_;
    }
    if (jacobians != nullptr && jacobians[1] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> jacobian(jacobians[1], groups + scores, scores);
      jacobian.topRows(groups) = -(weights_.asDiagonal() * components_);
      jacobian.bottomRows(scores) = score_weight_ * Eigen::MatrixXd::Identity(scores, scores);
    }
    return true;
  }

 private:
  Eigen::VectorXd centre_, weights_;
  Eigen::MatrixXd components_;
  double score_weight_;
};

}  // namespace

std::vector<std::vector<int>> SymmetricLengthGroups(const BodyModel& model) {
  std::vector<std::vector<int>> groups;
  std::vector<char> grouped(model.NumBones(), 0);
  for (int bone = 0; bone < model.NumBones(); ++bone) {
    if (grouped[bone]) continue;
    std::vector<int> group = {bone};
    grouped[bone] = 1;
    const std::optional<int> twin = model.Tree().Find(MirrorName(model.Tree().Name(bone)));
    if (twin && !grouped[*twin]) {
      group.push_back(*twin);
      grouped[*twin] = 1;
    }
    groups.push_back(group);
  }
  return groups;
}

void BodyPointsAndJacobian(const BodyModel& model, const Rig& rig, const std::vector<std::vector<int>>& groups,
                           const std::vector<int>& vertices, const Eigen::VectorXd& parameters, const double* body,
                           Eigen::Matrix3Xd* points, Eigen::MatrixXd* jacobian) {
  BodyPoints(model, rig, groups, vertices, parameters, body, points);
  if (jacobian == nullptr) return;
  const int n = static_cast<int>(groups.size()) + model.NumShapeComponents();
  jacobian->resize(3 * points->cols(), n);
  std::vector<double> shifted(body, body + n);
  Eigen::Matrix3Xd plus, minus;
  for (int k = 0; k < n; ++k) {
    // Points are linear in β (any step is exact) and smooth in ℓ.
    const double step = k < static_cast<int>(groups.size()) ? 1e-6 : 1e-3;
    shifted[k] = body[k] + step;
    BodyPoints(model, rig, groups, vertices, parameters, shifted.data(), &plus);
    shifted[k] = body[k] - step;
    BodyPoints(model, rig, groups, vertices, parameters, shifted.data(), &minus);
    shifted[k] = body[k];
    const Eigen::Matrix3Xd difference = (plus - minus) / (2 * step);
    jacobian->col(k) = Eigen::Map<const Eigen::VectorXd>(difference.data(), difference.size());
  }
}

BodyFitResult FitBody(const BodyModel& model, const Rig& rig, const BodyShape& start,
                      const std::vector<BodyFitFrame>& frames, const TrackerOptions& options) {
  const std::vector<std::vector<int>> groups = SymmetricLengthGroups(model);
  const int num_groups = static_cast<int>(groups.size());
  const int n = num_groups + model.NumShapeComponents();
  Eigen::VectorXd body(n), start_body(n), prior_weights(n);
  // Priors: r = w (ℓ_g − ℓ0_g) / ℓ0_g for lengths, w β_k / σ_k for shape.
  // A per-bone length averaged over group g's bones.
  const auto group_mean = [&groups](const Eigen::VectorXd& per_bone, int g) {
    double mean = 0;
    for (int bone : groups[g]) mean += per_bone[bone] / static_cast<double>(groups[g].size());
    return mean;
  };
  for (int g = 0; g < num_groups; ++g) {
    const double mean = group_mean(start.bone_lengths_m, g);
    body[g] = start_body[g] = mean;
    prior_weights[g] = mean > 1e-6 ? options.body_length_prior_weight / mean : 0;
  }
  for (int k = 0; k < model.NumShapeComponents(); ++k) {
    body[num_groups + k] = start_body[num_groups + k] = start.shape[k];
    prior_weights[num_groups + k] = options.body_shape_prior_weight / model.Data().shape_stddev[k];
  }
  // Each group linked to its parent bone's group (lengths that start at zero are left alone).
  std::vector<int> group_of(model.NumBones());
  for (int g = 0; g < num_groups; ++g) {
    for (int bone : groups[g]) group_of[bone] = g;
  }
  std::vector<std::pair<int, int>> links;
  for (int g = 0; g < num_groups; ++g) {
    const int parent = model.Tree().Parent(groups[g][0]);
    if (parent >= 0 && start_body[g] > 1e-6 && start_body[group_of[parent]] > 1e-6) links.emplace_back(g, group_of[parent]);
  }
  // The length components per group, when the model has them: then the lengths' prior is the
  // proportion prior and the plain one holds β only.
  const int num_scores = options.body_proportion_prior_weight > 0 ? static_cast<int>(model.LengthComponents().cols()) : 0;
  Eigen::MatrixXd group_components = Eigen::MatrixXd::Zero(num_groups, num_scores);
  for (int g = 0; g < num_groups; ++g) {
    for (int bone : groups[g]) {
      group_components.row(g) += model.LengthComponents().row(bone).head(num_scores) / static_cast<double>(groups[g].size());
    }
  }
  // The prior's centre is the model's mean, not the start: the start is the mean scaled to the
  // person's size, with the mean's proportions, and a size reached along the components comes
  // with the subjects' (a tall man's legs and forearms longer, his head and lower back not as
  // much; measured on the benchmark's MakeHuman man, thigh 36 mm short with the start as centre,
  // 25 with the mean).
  Eigen::VectorXd mean_lengths(num_groups);
  for (int g = 0; g < num_groups; ++g) mean_lengths[g] = group_mean(model.MeanBoneLengths(), g);
  const Eigen::VectorXd length_weights = prior_weights.head(num_groups);
  if (num_scores > 0) prior_weights.head(num_groups).setZero();
  Eigen::VectorXd scores = Eigen::VectorXd::Zero(num_scores);
  BodyFitResult result;
  for (const BodyFitFrame& frame : frames) result.parameters.push_back(frame.parameters);
  const auto shape_of = [&](const Eigen::VectorXd& x) {
    BodyShape shape;
    ExpandBody(model, groups, x.data(), &shape.bone_lengths_m, &shape.shape);
    return shape;
  };
  const std::vector<int> point_vertices = SpreadVertices(model, options.model_points, options.model_points_per_bone);
  // Each frame's pose with the given body (the frames independently, on all threads).
  const auto fit_poses = [&](const Eigen::VectorXd& x) {
    const PoseFitter refitted(model, rig, shape_of(x), options, point_vertices);
    std::vector<PoseFitResult> fits(frames.size());
    ParallelFor(static_cast<int>(frames.size()), options.threads, [&](int f) {
      fits[f] = refitted.Fit(frames[f].views, result.parameters[f], result.parameters[f], 0.0, options.max_iterations);
    });
    result.cost = 0;
    for (size_t f = 0; f < frames.size(); ++f) {
      result.parameters[f] = fits[f].parameters;
      result.cost += fits[f].cost;
      result.iterations += fits[f].iterations;
    }
  };
  fit_poses(body);
  Eigen::VectorXd lower, upper;
  rig.Bounds(&lower, &upper);
  const int num_pose = rig.NumParameters();
  // Coverage across the outline only: the 2-D offset to the nearest sampled model point pulls
  // towards wherever the sparse points lie and, measured on the test body, held every length at
  // its start; the window's poses keep the body from sliding along the outline.
  TrackerOptions joint_options = options;
  joint_options.coverage_along_normal = true;
  for (int round = 0; round < options.body_rounds; ++round) {
    // Joint step: the body and every frame's pose together (a longer leg needs a higher root at
    // once; alternating the two would crawl along that valley). Correspondences are refreshed
    // once in between.
    for (int refresh = 0; refresh < 2; ++refresh) {
      const PoseFitter current(model, rig, shape_of(body), options, point_vertices);
      ceres::Problem problem;
      for (size_t f = 0; f < frames.size(); ++f) {
        if (frames[f].views.empty()) continue;
        double* pose = result.parameters[f].data();
        Eigen::Matrix3Xd normals;
        const Eigen::Matrix3Xd points = current.ModelPoints(result.parameters[f], &normals);
        // Points of [pose, body]: the pose part through a fitter of that body (its analytic pose
        // Jacobian), the body part by BodyPointsAndJacobian.
        auto function = [&model, &rig, &groups, &options, &shape_of, &point_vertices, num_pose, n](
                            const double* x, Eigen::Matrix3Xd* points_out, Eigen::MatrixXd* jacobian) {
          const Eigen::VectorXd body_x = Eigen::Map<const Eigen::VectorXd>(x + num_pose, n);
          const PoseFitter fitter(model, rig, shape_of(body_x), options, point_vertices);
          Eigen::MatrixXd pose_jacobian, body_jacobian;
          fitter.PointsAndJacobian(x, points_out, jacobian != nullptr ? &pose_jacobian : nullptr);
          if (jacobian == nullptr) return;
          Eigen::Matrix3Xd unused;
          BodyPointsAndJacobian(model, rig, groups, fitter.PointVertices(), Eigen::Map<const Eigen::VectorXd>(x, num_pose),
                                x + num_pose, &unused, &body_jacobian);
          jacobian->resize(pose_jacobian.rows(), num_pose + n);
          *jacobian << pose_jacobian, body_jacobian;
        };
        problem.AddResidualBlock(MakeSilhouetteCost(function, {num_pose, n}, frames[f].views, points, normals,
                                                    joint_options, options.coverage_loss_px),
                                 nullptr, pose, body.data());
        if (ceres::CostFunction* joint_prior = NewJointPrior(rig, options)) {
          problem.AddResidualBlock(joint_prior, nullptr, pose);
        }
        for (int i = 0; i < num_pose; ++i) {
          if (std::isfinite(lower[i])) problem.SetParameterLowerBound(pose, i, lower[i]);
          if (std::isfinite(upper[i])) problem.SetParameterUpperBound(pose, i, upper[i]);
        }
      }
      if (problem.NumResidualBlocks() == 0) break;
      problem.AddResidualBlock(new PriorResidual(start_body, prior_weights), nullptr, body.data());
      if (num_scores > 0) {
        problem.AddResidualBlock(new ProportionPriorResidual(mean_lengths, length_weights, group_components,
                                                             options.body_proportion_prior_weight, n),
                                 nullptr, body.data(), scores.data());
      }
      if (options.body_chain_prior_weight > 0 && !links.empty()) {
        problem.AddResidualBlock(new ChainPriorResidual(links, start_body, options.body_chain_prior_weight, n), nullptr,
                                 body.data());
      }
      for (int g = 0; g < num_groups; ++g) problem.SetParameterLowerBound(body.data(), g, 0.5 * start_body[g]);
      ceres::Solver::Options solver;
      // The poses eliminated first (each touches only its own frame and the body).
      solver.linear_solver_type = ceres::DENSE_SCHUR;
      solver.max_num_iterations = options.max_iterations;
      solver.logging_type = ceres::SILENT;
      solver.function_tolerance = 1e-6;
      if (!options.bounds_line_search) solver.max_num_line_search_step_size_iterations = 0;
      ceres::Solver::Summary summary;
      ceres::Solve(solver, &problem, &summary);
      result.iterations += static_cast<int>(summary.iterations.size()) - 1;
    }
  }
  fit_poses(body);
  result.shape = shape_of(body);
  return result;
}

}  // namespace mocap
