#include "model/body_model.h"

#include <cmath>
#include <stdexcept>

#include "model/pose.h"

namespace mocap {
namespace {

void Require(bool ok, const std::string& message) {
  if (!ok) throw std::invalid_argument("BodyModel: " + message);
}

template <typename Matrix>
bool AllFinite(const Matrix& matrix) {
  return matrix.allFinite();
}

}  // namespace

BodyModel::BodyModel(BodyModelData data) : data_(std::move(data)) {
  tree_ = KinematicTree(data_.bone_names, data_.bone_parents);
  const int num_bones = tree_.NumBones();
  const Eigen::Index num_vertices = data_.mean_vertices_m.cols();

  Require(std::abs(data_.up_in_model.norm() - 1.0) < 1e-6, "up axis is not a unit vector");
  Require(std::abs(data_.forward_in_model.norm() - 1.0) < 1e-6 &&
              std::abs(data_.forward_in_model.dot(data_.up_in_model)) < 1e-6,
          "forward axis must be a unit vector perpendicular to up");
  Require(static_cast<int>(data_.rest_rotations.size()) == num_bones,
          "one rest rotation per bone expected");
  for (const Eigen::Quaterniond& rotation : data_.rest_rotations) {
    Require(rotation.coeffs().allFinite() && std::abs(rotation.norm() - 1.0) < 1e-6,
            "rest rotations must be unit quaternions");
  }
  Require(data_.child_offsets.cols() == num_bones && AllFinite(data_.child_offsets),
          "one finite child offset per bone expected");
  Require(data_.mean_bone_lengths_m.size() == num_bones && AllFinite(data_.mean_bone_lengths_m) &&
              (data_.mean_bone_lengths_m.array() >= 0).all(),
          "one finite, non-negative mean length per bone expected");

  Require(num_vertices > 0 && AllFinite(data_.mean_vertices_m), "mean vertices missing or not finite");
  Require(data_.length_basis.rows() == 3 * num_vertices && data_.length_basis.cols() == num_bones &&
              AllFinite(data_.length_basis),
          "length basis must be finite, (3 x vertices) by bones");
  Require(data_.shape_basis.rows() == 3 * num_vertices && AllFinite(data_.shape_basis),
          "shape basis must be finite with 3 x vertices rows");
  Require(data_.shape_stddev.size() == data_.shape_basis.cols() && AllFinite(data_.shape_stddev) &&
              (data_.shape_stddev.array() > 0).all(),
          "one positive standard deviation per shape component expected");
  Require((data_.length_components_m.cols() == 0 || data_.length_components_m.rows() == num_bones) &&
              AllFinite(data_.length_components_m),
          "length components must be finite, one row per bone");

  // Skinning weights: compressed rows, bones in range, rows summing to one, and every bone of a
  // row within the BFS distance of the row's heaviest bone.
  Require(static_cast<Eigen::Index>(data_.weight_offsets.size()) == num_vertices + 1 &&
              data_.weight_offsets.front() == 0 &&
              data_.weight_offsets.back() == static_cast<int32_t>(data_.weight_values.size()) &&
              data_.weight_bones.size() == data_.weight_values.size(),
          "weight offsets must have vertices + 1 entries from 0 to the number of weights");
  main_bones_.assign(num_vertices, 0);
  for (Eigen::Index vertex = 0; vertex < num_vertices; ++vertex) {
    const int begin = data_.weight_offsets[vertex];
    const int end = data_.weight_offsets[vertex + 1];
    Require(begin < end, "vertex " + std::to_string(vertex) + " has no skinning weight");
    max_weights_per_vertex_ = std::max(max_weights_per_vertex_, end - begin);
    double sum = 0;
    int main_bone = -1;
    float main_weight = -1;
    for (int k = begin; k < end; ++k) {
      Require(data_.weight_bones[k] >= 0 && data_.weight_bones[k] < num_bones,
              "vertex " + std::to_string(vertex) + " has a weight on bone index " +
                  std::to_string(data_.weight_bones[k]) + " out of range");
      Require(std::isfinite(data_.weight_values[k]),
              "vertex " + std::to_string(vertex) + " has a non-finite weight");
      sum += data_.weight_values[k];
      if (data_.weight_values[k] > main_weight) {
        main_weight = data_.weight_values[k];
        main_bone = data_.weight_bones[k];
      }
    }
    Require(std::abs(sum - 1.0) < 1e-4, "weights of vertex " + std::to_string(vertex) +
                                            " sum to " + std::to_string(sum) + ", not 1");
    for (int k = begin; k < end; ++k) {
      Require(tree_.Distance(main_bone, data_.weight_bones[k]) <= kMaxWeightBoneDistance,
              "vertex " + std::to_string(vertex) + " has a weight on bone '" +
                  tree_.Name(data_.weight_bones[k]) + "', too far from its main bone '" +
                  tree_.Name(main_bone) + "'");
    }
    main_bones_[vertex] = main_bone;
  }
  for (const std::vector<int>& face : data_.faces) {
    Require(face.size() >= 3, "a face has fewer than 3 vertices");
    for (int index : face) {
      Require(index >= 0 && index < num_vertices, "a face refers to vertex " +
                                                      std::to_string(index) + ", out of range");
    }
  }
  for (const auto* regressor : {&data_.head_regressor, &data_.tail_regressor}) {
    Require(regressor->empty() || static_cast<int>(regressor->size()) == num_bones,
            "landmark regressors need one entry per bone");
    for (const auto& list : *regressor) {
      double sum = 0;
      for (const auto& [vertex, weight] : list) {
        Require(vertex >= 0 && vertex < num_vertices && std::isfinite(weight), "landmark regressor out of range");
        sum += weight;
      }
      Require(std::abs(sum - 1) < 1e-6, "landmark regressor weights must sum to 1");
    }
  }
  mean_vertices_float_ =
      Eigen::Map<const Eigen::VectorXd>(data_.mean_vertices_m.data(), 3 * num_vertices)
          .cast<float>();
}

size_t BodyModel::MemoryBytes() const {
  size_t bytes = data_.mean_vertices_m.size() * sizeof(double) +
                 mean_vertices_float_.size() * sizeof(float) +
                 data_.length_basis.size() * sizeof(float) +
                 data_.shape_basis.size() * sizeof(float) +
                 data_.weight_offsets.size() * sizeof(int32_t) +
                 data_.weight_bones.size() * sizeof(int32_t) +
                 data_.weight_values.size() * sizeof(float) + main_bones_.size() * sizeof(int);
  for (const std::vector<int>& face : data_.faces) bytes += face.size() * sizeof(int);
  return bytes;
}

Eigen::Quaterniond StandardBoneRotation(const Eigen::Vector3d& head_to_tail_in_model,
                                        const Eigen::Vector3d& forward_in_model,
                                        const Eigen::Vector3d& up_in_model) {
  if (!(head_to_tail_in_model.norm() > 0)) {
    throw std::invalid_argument("StandardBoneRotation: zero-length bone direction");
  }
  const Eigen::Vector3d y = head_to_tail_in_model.normalized();
  Eigen::Vector3d x = y.cross(forward_in_model);
  if (x.norm() < 0.3) x = y.cross(-up_in_model);
  x.normalize();
  const Eigen::Vector3d z = x.cross(y);
  Eigen::Matrix3d rotation;
  rotation << x, y, z;
  return Eigen::Quaterniond(rotation).normalized();
}

BodyShape BodyShape::Mean(const BodyModel& model) {
  BodyShape shape;
  shape.bone_lengths_m = model.MeanBoneLengths();
  shape.shape = Eigen::VectorXd::Zero(model.NumShapeComponents());
  return shape;
}

void BodyShape::CheckFor(const BodyModel& model) const {
  if (bone_lengths_m.size() != model.NumBones() || shape.size() != model.NumShapeComponents()) {
    throw std::invalid_argument("BodyShape: expected " + std::to_string(model.NumBones()) +
                                " bone lengths and " + std::to_string(model.NumShapeComponents()) +
                                " shape scores, got " + std::to_string(bone_lengths_m.size()) +
                                " and " + std::to_string(shape.size()));
  }
  if (!bone_lengths_m.allFinite() || (bone_lengths_m.array() < 0).any() || !shape.allFinite()) {
    throw std::invalid_argument("BodyShape: bone lengths must be finite and >= 0, shape finite");
  }
}

Pose Pose::Rest(const BodyModel& model) {
  Pose pose;
  pose.bone_rotations_rad = Eigen::Matrix3Xd::Zero(3, model.NumBones());
  return pose;
}

void Pose::CheckFor(const BodyModel& model) const {
  if (bone_rotations_rad.cols() != model.NumBones()) {
    throw std::invalid_argument("Pose: expected " + std::to_string(model.NumBones()) +
                                " bone rotations, got " +
                                std::to_string(bone_rotations_rad.cols()));
  }
  if (!root_translation_m.allFinite() || !root_rotation_rad.allFinite() ||
      !bone_rotations_rad.allFinite()) {
    throw std::invalid_argument("Pose: non-finite value");
  }
}

}  // namespace mocap
