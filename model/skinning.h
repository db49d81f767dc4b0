// Forward kinematics and linear blend skinning of the body model, templated on the scalar so
// that Ceres can differentiate through them (double for plain use, ceres::Jet for autodiff).
// The fast whole-mesh path in double and float is in body_state.h.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "core/rigid_transform.h"
#include "model/body_model.h"

namespace mocap {

// Rest transforms M̃_b(ℓ) (model_from_bone) of every bone for bone lengths ℓ (metres).
template <typename T>
void RestSkeleton(const BodyModel& model, const T* bone_lengths_m,
                  RigidTransform<T>* model_from_bone_rest) {
  const KinematicTree& tree = model.Tree();
  for (int bone : tree.TopologicalOrder()) {
    model_from_bone_rest[bone].rotation = model.RestRotation(bone).template cast<T>();
    const int parent = tree.Parent(bone);
    if (parent < 0) {
      model_from_bone_rest[bone].translation.setZero();  // root joint at the model origin
    } else {
      model_from_bone_rest[bone].translation =
          model_from_bone_rest[parent].translation +
          model.ChildOffset(bone).template cast<T>() * bone_lengths_m[parent];
    }
  }
}

// Posed transforms M_b(q) (world_from_bone) given the rest transforms and the pose parameters:
// root translation (3, metres), root rotation (3, axis-angle) and per-bone rotations (3 per
// bone, axis-angle, bone-major; the root's entry is ignored).
template <typename T>
void ForwardKinematics(const BodyModel& model, const RigidTransform<T>* model_from_bone_rest,
                       const T* root_translation_m, const T* root_rotation_rad,
                       const T* bone_rotations_rad, RigidTransform<T>* world_from_bone) {
  const KinematicTree& tree = model.Tree();
  for (int bone : tree.TopologicalOrder()) {
    const int parent = tree.Parent(bone);
    if (parent < 0) {
      const RigidTransform<T> world_from_model = RigidTransform<T>::FromAxisAngle(
          Vector3<T>(root_rotation_rad[0], root_rotation_rad[1], root_rotation_rad[2]),
          Vector3<T>(root_translation_m[0], root_translation_m[1], root_translation_m[2]));
      // The root's head is at the model origin, so world_from_model places it at the root
      // translation.
      world_from_bone[bone] = world_from_model * model_from_bone_rest[bone];
      continue;
    }
    const RigidTransform<T> parent_from_bone_rest =
        model_from_bone_rest[parent].Inverse() * model_from_bone_rest[bone];
    const T* rotation = bone_rotations_rad + 3 * bone;
    const RigidTransform<T> bone_rest_from_bone = RigidTransform<T>::FromAxisAngle(
        Vector3<T>(rotation[0], rotation[1], rotation[2]), Vector3<T>::Zero());
    world_from_bone[bone] = world_from_bone[parent] * parent_from_bone_rest * bone_rest_from_bone;
  }
}

// Skinning transforms A_b = M_b(q) · M̃_b(ℓ)⁻¹ (world_from_model_rest), as 3x4 matrices.
template <typename T>
void SkinningTransforms(const BodyModel& model, const RigidTransform<T>* model_from_bone_rest,
                        const RigidTransform<T>* world_from_bone,
                        Eigen::Matrix<T, 3, 4>* skinning_transforms) {
  for (int bone = 0; bone < model.NumBones(); ++bone) {
    skinning_transforms[bone] =
        (world_from_bone[bone] * model_from_bone_rest[bone].Inverse()).ToMatrix3x4();
  }
}

// One template vertex p̃_i = mean_i + B_ℓ,i·(ℓ − ℓ̄) + B_β,i·β (Eq. 2 / 20).
template <typename T>
Vector3<T> TemplateVertex(const BodyModel& model, int vertex, const T* bone_lengths_m,
                          const T* shape) {
  const BodyModelData& data = model.Data();
  Vector3<T> point = data.mean_vertices_m.col(vertex).template cast<T>();
  for (int axis = 0; axis < 3; ++axis) {
    const int row = 3 * vertex + axis;
    for (int bone = 0; bone < model.NumBones(); ++bone) {
      point[axis] += T(static_cast<double>(data.length_basis(row, bone))) *
                     (bone_lengths_m[bone] - T(data.mean_bone_lengths_m[bone]));
    }
    for (int component = 0; component < model.NumShapeComponents(); ++component) {
      point[axis] += T(static_cast<double>(data.shape_basis(row, component))) * shape[component];
    }
  }
  return point;
}

// One skinned vertex p_i = Σ_b w_ib · A_b · p̃_i (Eq. 3).
template <typename T>
Vector3<T> SkinVertex(const BodyModel& model, int vertex, const Vector3<T>& template_vertex,
                      const Eigen::Matrix<T, 3, 4>* skinning_transforms) {
  const BodyModelData& data = model.Data();
  Vector3<T> point = Vector3<T>::Zero();
  for (int k = data.weight_offsets[vertex]; k < data.weight_offsets[vertex + 1]; ++k) {
    const Eigen::Matrix<T, 3, 4>& transform = skinning_transforms[data.weight_bones[k]];
    point += T(static_cast<double>(data.weight_values[k])) *
             (transform.template leftCols<3>() * template_vertex + transform.col(3));
  }
  return point;
}

// Everything from parameters to a set of skinned vertices, for cost functors: the template and
// skinned positions of `vertices` given ℓ (B), β (K), root translation (3), root rotation (3)
// and bone rotations (3B). Scratch vectors are resized as needed.
template <typename T>
void SkinVertices(const BodyModel& model, const T* bone_lengths_m, const T* shape,
                  const T* root_translation_m, const T* root_rotation_rad,
                  const T* bone_rotations_rad, const std::vector<int>& vertices,
                  Vector3<T>* skinned_vertices) {
  const int num_bones = model.NumBones();
  std::vector<RigidTransform<T>> model_from_bone_rest(num_bones);
  std::vector<RigidTransform<T>> world_from_bone(num_bones);
  std::vector<Eigen::Matrix<T, 3, 4>> transforms(num_bones);
  RestSkeleton(model, bone_lengths_m, model_from_bone_rest.data());
  ForwardKinematics(model, model_from_bone_rest.data(), root_translation_m, root_rotation_rad,
                    bone_rotations_rad, world_from_bone.data());
  SkinningTransforms(model, model_from_bone_rest.data(), world_from_bone.data(),
                     transforms.data());
  for (size_t i = 0; i < vertices.size(); ++i) {
    const Vector3<T> template_vertex =
        TemplateVertex(model, vertices[i], bone_lengths_m, shape);
    skinned_vertices[i] = SkinVertex(model, vertices[i], template_vertex, transforms.data());
  }
}

}  // namespace mocap
