// Template generation and linear blend skinning (seed Eq. 2/20 and Eq. 3) against a direct,
// transform-by-transform computation with 4x4 matrices, and the autodiff Jacobian of a skinned
// vertex against central finite differences.
#include "model/skinning.h"

#include <ceres/autodiff_cost_function.h>
#include <gtest/gtest.h>

#include "model/body_state.h"
#include "tests/model/test_models.h"

namespace mocap {
namespace {

using testing::RandomPose;
using testing::RandomShape;
using testing::SmallBody;

Eigen::Matrix4d Homogeneous(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation) {
  Eigen::Matrix4d matrix = Eigen::Matrix4d::Identity();
  matrix.topLeftCorner<3, 3>() = rotation;
  matrix.topRightCorner<3, 1>() = translation;
  return matrix;
}

Eigen::Matrix3d Rotation(const Eigen::Vector3d& axis_angle) {
  const double angle = axis_angle.norm();
  if (angle == 0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, axis_angle / angle).toRotationMatrix();
}

// The posed mesh computed the long way: rest heads by walking the tree, M̃_b and M_b as 4x4
// matrices, the dense template, and Eq. 3 with explicit matrix inverses.
Eigen::Matrix3Xd DirectSkinning(const BodyModel& model, const BodyShape& shape, const Pose& pose) {
  const BodyModelData& data = model.Data();
  const int num_bones = model.NumBones();
  std::vector<Eigen::Vector3d> heads(num_bones);
  std::vector<Eigen::Matrix4d> rest(num_bones), posed(num_bones);
  for (int bone : model.Tree().TopologicalOrder()) {
    const int parent = model.Tree().Parent(bone);
    heads[bone] = parent < 0 ? Eigen::Vector3d::Zero()
                             : Eigen::Vector3d(heads[parent] + shape.bone_lengths_m[parent] *
                                                                   data.child_offsets.col(bone));
    rest[bone] = Homogeneous(data.rest_rotations[bone].toRotationMatrix(), heads[bone]);
    if (parent < 0) {
      posed[bone] = Homogeneous(Rotation(pose.root_rotation_rad), pose.root_translation_m) * rest[bone];
    } else {
      posed[bone] = posed[parent] * rest[parent].inverse() * rest[bone] *
                    Homogeneous(Rotation(pose.bone_rotations_rad.col(bone)), Eigen::Vector3d::Zero());
    }
  }
  Eigen::VectorXd template_flat =
      Eigen::Map<const Eigen::VectorXd>(data.mean_vertices_m.data(), data.mean_vertices_m.size()) +
      data.length_basis.cast<double>() * (shape.bone_lengths_m - data.mean_bone_lengths_m) +
      data.shape_basis.cast<double>() * shape.shape;
  Eigen::Matrix3Xd result(3, model.NumVertices());
  for (int vertex = 0; vertex < model.NumVertices(); ++vertex) {
    const Eigen::Vector4d point(template_flat[3 * vertex], template_flat[3 * vertex + 1],
                                template_flat[3 * vertex + 2], 1.0);
    Eigen::Vector4d blended = Eigen::Vector4d::Zero();
    for (int k = data.weight_offsets[vertex]; k < data.weight_offsets[vertex + 1]; ++k) {
      const int bone = data.weight_bones[k];
      blended += data.weight_values[k] * (posed[bone] * rest[bone].inverse() * point);
    }
    result.col(vertex) = blended.head<3>();
  }
  return result;
}

TEST(SkinningTest, FastPathsMatchDirectComputation) {
  const BodyModel& model = SmallBody();
  std::mt19937 random(3);
  BodyState<double> state_double(model);
  BodyState<float> state_float(model);
  for (int trial = 0; trial < 5; ++trial) {
    const BodyShape shape = RandomShape(model, &random);
    const Pose pose = RandomPose(model, &random);
    const Eigen::Matrix3Xd expected = DirectSkinning(model, shape, pose);
    SetShape(model, shape, &state_double);
    SetPose(model, pose, &state_double);
    SetShape(model, shape, &state_float);
    SetPose(model, pose, &state_float);
    // Double mesh arithmetic on single-precision bases: the template is summed in float, so
    // agreement is to float rounding of ~1 m coordinates (1e-6 m); float adds its own rounding.
    EXPECT_LT((state_double.Positions() - expected).cwiseAbs().maxCoeff(), 2e-6);
    EXPECT_LT((state_float.Positions().cast<double>() - expected).cwiseAbs().maxCoeff(), 1e-5);
  }
}

TEST(SkinningTest, TemplatedPathMatchesDirectComputation) {
  const BodyModel& model = SmallBody();
  std::mt19937 random(4);
  const BodyShape shape = RandomShape(model, &random);
  const Pose pose = RandomPose(model, &random);
  const Eigen::Matrix3Xd expected = DirectSkinning(model, shape, pose);
  std::vector<int> vertices;
  for (int vertex = 0; vertex < model.NumVertices(); vertex += 7) vertices.push_back(vertex);
  std::vector<Vector3<double>> skinned(vertices.size());
  SkinVertices(model, shape.bone_lengths_m.data(), shape.shape.data(), pose.root_translation_m.data(),
               pose.root_rotation_rad.data(), pose.bone_rotations_rad.data(), vertices, skinned.data());
  for (size_t i = 0; i < vertices.size(); ++i) {
    EXPECT_LT((skinned[i] - expected.col(vertices[i])).norm(), 1e-12) << "vertex " << vertices[i];
  }
}

TEST(SkinningTest, RestPoseReproducesTemplateAndBonesKeepTheirLengths) {
  const BodyModel& model = SmallBody();
  std::mt19937 random(5);
  const BodyShape shape = RandomShape(model, &random);
  BodyState<double> state(model);
  SetShape(model, shape, &state);
  SetPose(model, Pose::Rest(model), &state);
  // Weights are stored in single precision, so they sum to 1 within ~1e-7: 1e-7 m at 1 m.
  EXPECT_LT((state.Positions() - state.template_vertices.cast<double>()).cwiseAbs().maxCoeff(), 3e-7);

  // In any pose, a child's head stays ℓ_parent·|child offset| from its parent's head (the
  // parent's length for a connected child).
  SetPose(model, RandomPose(model, &random), &state);
  const KinematicTree& tree = model.Tree();
  for (int bone = 0; bone < model.NumBones(); ++bone) {
    const int parent = tree.Parent(bone);
    if (parent < 0) continue;
    const double distance =
        (state.world_from_bone[bone].translation - state.world_from_bone[parent].translation).norm();
    EXPECT_NEAR(distance, shape.bone_lengths_m[parent] * model.ChildOffset(bone).norm(), 1e-12)
        << tree.Name(bone);
  }
}

TEST(SkinningTest, RangesCoverTheWholeMesh) {
  const BodyModel& model = SmallBody();
  std::mt19937 random(6);
  const Pose pose = RandomPose(model, &random);
  BodyState<float> whole(model), split(model);
  SetPose(model, pose, &whole);
  SetPose(model, pose, &split, 0, 0);
  SkinRange(model, 0, 300, &split);
  SkinRange(model, 300, model.NumVertices(), &split);
  EXPECT_EQ((whole.Positions() - split.Positions()).cwiseAbs().maxCoeff(), 0.0f);
}

// One skinned vertex as a Ceres residual over every model parameter.
struct SkinnedVertexFunctor {
  const BodyModel* model;
  int vertex;
  template <typename T>
  bool operator()(const T* lengths, const T* shape, const T* translation, const T* rotation,
                  const T* bone_rotations, T* residual) const {
    Vector3<T> skinned;
    SkinVertices(*model, lengths, shape, translation, rotation, bone_rotations, {vertex}, &skinned);
    for (int i = 0; i < 3; ++i) residual[i] = skinned[i];
    return true;
  }
};

TEST(SkinningTest, AutodiffJacobianMatchesFiniteDifferences) {
  const BodyModel& model = SmallBody();
  constexpr int kBones = 31, kShape = 10;
  ASSERT_EQ(model.NumBones(), kBones);
  ASSERT_EQ(model.NumShapeComponents(), kShape);
  std::mt19937 random(8);
  BodyShape shape = RandomShape(model, &random);
  Pose pose = RandomPose(model, &random);
  // A vertex of the left forearm, so that a long chain of bones moves it.
  int vertex = 0;
  while (model.Tree().Name(model.MainBones()[vertex]) != "LeftForeArm") ++vertex;

  auto* cost = new ceres::AutoDiffCostFunction<SkinnedVertexFunctor, 3, kBones, kShape, 3, 3, 3 * kBones>(
      new SkinnedVertexFunctor{&model, vertex});
  std::unique_ptr<ceres::CostFunction> owner(cost);
  std::vector<double*> blocks = {shape.bone_lengths_m.data(), shape.shape.data(),
                                 pose.root_translation_m.data(), pose.root_rotation_rad.data(),
                                 pose.bone_rotations_rad.data()};
  const std::vector<int> sizes = {kBones, kShape, 3, 3, 3 * kBones};
  std::vector<std::vector<double>> jacobians;
  std::vector<double*> jacobian_pointers;
  for (int size : sizes) {
    jacobians.emplace_back(3 * size);
    jacobian_pointers.push_back(jacobians.back().data());
  }
  double residual[3];
  ASSERT_TRUE(cost->Evaluate(blocks.data(), residual, jacobian_pointers.data()));

  // Central differences have error O(h²)·|third derivative| plus rounding ~1e-16/h: with
  // h = 1e-6 both stay below 1e-8 for this smooth map of metre-sized values.
  constexpr double kStep = 1e-6;
  double largest_error = 0;
  int nonzero = 0;
  for (size_t block = 0; block < blocks.size(); ++block) {
    for (int j = 0; j < sizes[block]; ++j) {
      double plus[3], minus[3];
      const double saved = blocks[block][j];
      blocks[block][j] = saved + kStep;
      cost->Evaluate(blocks.data(), plus, nullptr);
      blocks[block][j] = saved - kStep;
      cost->Evaluate(blocks.data(), minus, nullptr);
      blocks[block][j] = saved;
      for (int i = 0; i < 3; ++i) {
        const double numeric = (plus[i] - minus[i]) / (2 * kStep);
        const double analytic = jacobians[block][i * sizes[block] + j];
        largest_error = std::max(largest_error, std::abs(numeric - analytic));
        if (std::abs(analytic) > 1e-6) ++nonzero;
      }
    }
  }
  EXPECT_LT(largest_error, 1e-8);
  // The vertex depends on many parameters: root, lengths along its chain, shape, rotations.
  EXPECT_GT(nonzero, 40);
}

}  // namespace
}  // namespace mocap
