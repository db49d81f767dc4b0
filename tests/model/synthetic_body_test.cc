#include "model/synthetic_body.h"

#include <gtest/gtest.h>

#include "model/body_state.h"

namespace mocap {
namespace {

TEST(SyntheticBodyTest, MakeHumanSizedModelHasTheAdvertisedShape) {
  SyntheticBodyOptions options;
  options.vertices_per_ring = 20;
  options.num_rings = 669;
  options.max_weights_per_vertex = 8;
  options.weight_falloff_m = 0.08;
  const BodyModel model = MakeSyntheticBody(options);
  EXPECT_EQ(model.NumVertices(), 13380);
  EXPECT_EQ(model.NumBones(), 31);
  EXPECT_EQ(model.NumShapeComponents(), 10);
  EXPECT_LE(model.MaxWeightsPerVertex(), 8);
  EXPECT_GE(model.MaxWeightsPerVertex(), 4);
  // Every weight lies within the seed's BFS distance of the vertex's main bone.
  const BodyModelData& data = model.Data();
  for (int vertex = 0; vertex < model.NumVertices(); ++vertex) {
    for (int k = data.weight_offsets[vertex]; k < data.weight_offsets[vertex + 1]; ++k) {
      ASSERT_LE(model.Tree().Distance(model.MainBones()[vertex], data.weight_bones[k]), 3);
    }
  }
}

TEST(SyntheticBodyTest, DefaultSubjectIsHumanSized) {
  const BodyModel model = MakeSyntheticBody(SyntheticBodyOptions{});
  BodyState<double> state(model);
  SetPose(model, Pose::Rest(model), &state);
  const Eigen::VectorXd heights = model.Data().up_in_model.transpose() * state.Positions();
  // The MakeHuman default subject is 1.666 m tall; the tubes end at the head bone's tail.
  EXPECT_NEAR(heights.maxCoeff() - heights.minCoeff(), 1.65, 0.06);
}

TEST(SyntheticBodyTest, LengthBasisIsTheExactDerivative) {
  // Growing the left thigh by 5 cm moves the left foot's vertices down by 5 cm along the thigh.
  const BodyModel model = MakeSyntheticBody(SyntheticBodyOptions{});
  BodyState<double> mean(model), longer(model);
  BodyShape shape = BodyShape::Mean(model);
  const int thigh = *model.Tree().Find("LeftUpLeg");
  shape.bone_lengths_m[thigh] += 0.05;
  SetShape(model, shape, &longer);
  SetPose(model, Pose::Rest(model), &mean);
  SetPose(model, Pose::Rest(model), &longer);
  const Eigen::Vector3d thigh_direction = model.RestRotation(thigh) * Eigen::Vector3d::UnitY();
  const int foot = *model.Tree().Find("LeftFoot");
  int checked = 0;
  for (int vertex = 0; vertex < model.NumVertices(); ++vertex) {
    if (model.MainBones()[vertex] != foot) continue;
    const Eigen::Vector3d moved = longer.Positions().col(vertex) - mean.Positions().col(vertex);
    EXPECT_LT((moved - 0.05 * thigh_direction).norm(), 1e-6);
    ++checked;
  }
  EXPECT_GT(checked, 0);
}

TEST(SyntheticBodyTest, RejectsBadOptions) {
  SyntheticBodyOptions options;
  options.num_rings = 10;
  EXPECT_FALSE(options.Check());
  EXPECT_THROW(MakeSyntheticBody(options), std::invalid_argument);
}

}  // namespace
}  // namespace mocap
