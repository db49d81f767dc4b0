// The fast whole-mesh path: template generation and linear blend skinning of every vertex,
// without autodiff, into preallocated per-thread scratch (one BodyState per thread).
//
// Scalar is the precision of the mesh arithmetic: float (the default: the bases are stored in
// single precision anyway, and it is about twice as fast) or double. Kinematics run in double.
#pragma once

#include <vector>

#include <Eigen/Core>
#include <Eigen/StdVector>

#include "core/rigid_transform.h"
#include "model/body_model.h"
#include "model/pose.h"

namespace mocap {

template <typename Scalar>
struct BodyState {
  using Matrix4 = Eigen::Matrix<Scalar, 4, 4>;
  using AlignedMatrix4Vector = std::vector<Matrix4, Eigen::aligned_allocator<Matrix4>>;

  // Allocates every buffer for `model`; nothing is allocated after this.
  explicit BodyState(const BodyModel& model);

  // The shape the template was made for.
  BodyShape shape;
  // Rest transforms M̃_b(ℓ) (model_from_bone) for `shape`.
  std::vector<RigidTransformd> model_from_bone_rest;
  // Posed transforms M_b(q) (world_from_bone) of the last pose.
  std::vector<RigidTransformd> world_from_bone;
  // Skinning transforms A_b = M_b M̃_b⁻¹ as 4x4 column-major blocks [R | t] with a zero last row,
  // so that blending is whole-register arithmetic.
  AlignedMatrix4Vector skinning_transforms;
  // Template mesh p̃ (3 x V, metres, model frame).
  Eigen::Matrix<float, 3, Eigen::Dynamic> template_vertices;
  // Posed mesh (4 x V, metres, world frame; row 3 is padding). Use Positions().
  Eigen::Matrix<Scalar, 4, Eigen::Dynamic> posed_vertices;

  // Posed positions, 3 x V.
  auto Positions() const { return posed_vertices.template topRows<3>(); }

  // Scratch: ℓ − ℓ̄.
  Eigen::VectorXf length_deviation;
  Eigen::VectorXf shape_scores;
};

// Sets the subject: rest skeleton and template mesh from ℓ and β (Eq. 2 / 20).
template <typename Scalar>
void SetShape(const BodyModel& model, const BodyShape& shape, BodyState<Scalar>* state);

// Poses the current template: forward kinematics, skinning transforms and linear blend
// skinning (Eq. 3) of vertices [begin, end) (all when end < 0) into state->posed_vertices.
template <typename Scalar>
void SetPose(const BodyModel& model, const Pose& pose, BodyState<Scalar>* state, int begin = 0,
             int end = -1);

// Only the skinning of vertices [begin, end) with the transforms already in `state` (lets
// callers split one mesh over threads after one SetPose(..., 0, 0)).
template <typename Scalar>
void SkinRange(const BodyModel& model, int begin, int end, BodyState<Scalar>* state);

extern template struct BodyState<float>;
extern template struct BodyState<double>;

}  // namespace mocap
