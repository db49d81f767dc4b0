#include "model/synthetic_body.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "core/geometry.h"
#include "core/log.h"

namespace mocap {
namespace {

// The cmu_mb rig of the MakeHuman default subject: head and tail of each bone in metres, model
// frame (Y up, facing +Z), root head at the origin. Parents come before children.
struct BoneSpec {
  const char* name;
  const char* parent;
  double head[3];
  double tail[3];
  double radius_m;
};

constexpr BoneSpec kBones[] = {
    {"Hips", "", {0.000, 0.000, 0.000}, {0.000, 0.046, -0.024}, 0.15},
    {"LHipJoint", "Hips", {0.000, 0.000, 0.000}, {0.110, -0.024, -0.002}, 0.11},
    {"LowerBack", "Hips", {0.000, 0.046, -0.024}, {0.000, 0.207, 0.011}, 0.13},
    {"RHipJoint", "Hips", {0.000, 0.000, 0.000}, {-0.110, -0.024, -0.002}, 0.11},
    {"LeftUpLeg", "LHipJoint", {0.110, -0.024, -0.002}, {0.158, -0.442, 0.018}, 0.075},
    {"Spine", "LowerBack", {0.000, 0.207, 0.011}, {0.000, 0.360, -0.022}, 0.13},
    {"RightUpLeg", "RHipJoint", {-0.110, -0.024, -0.002}, {-0.158, -0.442, 0.018}, 0.075},
    {"LeftLeg", "LeftUpLeg", {0.158, -0.442, 0.018}, {0.220, -0.817, -0.015}, 0.05},
    {"Spine1", "Spine", {0.000, 0.360, -0.022}, {0.000, 0.516, -0.008}, 0.14},
    {"RightLeg", "RightUpLeg", {-0.158, -0.442, 0.018}, {-0.220, -0.817, -0.015}, 0.05},
    {"LeftFoot", "LeftLeg", {0.220, -0.817, -0.015}, {0.231, -0.873, 0.121}, 0.04},
    {"LeftShoulder", "Spine1", {0.027, 0.446, 0.055}, {0.168, 0.452, 0.000}, 0.06},
    {"Neck", "Spine1", {0.000, 0.516, -0.008}, {0.000, 0.571, -0.003}, 0.055},
    {"RightShoulder", "Spine1", {-0.027, 0.446, 0.055}, {-0.168, 0.452, 0.000}, 0.06},
    {"RightFoot", "RightLeg", {-0.220, -0.817, -0.015}, {-0.231, -0.873, 0.121}, 0.04},
    {"LeftToeBase", "LeftFoot", {0.231, -0.873, 0.121}, {0.232, -0.873, 0.141}, 0.035},
    {"LeftArm", "LeftShoulder", {0.168, 0.452, 0.000}, {0.313, 0.277, -0.001}, 0.045},
    {"Neck1", "Neck", {0.000, 0.571, -0.003}, {0.000, 0.625, 0.002}, 0.055},
    {"RightArm", "RightShoulder", {-0.168, 0.452, 0.000}, {-0.313, 0.277, -0.001}, 0.045},
    {"RightToeBase", "RightFoot", {-0.231, -0.873, 0.121}, {-0.232, -0.873, 0.141}, 0.035},
    {"LeftForeArm", "LeftArm", {0.313, 0.277, -0.001}, {0.431, 0.172, 0.161}, 0.035},
    {"Head", "Neck1", {0.000, 0.625, 0.002}, {0.000, 0.768, -0.006}, 0.09},
    {"RightForeArm", "RightArm", {-0.313, 0.277, -0.001}, {-0.431, 0.172, 0.161}, 0.035},
    {"LeftHand", "LeftForeArm", {0.431, 0.172, 0.161}, {0.429, 0.150, 0.182}, 0.03},
    {"RightHand", "RightForeArm", {-0.431, 0.172, 0.161}, {-0.429, 0.150, 0.182}, 0.03},
    {"LThumb", "LeftHand", {0.420, 0.158, 0.199}, {0.409, 0.153, 0.223}, 0.01},
    {"LeftFingerBase", "LeftHand", {0.429, 0.150, 0.182}, {0.450, 0.130, 0.250}, 0.025},
    {"RThumb", "RightHand", {-0.420, 0.158, 0.199}, {-0.409, 0.153, 0.223}, 0.01},
    {"RightFingerBase", "RightHand", {-0.429, 0.150, 0.182}, {-0.450, 0.130, 0.250}, 0.025},
    {"LeftHandFinger1", "LeftFingerBase", {0.450, 0.130, 0.250}, {0.453, 0.117, 0.271}, 0.02},
    {"RightHandFinger1", "RightFingerBase", {-0.450, 0.130, 0.250}, {-0.453, 0.117, 0.271}, 0.02},
};
constexpr int kNumBones = static_cast<int>(sizeof(kBones) / sizeof(kBones[0]));

Eigen::Vector3d ToVector(const double* values) { return {values[0], values[1], values[2]}; }

// The name shared by a left/right pair ("LeftArm" and "RightArm" give "Arm"), so that the shape
// basis is symmetric.
std::string SymmetricName(const std::string& name) {
  for (const char* prefix : {"Left", "Right"}) {
    if (name.rfind(prefix, 0) == 0) return name.substr(std::string(prefix).size());
  }
  if (name.size() > 1 && (name[0] == 'L' || name[0] == 'R') && std::isupper(name[1])) return name.substr(1);
  return name;
}

// A deterministic number in [-1, 1] from a name and an index (FNV-1a, then a mix).
double HashToUnit(const std::string& name, uint32_t index, uint32_t seed) {
  uint64_t hash = 1469598103934665603ull ^ seed;
  for (char c : name) hash = (hash ^ static_cast<uint8_t>(c)) * 1099511628211ull;
  hash = (hash ^ index) * 1099511628211ull;
  hash ^= hash >> 33;
  hash *= 0xff51afd7ed558ccdull;
  hash ^= hash >> 33;
  return static_cast<double>(hash % 2000001) / 1000000.0 - 1.0;
}

}  // namespace

bool SyntheticBodyOptions::Check() const {
  bool ok = true;
  auto require = [&ok](bool condition, const char* message) {
    if (!condition) {
      spdlog::error("SyntheticBodyOptions: {}", message);
      ok = false;
    }
  };
  require(vertices_per_ring >= 3, "vertices_per_ring must be at least 3");
  require(num_rings >= 2 * kNumBones, "num_rings must be at least 2 per bone (62)");
  require(max_weights_per_vertex >= 1, "max_weights_per_vertex must be at least 1");
  require(num_shape_components >= 0, "num_shape_components must be >= 0");
  require(weight_falloff_m > 0, "weight_falloff_m must be positive");
  return ok;
}

BodyModel MakeSyntheticBody(const SyntheticBodyOptions& options) {
  if (!options.Check()) throw std::invalid_argument("MakeSyntheticBody: invalid options");
  BodyModelData data;
  data.name = "synthetic humanoid (procedural, cmu_mb skeleton; not learned)";
  data.up_in_model = Eigen::Vector3d::UnitY();
  data.forward_in_model = Eigen::Vector3d::UnitZ();

  // Skeleton.
  std::vector<Eigen::Vector3d> heads(kNumBones), tails(kNumBones);
  data.child_offsets = Eigen::Matrix3Xd::Zero(3, kNumBones);
  data.mean_bone_lengths_m.resize(kNumBones);
  for (int bone = 0; bone < kNumBones; ++bone) {
    const BoneSpec& spec = kBones[bone];
    data.bone_names.push_back(spec.name);
    heads[bone] = ToVector(spec.head);
    tails[bone] = ToVector(spec.tail);
    data.mean_bone_lengths_m[bone] = (tails[bone] - heads[bone]).norm();
    data.rest_rotations.push_back(StandardBoneRotation(tails[bone] - heads[bone], data.forward_in_model, data.up_in_model));
    int parent = -1;
    for (int other = 0; other < bone; ++other) {
      if (std::string(kBones[other].name) == spec.parent) parent = other;
    }
    data.bone_parents.push_back(parent);
    if (parent >= 0) {
      data.child_offsets.col(bone) = (heads[bone] - heads[parent]) / data.mean_bone_lengths_m[parent];
    }
  }
  const KinematicTree tree(data.bone_names, data.bone_parents);

  // Rings per bone in proportion to length (largest remainder), at least two each.
  const double total_length = data.mean_bone_lengths_m.sum();
  std::vector<int> rings(kNumBones, 2);
  const int spare = options.num_rings - 2 * kNumBones;
  std::vector<double> remainders(kNumBones);
  int assigned = 0;
  for (int bone = 0; bone < kNumBones; ++bone) {
    const double share = spare * data.mean_bone_lengths_m[bone] / total_length;
    rings[bone] += static_cast<int>(share);
    assigned += static_cast<int>(share);
    remainders[bone] = share - std::floor(share);
  }
  std::vector<int> by_remainder(kNumBones);
  std::iota(by_remainder.begin(), by_remainder.end(), 0);
  std::stable_sort(by_remainder.begin(), by_remainder.end(),
                   [&](int a, int b) { return remainders[a] > remainders[b]; });
  for (int i = 0; i < spare - assigned; ++i) ++rings[by_remainder[i % kNumBones]];

  // Vertices: tubes around each bone; the length basis is the exact derivative of each vertex's
  // construction head_b(ℓ) + t·ℓ_b·y_b + radial offset.
  const int per_ring = options.vertices_per_ring;
  const int num_vertices = per_ring * options.num_rings;
  const int num_components = options.num_shape_components;
  data.mean_vertices_m.resize(3, num_vertices);
  data.length_basis = Eigen::MatrixXf::Zero(3 * num_vertices, kNumBones);
  data.shape_basis = Eigen::MatrixXf::Zero(3 * num_vertices, num_components);
  data.shape_stddev = Eigen::VectorXd::Ones(num_components);
  std::vector<int> vertex_bone(num_vertices);
  int vertex = 0;
  for (int bone = 0; bone < kNumBones; ++bone) {
    const Eigen::Matrix3d axes = data.rest_rotations[bone].toRotationMatrix();
    const double length = data.mean_bone_lengths_m[bone];
    const int first_ring_vertex = vertex;
    for (int ring = 0; ring < rings[bone]; ++ring) {
      const double t = (ring + 0.5) / rings[bone];
      const double taper = 1.0 - 0.25 * (2 * t - 1) * (2 * t - 1);
      const double radius = kBones[bone].radius_m * taper;
      for (int k = 0; k < per_ring; ++k, ++vertex) {
        const double angle = 2 * M_PI * k / per_ring;
        const Eigen::Vector3d radial = std::cos(angle) * axes.col(0) + std::sin(angle) * axes.col(2);
        data.mean_vertices_m.col(vertex) = heads[bone] + t * length * axes.col(1) + radius * radial;
        vertex_bone[vertex] = bone;
        // ∂p/∂ℓ: t·y_b for the bone itself, the child offset for each edge on the path to the root.
        data.length_basis.block<3, 1>(3 * vertex, bone) += (t * axes.col(1)).cast<float>();
        for (int child = bone; tree.Parent(child) >= 0; child = tree.Parent(child)) {
          data.length_basis.block<3, 1>(3 * vertex, tree.Parent(child)) +=
              data.child_offsets.col(child).cast<float>();
        }
        // Shape: smooth radial swelling, symmetric between left and right.
        for (int component = 0; component < num_components; ++component) {
          const std::string name = SymmetricName(kBones[bone].name);
          const double amplitude = 0.15 * HashToUnit(name, 2 * component, options.seed);
          const double slope = 0.10 * HashToUnit(name, 2 * component + 1, options.seed);
          data.shape_basis.block<3, 1>(3 * vertex, component) =
              ((amplitude + slope * (2 * t - 1)) * radius * radial).cast<float>();
        }
      }
    }
    // Faces: quads between consecutive rings, and a polygon closing each end.
    for (int ring = 0; ring + 1 < rings[bone]; ++ring) {
      const int start = first_ring_vertex + ring * per_ring;
      for (int k = 0; k < per_ring; ++k) {
        const int next = (k + 1) % per_ring;
        data.faces.push_back({start + k, start + next, start + per_ring + next, start + per_ring + k});
      }
    }
    std::vector<int> head_cap, tail_cap;
    for (int k = 0; k < per_ring; ++k) {
      head_cap.push_back(first_ring_vertex + per_ring - 1 - k);
      tail_cap.push_back(first_ring_vertex + (rings[bone] - 1) * per_ring + k);
    }
    data.faces.push_back(head_cap);
    data.faces.push_back(tail_cap);
  }

  // Skinning weights: Gaussian falloff with the distance to each bone segment, over the bones
  // within the seed's BFS distance, the largest few kept and normalised.
  data.weight_offsets.push_back(0);
  for (int v = 0; v < num_vertices; ++v) {
    const Eigen::Vector3d point = data.mean_vertices_m.col(v);
    const int own_bone = vertex_bone[v];
    const double own_distance = SegmentDistance(point, heads[own_bone], tails[own_bone]);
    std::vector<std::pair<double, int>> candidates;
    for (int bone : tree.BonesWithin(own_bone, BodyModel::kMaxWeightBoneDistance)) {
      const double excess = SegmentDistance(point, heads[bone], tails[bone]) - own_distance;
      // Capped below 1 so the vertex's own bone (weight 1) stays strictly the heaviest.
      const double weight =
          bone == own_bone
              ? 1.0
              : std::min(0.999, std::exp(-std::pow(std::max(0.0, excess) / options.weight_falloff_m, 2)));
      if (bone == own_bone || weight > 1e-3) candidates.emplace_back(weight, bone);
    }
    std::sort(candidates.begin(), candidates.end(), [](const auto& a, const auto& b) {
      return a.first > b.first || (a.first == b.first && a.second < b.second);
    });
    // The own bone has weight 1 before normalisation, so it stays the heaviest.
    candidates.resize(std::min<size_t>(candidates.size(), options.max_weights_per_vertex));
    double sum = 0;
    for (const auto& [weight, bone] : candidates) sum += weight;
    for (const auto& [weight, bone] : candidates) {
      data.weight_bones.push_back(bone);
      data.weight_values.push_back(static_cast<float>(weight / sum));
    }
    data.weight_offsets.push_back(static_cast<int32_t>(data.weight_values.size()));
  }
  return BodyModel(std::move(data));
}

}  // namespace mocap
