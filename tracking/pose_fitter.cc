#include "tracking/pose_fitter.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>

#include <ceres/ceres.h>
#include <ceres/jet.h>

#include "model/skinning.h"

namespace mocap {
namespace {

using Matrix34 = Eigen::Matrix<double, 3, 4>;

// The points and their Jacobian at the parameter vector Ceres last asked about, shared by every
// residual block of a problem.
class PointCache {
 public:
  PointCache(const PoseFitter& fitter, int num_parameters) : fitter_(fitter), parameters_(num_parameters) {}

  void Update(const double* parameters, bool need_jacobian) {
    const size_t bytes = sizeof(double) * static_cast<size_t>(parameters_.size());
    const bool same = valid_ && std::memcmp(parameters, parameters_.data(), bytes) == 0;
    if (same && (has_jacobian_ || !need_jacobian)) return;
    std::memcpy(parameters_.data(), parameters, bytes);
    fitter_.PointsAndJacobian(parameters, &points_, need_jacobian ? &jacobian_ : nullptr);
    valid_ = true;
    has_jacobian_ = need_jacobian;
  }
  const Eigen::Matrix3Xd& Points() const { return points_; }
  const Eigen::MatrixXd& Jacobian() const { return jacobian_; }
  int NumParameters() const { return static_cast<int>(parameters_.size()); }

 private:
  const PoseFitter& fitter_;
  Eigen::VectorXd parameters_;
  bool valid_ = false;
  bool has_jacobian_ = false;
  Eigen::Matrix3Xd points_;
  Eigen::MatrixXd jacobian_;
};

// Pixel of a world point and d pixel / d point (2 x 3).
Eigen::Vector2d ProjectWithJacobian(const Camera& camera, const Eigen::Vector3d& point, Eigen::Matrix<double, 2, 3>* jacobian) {
  using Jet3 = ceres::Jet<double, 3>;
  const Eigen::Vector3d in_camera = camera.cam_from_world * point;
  if (in_camera.z() <= 1e-3) {
    if (jacobian != nullptr) jacobian->setZero();
    return Eigen::Vector2d(-1e4, -1e4);
  }
  const Vector3<Jet3> jet(Jet3(in_camera.x(), 0), Jet3(in_camera.y(), 1), Jet3(in_camera.z(), 2));
  const Eigen::Matrix<Jet3, 2, 1> pixel = ProjectToImage(camera.intrinsics, jet);
  if (jacobian != nullptr) {
    Eigen::Matrix<double, 2, 3> d_pixel_d_camera;
    d_pixel_d_camera.row(0) = pixel[0].v.transpose();
    d_pixel_d_camera.row(1) = pixel[1].v.transpose();
    *jacobian = d_pixel_d_camera * camera.cam_from_world.rotation.toRotationMatrix();
  }
  return Eigen::Vector2d(pixel[0].a, pixel[1].a);
}

// A residual of one sampled model point seen in one view; derived classes turn its pixel (and
// d pixel / d parameters) into residuals.
class ProjectedPointResidual : public ceres::CostFunction {
 public:
  ProjectedPointResidual(std::shared_ptr<PointCache> cache, const SilhouetteView* view, int point, double weight,
                         int num_residuals)
      : cache_(std::move(cache)), view_(view), point_(point), weight_(weight) {
    set_num_residuals(num_residuals);
    mutable_parameter_block_sizes()->push_back(cache_->NumParameters());
  }

 protected:
  // The point's pixel; with `d_pixel` not null, its derivative (2 x n) too.
  Eigen::Vector2d Pixel(const double* parameters, Eigen::Matrix<double, 2, Eigen::Dynamic>* d_pixel) const {
    cache_->Update(parameters, d_pixel != nullptr);
    Eigen::Matrix<double, 2, 3> d_pixel_d_point;
    const Eigen::Vector2d pixel =
        ProjectWithJacobian(view_->GetCamera(), cache_->Points().col(point_), d_pixel != nullptr ? &d_pixel_d_point : nullptr);
    if (d_pixel != nullptr) *d_pixel = d_pixel_d_point * cache_->Jacobian().middleRows(3 * point_, 3);
    return pixel;
  }
  int NumParameters() const { return cache_->NumParameters(); }

  std::shared_ptr<PointCache> cache_;
  const SilhouetteView* view_;
  int point_;
  double weight_;
};

// A model point must project inside the silhouette: r = outside distance (px).
class InsideResidual : public ProjectedPointResidual {
 public:
  InsideResidual(std::shared_ptr<PointCache> cache, const SilhouetteView* view, int point, double weight)
      : ProjectedPointResidual(std::move(cache), view, point, weight, 1) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const bool need = jacobians != nullptr && jacobians[0] != nullptr;
    Eigen::Matrix<double, 2, Eigen::Dynamic> d_pixel;
    const Eigen::Vector2d pixel = Pixel(parameters[0], need ? &d_pixel : nullptr);
    double dx = 0, dy = 0;
    residuals[0] = weight_ * view_->OutsideDistance(pixel.x(), pixel.y(), &dx, &dy);
    if (need) Eigen::Map<Eigen::RowVectorXd>(jacobians[0], NumParameters()) = weight_ * (Eigen::RowVector2d(dx, dy) * d_pixel);
    return true;
  }
};

// A silhouette contour sample must be reached by its model point: r = projection − sample (px).
class CoverageResidual : public ProjectedPointResidual {
 public:
  CoverageResidual(std::shared_ptr<PointCache> cache, const SilhouetteView* view, int point,
                   const Eigen::Vector2d& sample, double weight)
      : ProjectedPointResidual(std::move(cache), view, point, weight, 2), sample_(sample) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const bool need = jacobians != nullptr && jacobians[0] != nullptr;
    Eigen::Matrix<double, 2, Eigen::Dynamic> d_pixel;
    const Eigen::Vector2d pixel = Pixel(parameters[0], need ? &d_pixel : nullptr);
    residuals[0] = weight_ * (pixel.x() - sample_.x());
    residuals[1] = weight_ * (pixel.y() - sample_.y());
    if (need) {
      Eigen::Map<Eigen::Matrix<double, 2, Eigen::Dynamic, Eigen::RowMajor>>(jacobians[0], 2, NumParameters()) =
          weight_ * d_pixel;
    }
    return true;
  }

 private:
  Eigen::Vector2d sample_;
};

// The parameters stay near a prediction: r_i = w_i (p_i − prediction_i).
class PriorResidual : public ceres::CostFunction {
 public:
  PriorResidual(Eigen::VectorXd prediction, Eigen::VectorXd weights)
      : prediction_(std::move(prediction)), weights_(std::move(weights)) {
    set_num_residuals(static_cast<int>(prediction_.size()));
    mutable_parameter_block_sizes()->push_back(static_cast<int>(prediction_.size()));
  }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const Eigen::Index n = prediction_.size();
    for (Eigen::Index i = 0; i < n; ++i) residuals[i] = weights_[i] * (parameters[0][i] - prediction_[i]);
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> jacobian(jacobians[0], n, n);
      jacobian.setZero();
      jacobian.diagonal() = weights_;
    }
    return true;
  }

 private:
  Eigen::VectorXd prediction_;
  Eigen::VectorXd weights_;
};

// For each contour sample of each view, the nearest projected model point among those whose
// normal makes |cos| ≤ outline_cosine with the viewing ray (1: every point).
std::vector<std::vector<int>> Correspondences(const std::vector<const SilhouetteView*>& views,
                                              const Eigen::Matrix3Xd& points, const Eigen::Matrix3Xd& normals,
                                              double outline_cosine) {
  std::vector<std::vector<int>> result(views.size());
  for (size_t v = 0; v < views.size(); ++v) {
    const Camera& camera = views[v]->GetCamera();
    std::vector<Eigen::Vector2d> projected;
    std::vector<int> index;
    for (Eigen::Index i = 0; i < points.cols(); ++i) {
      const Eigen::Vector3d in_camera = camera.cam_from_world * Eigen::Vector3d(points.col(i));
      if (in_camera.z() <= 1e-3) continue;
      const Eigen::Vector3d normal_in_camera = camera.cam_from_world.rotation * Eigen::Vector3d(normals.col(i));
      if (std::abs(normal_in_camera.dot(in_camera.normalized())) > outline_cosine) continue;
      projected.push_back(ProjectToImage(camera.intrinsics, in_camera));
      index.push_back(static_cast<int>(i));
    }
    if (projected.empty()) continue;
    for (const Eigen::Vector2d& sample : views[v]->ContourSamples()) {
      double best = std::numeric_limits<double>::infinity();
      int best_index = 0;
      for (size_t k = 0; k < projected.size(); ++k) {
        const double distance = (projected[k] - sample).squaredNorm();
        if (distance < best) best = distance, best_index = index[k];
      }
      result[v].push_back(best_index);
    }
  }
  return result;
}

// Builds the frame's problem over `parameters` (not owned). Loss functions are shared by the
// blocks of a kind; the problem deletes each once.
std::unique_ptr<ceres::Problem> BuildProblem(const PoseFitter& fitter, const std::vector<const SilhouetteView*>& views,
                                             const TrackerOptions& options, const Eigen::VectorXd& prior,
                                             double prior_scale, double coverage_loss_px, double* parameters) {
  const int n = fitter.GetRig().NumParameters();
  auto cache = std::make_shared<PointCache>(fitter, n);
  Eigen::Matrix3Xd normals;
  const Eigen::Matrix3Xd points = fitter.ModelPoints(Eigen::Map<const Eigen::VectorXd>(parameters, n), &normals);
  const std::vector<std::vector<int>> matches = Correspondences(views, points, normals, options.coverage_outline_cosine);
  auto problem = std::make_unique<ceres::Problem>();
  ceres::LossFunction* inside_loss = new ceres::HuberLoss(options.inside_loss_px * options.inside_weight);
  ceres::LossFunction* coverage_loss = new ceres::CauchyLoss(coverage_loss_px * options.coverage_weight);
  for (size_t v = 0; v < views.size(); ++v) {
    if (options.inside_weight > 0) {
      for (Eigen::Index i = 0; i < points.cols(); ++i) {
        problem->AddResidualBlock(new InsideResidual(cache, views[v], static_cast<int>(i), options.inside_weight),
                                  inside_loss, parameters);
      }
    }
    if (options.coverage_weight > 0) {
      const std::vector<Eigen::Vector2d>& samples = views[v]->ContourSamples();
      for (size_t k = 0; k < matches[v].size(); ++k) {
        problem->AddResidualBlock(
            new CoverageResidual(cache, views[v], matches[v][k], samples[k], options.coverage_weight), coverage_loss,
            parameters);
      }
    }
  }
  if (prior_scale > 0 && prior.size() == n) {
    Eigen::VectorXd weights = Eigen::VectorXd::Constant(n, prior_scale * options.prior_rotation_weight);
    weights.head<3>().setConstant(prior_scale * options.prior_translation_weight);
    problem->AddResidualBlock(new PriorResidual(prior, weights), nullptr, parameters);
  }
  if (problem->NumResidualBlocks() == 0) {
    delete inside_loss;
    delete coverage_loss;
    return problem;
  }
  if (options.inside_weight <= 0) delete inside_loss;
  if (options.coverage_weight <= 0) delete coverage_loss;
  Eigen::VectorXd lower, upper;
  fitter.GetRig().Bounds(&lower, &upper);
  for (int i = 0; i < n; ++i) {
    if (std::isfinite(lower[i])) problem->SetParameterLowerBound(parameters, i, lower[i]);
    if (std::isfinite(upper[i])) problem->SetParameterUpperBound(parameters, i, upper[i]);
  }
  return problem;
}

}  // namespace

PoseFitter::PoseFitter(const BodyModel& model, const Rig& rig, const BodyShape& shape, const TrackerOptions& options)
    : model_(model), rig_(rig), shape_(shape), options_(options) {
  shape_.CheckFor(model);
  rest_.resize(model.NumBones());
  RestSkeleton(model, shape_.bone_lengths_m.data(), rest_.data());
  const int step = std::max(1, model.NumVertices() / options.model_points);
  for (int v = 0; v < model.NumVertices(); v += step) point_vertices_.push_back(v);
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
}

void PoseFitter::SkinningTransformsAt(const double* parameters, Matrix34* transforms) const {
  const int num_bones = model_.NumBones();
  double root_translation[3], root_rotation[3];
  std::vector<double> rotations(3 * num_bones);
  rig_.ExpandParameters(parameters, root_translation, root_rotation, rotations.data());
  std::vector<RigidTransformd> world_from_bone(num_bones);
  ForwardKinematics(model_, rest_.data(), root_translation, root_rotation, rotations.data(), world_from_bone.data());
  SkinningTransforms(model_, rest_.data(), world_from_bone.data(), transforms);
}

void PoseFitter::PointsAndJacobian(const double* parameters, Eigen::Matrix3Xd* points, Eigen::MatrixXd* jacobian) const {
  const int num_bones = model_.NumBones();
  const int n = rig_.NumParameters();
  const BodyModelData& data = model_.Data();
  const Eigen::Index num_points = point_templates_.cols();
  std::vector<Matrix34> transforms(num_bones);
  SkinningTransformsAt(parameters, transforms.data());
  points->resize(3, num_points);
  for (Eigen::Index i = 0; i < num_points; ++i) {
    points->col(i) = SkinVertex(model_, point_vertices_[i], Eigen::Vector3d(point_templates_.col(i)), transforms.data());
  }
  if (jacobian == nullptr) return;
  // d A_b / d p_k for every bone, by central differences of forward kinematics; a parameter
  // moves only the bones below its joint.
  std::vector<double> shifted(parameters, parameters + n);
  std::vector<Matrix34> plus(num_bones), minus(num_bones);
  std::vector<std::vector<Matrix34>> derivatives(n, std::vector<Matrix34>(num_bones));
  std::vector<std::vector<char>> moves(n, std::vector<char>(num_bones, 0));
  for (int k = 0; k < n; ++k) {
    const double step = 1e-6 * std::max(1.0, std::abs(parameters[k]));
    shifted[k] = parameters[k] + step;
    SkinningTransformsAt(shifted.data(), plus.data());
    shifted[k] = parameters[k] - step;
    SkinningTransformsAt(shifted.data(), minus.data());
    shifted[k] = parameters[k];
    for (int b = 0; b < num_bones; ++b) {
      derivatives[k][b] = (plus[b] - minus[b]) / (2 * step);
      moves[k][b] = derivatives[k][b].cwiseAbs().maxCoeff() > 0;
    }
  }
  jacobian->setZero(3 * num_points, n);
  for (Eigen::Index i = 0; i < num_points; ++i) {
    const int vertex = point_vertices_[i];
    const Eigen::Vector4d homogeneous = point_templates_.col(i).homogeneous();
    for (int w = data.weight_offsets[vertex]; w < data.weight_offsets[vertex + 1]; ++w) {
      const int bone = data.weight_bones[w];
      const double weight = data.weight_values[w];
      for (int k = 0; k < n; ++k) {
        if (moves[k][bone]) jacobian->block<3, 1>(3 * i, k).noalias() += weight * (derivatives[k][bone] * homogeneous);
      }
    }
  }
}

Eigen::Matrix3Xd PoseFitter::ModelPoints(const Eigen::VectorXd& parameters, Eigen::Matrix3Xd* normals) const {
  Eigen::Matrix3Xd points;
  PointsAndJacobian(parameters.data(), &points, nullptr);
  if (normals != nullptr) {
    std::vector<Matrix34> transforms(model_.NumBones());
    SkinningTransformsAt(parameters.data(), transforms.data());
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
    ceres::Solver::Summary summary;
    ceres::Solve(solver, problem.get(), &summary);
    result.cost = summary.final_cost;
    result.iterations += static_cast<int>(summary.iterations.size()) - 1;
    result.converged = summary.termination_type == ceres::CONVERGENCE;
  }
  return result;
}

}  // namespace mocap
