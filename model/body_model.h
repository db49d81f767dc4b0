// The learned body model of the seed (Livne et al., supplemental Sec. VII), at run time.
//
// A template mesh comes from bone lengths ℓ and shape scores β (Eq. 2 / 20):
//     p̃ = mean + B_ℓ·(ℓ − ℓ̄) + B_β·β
// and is posed by linear blend skinning (Eq. 3):
//     p_i = Σ_b w_ib · M_b(q) · M̃_b(ℓ)⁻¹ · p̃_i
// where M̃_b is bone b's rest transform (model_from_bone) and M_b its posed one (world_from_bone).
//
// Model coordinates have the root joint at the origin for every ℓ and β. The rest skeleton is
// linear in ℓ: the root's head is at the origin and a child's head is its parent's head plus
// ℓ_parent · child_offset (in model axes); a connected child has child_offset = the parent's
// unit direction, a child at its parent's head has zero. Every bone's rest orientation is fixed;
// a bone's y axis points from its head to its tail (MakeHuman's and Blender's convention).
//
// The model is immutable once built and is shared by all threads; per-frame scratch lives in
// BodyState (body_state.h).
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/kinematic_tree.h"

namespace mocap {

// Everything a body model holds, as plain arrays; BodyModel checks it on construction.
struct BodyModelData {
  // Free text naming the model and where it came from.
  std::string name;
  // The model frame's up axis (unit), e.g. (0, 1, 0) for MakeHuman-derived models.
  Eigen::Vector3d up_in_model = Eigen::Vector3d::UnitY();
  // The direction the body faces in the model frame (unit, perpendicular to up).
  Eigen::Vector3d forward_in_model = Eigen::Vector3d::UnitZ();

  // Skeleton: bone names and parent indices (-1 for the single root).
  std::vector<std::string> bone_names;
  std::vector<int> bone_parents;
  // Rest orientation of each bone, model_from_bone rotation (unit quaternions).
  std::vector<Eigen::Quaterniond> rest_rotations;
  // Per bone: (rest head − parent's rest head) / parent's length, in model axes. Root: zero.
  Eigen::Matrix3Xd child_offsets;
  // Mean bone lengths ℓ̄ in metres (head to tail).
  Eigen::VectorXd mean_bone_lengths_m;

  // Template: mean vertex positions (3 x V, metres, model frame).
  Eigen::Matrix3Xd mean_vertices_m;
  // B_ℓ: (3V x B) metres of displacement per metre of bone length, rows x0 y0 z0 x1 ...
  Eigen::MatrixXf length_basis;
  // B_β: (3V x K) metres of displacement per unit shape score, same row layout.
  Eigen::MatrixXf shape_basis;
  // Standard deviation of each shape score over the training subjects (K); 1 when unknown.
  Eigen::VectorXd shape_stddev;
  // The training subjects' proportions: principal components of their bone lengths (B x k),
  // column j the j-th direction (largest spread first) scaled by its standard deviation, in
  // metres; so ℓ̄ + Σ_j c_j · column j with c_j ~ N(0, 1) spans the subjects the model was
  // learned from. The body fitter's length prior lets a person's lengths move along these (the
  // first is size with the subjects' proportions). Empty (k = 0) when unknown.
  Eigen::MatrixXd length_components_m;

  // Sparse skinning weights (compressed rows): vertex v's weights are entries
  // [weight_offsets[v], weight_offsets[v+1]) of weight_bones / weight_values; each row sums to 1.
  std::vector<int32_t> weight_offsets;
  std::vector<int32_t> weight_bones;
  std::vector<float> weight_values;

  // Mesh faces, each a list of vertex indices (triangles or quads).
  std::vector<std::vector<int>> faces;

  // Optional landmark regressors: per bone, (vertex, weight) pairs (summing to 1) that give its
  // head and its tail from any mesh of this topology (a registered scan), for fitting without
  // landmarks. Empty when the model has none.
  std::vector<std::vector<std::pair<int, double>>> head_regressor;
  std::vector<std::vector<std::pair<int, double>>> tail_regressor;
};

class BodyModel {
 public:
  // Validates `data` and builds the model; throws std::invalid_argument naming the first
  // inconsistency (sizes, non-finite values, indices out of range, weights not summing to 1,
  // weights on bones further than kMaxWeightBoneDistance from the vertex's main bone).
  explicit BodyModel(BodyModelData data);

  // Skinning weights reach at most this many edges along the tree from a vertex's heaviest
  // bone (the seed's BFS distance 3).
  static constexpr int kMaxWeightBoneDistance = 3;

  const BodyModelData& Data() const { return data_; }
  const KinematicTree& Tree() const { return tree_; }
  const std::string& Name() const { return data_.name; }
  int NumBones() const { return tree_.NumBones(); }
  int NumVertices() const { return static_cast<int>(data_.mean_vertices_m.cols()); }
  int NumShapeComponents() const { return static_cast<int>(data_.shape_basis.cols()); }
  int NumWeights() const { return static_cast<int>(data_.weight_values.size()); }
  int MaxWeightsPerVertex() const { return max_weights_per_vertex_; }

  const Eigen::VectorXd& MeanBoneLengths() const { return data_.mean_bone_lengths_m; }
  const Eigen::MatrixXd& LengthComponents() const { return data_.length_components_m; }
  const Eigen::Quaterniond& RestRotation(int bone) const { return data_.rest_rotations[bone]; }
  Eigen::Vector3d ChildOffset(int bone) const { return data_.child_offsets.col(bone); }

  // The mean template flattened (x0 y0 z0 x1 ...) in single precision, for the fast path.
  const Eigen::VectorXf& MeanVerticesFloat() const { return mean_vertices_float_; }

  // Heaviest bone of each vertex.
  const std::vector<int>& MainBones() const { return main_bones_; }

  // Bytes held by the model's arrays (vertices, bases, weights, faces).
  size_t MemoryBytes() const;

 private:
  BodyModelData data_;
  KinematicTree tree_;
  Eigen::VectorXf mean_vertices_float_;
  std::vector<int> main_bones_;
  int max_weights_per_vertex_ = 0;
};

// The project's rest frame of a bone from its head-to-tail direction: y along the bone,
// x = y × forward (lateral for limbs; y × (−up) where the bone points forward, as feet do),
// z = x × y. With it a hinge about x turns the bone's tail towards the front for positive
// angles (elbow flexion, hip flexion; knee flexion is negative). Every model uses this rule.
Eigen::Quaterniond StandardBoneRotation(const Eigen::Vector3d& head_to_tail_in_model,
                                        const Eigen::Vector3d& forward_in_model,
                                        const Eigen::Vector3d& up_in_model);

// Body measurements of one subject: bone lengths ℓ (metres, one per bone) and shape scores β.
struct BodyShape {
  Eigen::VectorXd bone_lengths_m;
  Eigen::VectorXd shape;

  // The model's mean subject: ℓ = ℓ̄, β = 0.
  static BodyShape Mean(const BodyModel& model);
  // Throws std::invalid_argument unless sizes match the model and lengths are finite, >= 0.
  void CheckFor(const BodyModel& model) const;
};

}  // namespace mocap
