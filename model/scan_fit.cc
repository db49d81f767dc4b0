#include "model/scan_fit.h"

#include <ceres/gradient_problem.h>
#include <ceres/gradient_problem_solver.h>
#include <ceres/jet.h>

#include <Eigen/SVD>

#include "core/log.h"
#include "model/skinning.h"

namespace mocap {
namespace {

using Jet6 = ceres::Jet<double, 6>;

// Pose parameters in Jets where only the group starting at `first` (up to 6 entries) carries
// derivatives; the FK arrays are what ForwardKinematics takes.
struct JetPose {
  std::vector<Jet6> root_translation = std::vector<Jet6>(3);
  std::vector<Jet6> root_rotation = std::vector<Jet6>(3);
  std::vector<Jet6> bone_rotations;
};

JetPose MakeJetPose(const BodyModel& model, const Eigen::VectorXd& parameters, int first, int count) {
  JetPose pose;
  pose.bone_rotations.assign(3 * model.NumBones(), Jet6(0.0));
  auto jet = [&](int index) {
    Jet6 value(parameters[index]);
    if (index >= first && index < first + count) value.v[index - first] = 1.0;
    return value;
  };
  for (int i = 0; i < 3; ++i) {
    pose.root_translation[i] = jet(i);
    pose.root_rotation[i] = jet(3 + i);
  }
  int next = 6;
  for (int bone = 0; bone < model.NumBones(); ++bone) {
    if (bone == model.Tree().Root()) continue;
    for (int i = 0; i < 3; ++i) pose.bone_rotations[3 * bone + i] = jet(next++);
  }
  return pose;
}

// Parameter groups: the root's 6, then each non-root bone's 3, with the bones whose transforms
// they move (the group's bone and its descendants; all bones for the root).
struct ParameterGroup {
  int first;
  int count;
  std::vector<int> moved_bones;
};

std::vector<ParameterGroup> ParameterGroups(const BodyModel& model) {
  const KinematicTree& tree = model.Tree();
  std::vector<ParameterGroup> groups;
  std::vector<int> all(model.NumBones());
  for (int bone = 0; bone < model.NumBones(); ++bone) all[bone] = bone;
  groups.push_back({0, 6, all});
  int first = 6;
  for (int bone = 0; bone < model.NumBones(); ++bone) {
    if (bone == tree.Root()) continue;
    groups.push_back({first, 3, tree.Subtree(bone)});
    first += 3;
  }
  return groups;
}

// Runs FK in Jets once per parameter group and hands each group's world_from_bone transforms
// and moved bones to `contract`, which returns the error's derivative along the group.
template <typename Contract>
void ChainThroughKinematics(const BodyModel& model, const std::vector<RigidTransform<Jet6>>& rest,
                            const std::vector<ParameterGroup>& groups, const Eigen::VectorXd& parameters,
                            Contract contract, double* gradient) {
  std::vector<RigidTransform<Jet6>> world_from_bone(model.NumBones());
  for (const ParameterGroup& group : groups) {
    const JetPose pose = MakeJetPose(model, parameters, group.first, group.count);
    ForwardKinematics(model, rest.data(), pose.root_translation.data(), pose.root_rotation.data(),
                      pose.bone_rotations.data(), world_from_bone.data());
    const Jet6 derivative = contract(world_from_bone, group.moved_bones);
    for (int i = 0; i < group.count; ++i) gradient[group.first + i] = derivative.v[i];
  }
}

std::vector<RigidTransform<Jet6>> JetRest(const BodyModel& model, const Eigen::VectorXd& lengths_m) {
  std::vector<RigidTransformd> rest(model.NumBones());
  RestSkeleton(model, lengths_m.data(), rest.data());
  std::vector<RigidTransform<Jet6>> jet_rest;
  for (const RigidTransformd& transform : rest) jet_rest.push_back(transform.Cast<Jet6>());
  return jet_rest;
}

// Σ |bone heads − targets|² + Σ |bone tails − targets|², over bones.
class JointCost : public ceres::FirstOrderFunction {
 public:
  JointCost(const BodyModel& model, const Eigen::VectorXd& lengths_m, const Eigen::Matrix3Xd& heads_m,
            const Eigen::Matrix3Xd& tails_m)
      : model_(model),
        lengths_m_(lengths_m),
        heads_m_(heads_m),
        tails_m_(tails_m),
        rest_(JetRest(model, lengths_m)),
        groups_(ParameterGroups(model)) {}

  int NumParameters() const override { return PoseParameterCount(model_); }

  bool Evaluate(const double* parameters, double* cost, double* gradient) const override {
    const Eigen::VectorXd values = Eigen::Map<const Eigen::VectorXd>(parameters, NumParameters());
    auto error = [&](const std::vector<RigidTransform<Jet6>>& world_from_bone, const std::vector<int>& bones) {
      Jet6 sum(0.0);
      for (int bone : bones) {
        const Vector3<Jet6> head = world_from_bone[bone].translation;
        const Vector3<Jet6> tail =
            head + world_from_bone[bone].rotation * Vector3<Jet6>(Jet6(0.0), Jet6(lengths_m_[bone]), Jet6(0.0));
        sum += (head - heads_m_.col(bone).cast<Jet6>()).squaredNorm();
        sum += (tail - tails_m_.col(bone).cast<Jet6>()).squaredNorm();
      }
      return sum;
    };
    std::vector<RigidTransform<Jet6>> world_from_bone(model_.NumBones());
    const JetPose pose = MakeJetPose(model_, values, 0, 0);
    ForwardKinematics(model_, rest_.data(), pose.root_translation.data(), pose.root_rotation.data(),
                      pose.bone_rotations.data(), world_from_bone.data());
    *cost = error(world_from_bone, groups_.front().moved_bones).a;
    if (gradient != nullptr) ChainThroughKinematics(model_, rest_, groups_, values, error, gradient);
    return true;
  }

 private:
  const BodyModel& model_;
  const Eigen::VectorXd& lengths_m_;
  const Eigen::Matrix3Xd& heads_m_;
  const Eigen::Matrix3Xd& tails_m_;
  std::vector<RigidTransform<Jet6>> rest_;
  std::vector<ParameterGroup> groups_;
};

// Mean over vertices of |skinned − target|², gradient through ∂E/∂A_b.
class MeshCost : public ceres::FirstOrderFunction {
 public:
  MeshCost(const BodyModel& model, const Eigen::VectorXd& lengths_m, const Eigen::Matrix3Xd& template_m,
           const Eigen::Matrix3Xd& target_m)
      : model_(model),
        lengths_m_(lengths_m),
        template_m_(template_m),
        target_m_(target_m),
        rest_(JetRest(model, lengths_m)),
        groups_(ParameterGroups(model)) {
    rest_double_.resize(model.NumBones());
    RestSkeleton(model, lengths_m.data(), rest_double_.data());
  }

  int NumParameters() const override { return PoseParameterCount(model_); }

  bool Evaluate(const double* parameters, double* cost, double* gradient) const override {
    const Eigen::VectorXd values = Eigen::Map<const Eigen::VectorXd>(parameters, NumParameters());
    const Pose pose = VectorToPose(model_, values);
    std::vector<RigidTransformd> world_from_bone(model_.NumBones());
    ForwardKinematics(model_, rest_double_.data(), pose.root_translation_m.data(), pose.root_rotation_rad.data(),
                      pose.bone_rotations_rad.data(), world_from_bone.data());
    std::vector<Eigen::Matrix<double, 3, 4>> transforms(model_.NumBones());
    SkinningTransforms(model_, rest_double_.data(), world_from_bone.data(), transforms.data());

    // One pass: residuals and ∂E/∂A_b = (2/V) Σ_v w_vb r_v [p̃_v; 1]ᵀ.
    const BodyModelData& data = model_.Data();
    const Eigen::Index num_vertices = template_m_.cols();
    std::vector<Eigen::Matrix<double, 3, 4>> transform_gradients(model_.NumBones(), Eigen::Matrix<double, 3, 4>::Zero());
    double sum = 0;
    for (Eigen::Index v = 0; v < num_vertices; ++v) {
      const Eigen::Vector4d point(template_m_(0, v), template_m_(1, v), template_m_(2, v), 1.0);
      Eigen::Matrix<double, 3, 4> blended = Eigen::Matrix<double, 3, 4>::Zero();
      for (int k = data.weight_offsets[v]; k < data.weight_offsets[v + 1]; ++k) {
        blended += static_cast<double>(data.weight_values[k]) * transforms[data.weight_bones[k]];
      }
      const Eigen::Vector3d residual = blended * point - target_m_.col(v);
      sum += residual.squaredNorm();
      if (gradient != nullptr) {
        const Eigen::Matrix<double, 3, 4> outer = residual * point.transpose();
        for (int k = data.weight_offsets[v]; k < data.weight_offsets[v + 1]; ++k) {
          transform_gradients[data.weight_bones[k]] += static_cast<double>(data.weight_values[k]) * outer;
        }
      }
    }
    *cost = sum / num_vertices;
    if (gradient == nullptr) return true;
    const double scale = 2.0 / num_vertices;
    auto contract = [&](const std::vector<RigidTransform<Jet6>>& jet_world_from_bone, const std::vector<int>& bones) {
      Jet6 total(0.0);
      for (int bone : bones) {
        const Eigen::Matrix<Jet6, 3, 4> transform =
            (jet_world_from_bone[bone] * rest_[bone].Inverse()).ToMatrix3x4();
        for (int column = 0; column < 4; ++column) {
          for (int row = 0; row < 3; ++row) total += scale * transform_gradients[bone](row, column) * transform(row, column);
        }
      }
      return total;
    };
    ChainThroughKinematics(model_, rest_, groups_, values, contract, gradient);
    return true;
  }

 private:
  const BodyModel& model_;
  const Eigen::VectorXd& lengths_m_;
  const Eigen::Matrix3Xd& template_m_;
  const Eigen::Matrix3Xd& target_m_;
  std::vector<RigidTransform<Jet6>> rest_;
  std::vector<RigidTransformd> rest_double_;
  std::vector<ParameterGroup> groups_;
};

Eigen::VectorXd Minimize(ceres::FirstOrderFunction* function, Eigen::VectorXd parameters, const PoseFitOptions& options) {
  ceres::GradientProblem problem(function);  // takes ownership
  ceres::GradientProblemSolver::Options solver_options;
  solver_options.line_search_direction_type = ceres::BFGS;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.function_tolerance = options.function_tolerance;
  solver_options.gradient_tolerance = 1e-14;
  solver_options.logging_type = ceres::SILENT;
  ceres::GradientProblemSolver::Summary summary;
  ceres::Solve(solver_options, problem, parameters.data(), &summary);
  return parameters;
}

}  // namespace

bool PoseFitOptions::Check() const {
  if (max_iterations < 1 || !(function_tolerance > 0)) {
    spdlog::error("PoseFitOptions: max_iterations >= 1 and function_tolerance > 0 required");
    return false;
  }
  return true;
}

int PoseParameterCount(const BodyModel& model) { return 6 + 3 * (model.NumBones() - 1); }

Eigen::VectorXd PoseToVector(const BodyModel& model, const Pose& pose) {
  Eigen::VectorXd parameters(PoseParameterCount(model));
  parameters.head<3>() = pose.root_translation_m;
  parameters.segment<3>(3) = pose.root_rotation_rad;
  int next = 6;
  for (int bone = 0; bone < model.NumBones(); ++bone) {
    if (bone == model.Tree().Root()) continue;
    parameters.segment<3>(next) = pose.bone_rotations_rad.col(bone);
    next += 3;
  }
  return parameters;
}

Pose VectorToPose(const BodyModel& model, const Eigen::VectorXd& parameters) {
  Pose pose = Pose::Rest(model);
  pose.root_translation_m = parameters.head<3>();
  pose.root_rotation_rad = parameters.segment<3>(3);
  int next = 6;
  for (int bone = 0; bone < model.NumBones(); ++bone) {
    if (bone == model.Tree().Root()) continue;
    pose.bone_rotations_rad.col(bone) = parameters.segment<3>(next);
    next += 3;
  }
  return pose;
}

Pose FitPoseToJoints(const BodyModel& model, const Eigen::VectorXd& lengths_m, const Eigen::Matrix3Xd& heads_m,
                     const Eigen::Matrix3Xd& tails_m, const PoseFitOptions& options, double* rms_m) {
  // Start: the rest skeleton rigidly aligned (Kabsch) to the target heads about the root.
  std::vector<RigidTransformd> rest(model.NumBones());
  RestSkeleton(model, lengths_m.data(), rest.data());
  const int root = model.Tree().Root();
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (int bone = 0; bone < model.NumBones(); ++bone) {
    covariance += (heads_m.col(bone) - heads_m.col(root)) * rest[bone].translation.transpose();
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d correction = Eigen::Matrix3d::Identity();
  correction(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  Pose start = Pose::Rest(model);
  start.root_translation_m = heads_m.col(root);
  start.root_rotation_rad = MatrixToAxisAngle(Eigen::Matrix3d(svd.matrixU() * correction * svd.matrixV().transpose()));
  const Eigen::VectorXd fitted =
      Minimize(new JointCost(model, lengths_m, heads_m, tails_m), PoseToVector(model, start), options);
  if (rms_m != nullptr) {
    double cost = 0;
    JointCost(model, lengths_m, heads_m, tails_m).Evaluate(fitted.data(), &cost, nullptr);
    *rms_m = std::sqrt(cost / (2.0 * model.NumBones()));
  }
  return VectorToPose(model, fitted);
}

double FitPoseToMesh(const BodyModel& model, const Eigen::VectorXd& lengths_m, const Eigen::Matrix3Xd& template_m,
                     const Eigen::Matrix3Xd& target_m, const PoseFitOptions& options, Pose* pose) {
  const Eigen::VectorXd fitted =
      Minimize(new MeshCost(model, lengths_m, template_m, target_m), PoseToVector(model, *pose), options);
  *pose = VectorToPose(model, fitted);
  return (SkinTemplate(model, lengths_m, template_m, *pose) - target_m).colwise().norm().mean();
}

double EvaluatePoseMeshCost(const BodyModel& model, const Eigen::VectorXd& lengths_m, const Eigen::Matrix3Xd& template_m,
                            const Eigen::Matrix3Xd& target_m, const Eigen::VectorXd& parameters,
                            Eigen::VectorXd* gradient) {
  const MeshCost cost_function(model, lengths_m, template_m, target_m);
  double cost = 0;
  if (gradient != nullptr) gradient->resize(parameters.size());
  cost_function.Evaluate(parameters.data(), &cost, gradient != nullptr ? gradient->data() : nullptr);
  return cost;
}

std::vector<Eigen::Matrix<double, 3, 4>> SkinningTransformsOf(const BodyModel& model, const Eigen::VectorXd& lengths_m,
                                                              const Pose& pose) {
  std::vector<RigidTransformd> rest(model.NumBones()), world_from_bone(model.NumBones());
  RestSkeleton(model, lengths_m.data(), rest.data());
  ForwardKinematics(model, rest.data(), pose.root_translation_m.data(), pose.root_rotation_rad.data(),
                    pose.bone_rotations_rad.data(), world_from_bone.data());
  std::vector<Eigen::Matrix<double, 3, 4>> transforms(model.NumBones());
  SkinningTransforms(model, rest.data(), world_from_bone.data(), transforms.data());
  return transforms;
}

Eigen::Matrix3Xd SkinTemplate(const BodyModel& model, const Eigen::VectorXd& lengths_m,
                              const Eigen::Matrix3Xd& template_m, const Pose& pose) {
  const std::vector<Eigen::Matrix<double, 3, 4>> transforms = SkinningTransformsOf(model, lengths_m, pose);
  const BodyModelData& data = model.Data();
  Eigen::Matrix3Xd skinned(3, template_m.cols());
  for (Eigen::Index v = 0; v < template_m.cols(); ++v) {
    Eigen::Matrix<double, 3, 4> blended = Eigen::Matrix<double, 3, 4>::Zero();
    for (int k = data.weight_offsets[v]; k < data.weight_offsets[v + 1]; ++k) {
      blended += static_cast<double>(data.weight_values[k]) * transforms[data.weight_bones[k]];
    }
    skinned.col(v) = blended.leftCols<3>() * template_m.col(v) + blended.col(3);
  }
  return skinned;
}

}  // namespace mocap
