#include "model/body_state.h"

#include "core/error.h"
#include "model/skinning.h"

namespace mocap {

template <typename Scalar>
BodyState<Scalar>::BodyState(const BodyModel& model)
    : shape(BodyShape::Mean(model)),
      model_from_bone_rest(model.NumBones()),
      world_from_bone(model.NumBones()),
      skinning_transforms(model.NumBones(), Matrix4::Zero()),
      template_vertices(3, model.NumVertices()),
      posed_vertices(4, model.NumVertices()),
      length_deviation(model.NumBones()),
      shape_scores(model.NumShapeComponents()) {
  posed_vertices.setZero();
  SetShape(model, shape, this);
}

template <typename Scalar>
void SetShape(const BodyModel& model, const BodyShape& shape, BodyState<Scalar>* state) {
  const BodyModelData& data = model.Data();
  MOCAP_CHECK(shape.bone_lengths_m.size() == model.NumBones());
  MOCAP_CHECK(shape.shape.size() == model.NumShapeComponents());
  state->shape.bone_lengths_m = shape.bone_lengths_m;
  state->shape.shape = shape.shape;
  RestSkeleton(model, shape.bone_lengths_m.data(), state->model_from_bone_rest.data());

  // Eq. 2 / 20 as two matrix-vector products over the single-precision bases.
  state->length_deviation = (shape.bone_lengths_m - data.mean_bone_lengths_m).template cast<float>();
  state->shape_scores = shape.shape.template cast<float>();
  Eigen::Map<Eigen::VectorXf> template_flat(state->template_vertices.data(),
                                            state->template_vertices.size());
  template_flat = model.MeanVerticesFloat();
  template_flat.noalias() += data.length_basis * state->length_deviation;
  if (model.NumShapeComponents() > 0) {
    template_flat.noalias() += data.shape_basis * state->shape_scores;
  }
}

template <typename Scalar>
void SetPose(const BodyModel& model, const Pose& pose, BodyState<Scalar>* state, int begin,
             int end) {
  MOCAP_CHECK(pose.bone_rotations_rad.cols() == model.NumBones());
  ForwardKinematics(model, state->model_from_bone_rest.data(), pose.root_translation_m.data(),
                    pose.root_rotation_rad.data(), pose.bone_rotations_rad.data(),
                    state->world_from_bone.data());
  for (int bone = 0; bone < model.NumBones(); ++bone) {
    const Eigen::Matrix<double, 3, 4> transform =
        (state->world_from_bone[bone] * state->model_from_bone_rest[bone].Inverse())
            .ToMatrix3x4();
    state->skinning_transforms[bone].template topRows<3>() = transform.template cast<Scalar>();
    state->skinning_transforms[bone].row(3).setZero();
  }
  SkinRange(model, begin, end < 0 ? model.NumVertices() : end, state);
}

template <typename Scalar>
void SkinRange(const BodyModel& model, int begin, int end, BodyState<Scalar>* state) {
  using Vector4 = Eigen::Matrix<Scalar, 4, 1>;
  const BodyModelData& data = model.Data();
  const int32_t* offsets = data.weight_offsets.data();
  const int32_t* bones = data.weight_bones.data();
  const float* weights = data.weight_values.data();
  const auto& transforms = state->skinning_transforms;
  const float* template_vertex = state->template_vertices.data();
  Scalar* posed = state->posed_vertices.data();

  for (int vertex = begin; vertex < end; ++vertex) {
    // Eq. 3: blend the bones' transforms with the vertex's weights, then apply the blend.
    typename BodyState<Scalar>::Matrix4 blended =
        static_cast<Scalar>(weights[offsets[vertex]]) * transforms[bones[offsets[vertex]]];
    for (int k = offsets[vertex] + 1; k < offsets[vertex + 1]; ++k) {
      blended.noalias() += static_cast<Scalar>(weights[k]) * transforms[bones[k]];
    }
    const float* p = template_vertex + 3 * vertex;
    Eigen::Map<Vector4>(posed + 4 * vertex) =
        blended.col(0) * static_cast<Scalar>(p[0]) + blended.col(1) * static_cast<Scalar>(p[1]) +
        blended.col(2) * static_cast<Scalar>(p[2]) + blended.col(3);
  }
}

template struct BodyState<float>;
template struct BodyState<double>;
template void SetShape(const BodyModel&, const BodyShape&, BodyState<float>*);
template void SetShape(const BodyModel&, const BodyShape&, BodyState<double>*);
template void SetPose(const BodyModel&, const Pose&, BodyState<float>*, int, int);
template void SetPose(const BodyModel&, const Pose&, BodyState<double>*, int, int);
template void SkinRange(const BodyModel&, int, int, BodyState<float>*);
template void SkinRange(const BodyModel&, int, int, BodyState<double>*);

}  // namespace mocap
