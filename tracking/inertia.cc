#include "tracking/inertia.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>
#include <string>
#include <utility>

#include "core/log.h"
#include "model/skinning.h"

namespace mocap {

namespace {

// Mass, first moment and second moment (∫ x xᵀ dm) of a body; sums of these are exact.
struct Moments {
  double mass = 0;
  Eigen::Vector3d first = Eigen::Vector3d::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();

  MassProperties ToMassProperties() const {
    MassProperties result;
    result.mass_kg = mass;
    if (mass <= 0) return result;
    result.centre_of_mass_m = first / mass;
    // Second moment about the centre, then the inertia tensor I = tr(C)·1 − C.
    const Eigen::Matrix3d central = second - mass * result.centre_of_mass_m * result.centre_of_mass_m.transpose();
    result.inertia_kg_m2 = central.trace() * Eigen::Matrix3d::Identity() - central;
    return result;
  }
};

// One surface crossing of a voxel column.
struct Crossing {
  int column = 0;
  double height = 0;
  int winding = 0;  // +1 entering the solid (going up), -1 leaving
};

// Nearest mesh vertex of a point, through a uniform grid of buckets.
class NearestVertex {
 public:
  NearestVertex(const Eigen::Matrix3Xd& vertices, double cell_m) : vertices_(vertices), cell_(cell_m) {
    lower_ = vertices.rowwise().minCoeff();
    const Eigen::Vector3d upper = vertices.rowwise().maxCoeff();
    for (int axis = 0; axis < 3; ++axis) {
      size_[axis] = std::max(1, static_cast<int>(std::ceil((upper[axis] - lower_[axis]) / cell_)) + 1);
    }
    buckets_.resize(static_cast<size_t>(size_[0]) * size_[1] * size_[2]);
    for (Eigen::Index v = 0; v < vertices.cols(); ++v) {
      buckets_[Index(Cell(vertices.col(v)))].push_back(static_cast<int>(v));
    }
  }

  int Find(const Eigen::Vector3d& point) const {
    const Eigen::Vector3i centre = Cell(point);
    int best = -1;
    double best_squared = std::numeric_limits<double>::infinity();
    const int max_ring = std::max({size_[0], size_[1], size_[2]});
    for (int ring = 0; ring <= max_ring; ++ring) {
      // Every point outside the rings searched so far is at least (ring - 1) cells away.
      const double reach = std::max(0, ring - 1) * cell_;
      if (best >= 0 && reach * reach > best_squared) break;
      for (int i = centre[0] - ring; i <= centre[0] + ring; ++i) {
        for (int j = centre[1] - ring; j <= centre[1] + ring; ++j) {
          for (int k = centre[2] - ring; k <= centre[2] + ring; ++k) {
            const bool on_shell = std::abs(i - centre[0]) == ring || std::abs(j - centre[1]) == ring ||
                                  std::abs(k - centre[2]) == ring;
            if (!on_shell || i < 0 || j < 0 || k < 0 || i >= size_[0] || j >= size_[1] || k >= size_[2]) continue;
            for (int v : buckets_[Index(Eigen::Vector3i(i, j, k))]) {
              const double squared = (vertices_.col(v) - point).squaredNorm();
              if (squared < best_squared) best_squared = squared, best = v;
            }
          }
        }
      }
    }
    return best;
  }

 private:
  Eigen::Vector3i Cell(const Eigen::Vector3d& point) const {
    Eigen::Vector3i cell;
    for (int axis = 0; axis < 3; ++axis) {
      cell[axis] = std::clamp(static_cast<int>(std::floor((point[axis] - lower_[axis]) / cell_)), 0, size_[axis] - 1);
    }
    return cell;
  }
  size_t Index(const Eigen::Vector3i& cell) const {
    return (static_cast<size_t>(cell[0]) * size_[1] + cell[1]) * size_[2] + cell[2];
  }

  const Eigen::Matrix3Xd& vertices_;
  double cell_;
  Eigen::Vector3d lower_;
  int size_[3] = {1, 1, 1};
  std::vector<std::vector<int>> buckets_;
};

}  // namespace

MassProperties MassProperties::Transformed(const RigidTransformd& target_from_source) const {
  MassProperties result;
  result.mass_kg = mass_kg;
  const Eigen::Matrix3d rotation = target_from_source.RotationMatrix();
  result.centre_of_mass_m = target_from_source * centre_of_mass_m;
  result.inertia_kg_m2 = rotation * inertia_kg_m2 * rotation.transpose();
  return result;
}

MassProperties Combined(const std::vector<MassProperties>& parts) {
  Moments sum;
  for (const MassProperties& part : parts) {
    const Eigen::Matrix3d central = 0.5 * part.inertia_kg_m2.trace() * Eigen::Matrix3d::Identity() - part.inertia_kg_m2;
    sum.mass += part.mass_kg;
    sum.first += part.mass_kg * part.centre_of_mass_m;
    sum.second += central + part.mass_kg * part.centre_of_mass_m * part.centre_of_mass_m.transpose();
  }
  return sum.ToMassProperties();
}

bool InertiaOptions::Check() const {
  bool ok = true;
  if (!(density_kg_m3 > 0)) spdlog::error("inertia options: density_kg_m3 must be positive"), ok = false;
  if (!(voxel_size_m > 0)) spdlog::error("inertia options: voxel_size_m must be positive"), ok = false;
  return ok;
}

std::vector<std::array<int, 3>> Triangulate(const std::vector<std::vector<int>>& faces) {
  std::vector<std::array<int, 3>> triangles;
  for (const std::vector<int>& face : faces) {
    for (size_t k = 1; k + 1 < face.size(); ++k) triangles.push_back({face[0], face[k], face[k + 1]});
  }
  return triangles;
}

int CountBoundaryEdges(const std::vector<std::array<int, 3>>& triangles) {
  std::map<std::pair<int, int>, int> uses;
  for (const std::array<int, 3>& triangle : triangles) {
    for (int k = 0; k < 3; ++k) {
      const int a = triangle[k], b = triangle[(k + 1) % 3];
      ++uses[{std::min(a, b), std::max(a, b)}];
    }
  }
  int boundary = 0;
  for (const auto& [edge, count] : uses) boundary += count == 1;
  return boundary;
}

MassProperties PolyhedronMassProperties(const Eigen::Matrix3Xd& vertices_m,
                                        const std::vector<std::array<int, 3>>& triangles, double density_kg_m3) {
  Moments sum;
  for (const std::array<int, 3>& triangle : triangles) {
    const Eigen::Vector3d a = vertices_m.col(triangle[0]), b = vertices_m.col(triangle[1]), c = vertices_m.col(triangle[2]);
    // The tetrahedron (0, a, b, c): signed volume det[a b c] / 6, centroid (a + b + c) / 4 and
    // ∫ x xᵀ dV = V/20 · (a aᵀ + b bᵀ + c cᵀ + s sᵀ) with s = a + b + c.
    const double volume = a.dot(b.cross(c)) / 6;
    const Eigen::Vector3d s = a + b + c;
    sum.mass += density_kg_m3 * volume;
    sum.first += density_kg_m3 * volume * s / 4;
    sum.second += density_kg_m3 * volume / 20 *
                  (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose());
  }
  return sum.ToMassProperties();
}

std::vector<MassProperties> VoxelMassProperties(const WeightedMesh& mesh, const InertiaOptions& options,
                                                VoxelReport* report) {
  if (!options.Check()) throw std::invalid_argument("VoxelMassProperties: invalid options (see above)");
  const Eigen::Index num_vertices = mesh.vertices_m.cols();
  if (num_vertices == 0 || mesh.triangles.empty()) throw std::invalid_argument("VoxelMassProperties: empty mesh");
  if (static_cast<Eigen::Index>(mesh.weight_offsets.size()) != num_vertices + 1 ||
      mesh.weight_bones.size() != mesh.weight_values.size() ||
      mesh.weight_offsets.back() != static_cast<int>(mesh.weight_bones.size())) {
    throw std::invalid_argument("VoxelMassProperties: weights do not match the vertices");
  }
  for (int bone : mesh.weight_bones) {
    if (bone < 0 || bone >= mesh.num_bones) throw std::invalid_argument("VoxelMassProperties: weight on a bone out of range");
  }
  for (const std::array<int, 3>& triangle : mesh.triangles) {
    for (int v : triangle) {
      if (v < 0 || v >= num_vertices) throw std::invalid_argument("VoxelMassProperties: triangle vertex out of range");
    }
  }

  // The grid: columns along z over the x-y bounding box, shifted by odd fractions of a voxel
  // so that no column centre falls exactly on a mesh edge of axis-aligned shapes.
  const double h = options.voxel_size_m;
  const Eigen::Vector3d lower = mesh.vertices_m.rowwise().minCoeff().transpose().array() - h;
  const Eigen::Vector3d upper = mesh.vertices_m.rowwise().maxCoeff().transpose().array() + h;
  // Different shifts in x and y keep column centres off diagonals (x = y) too.
  const double shift_x = 0.5 + 1.234567e-4, shift_y = 0.5 + 2.718281e-4;
  const int nx = static_cast<int>(std::ceil((upper.x() - lower.x()) / h));
  const int ny = static_cast<int>(std::ceil((upper.y() - lower.y()) / h));
  const int nz = static_cast<int>(std::ceil((upper.z() - lower.z()) / h));
  auto column_x = [&](int i) { return lower.x() + (i + shift_x) * h; };
  auto column_y = [&](int j) { return lower.y() + (j + shift_y) * h; };

  // Every triangle crosses the columns whose centres its x-y projection covers.
  std::vector<Crossing> crossings;
  for (const std::array<int, 3>& triangle : mesh.triangles) {
    const Eigen::Vector3d a = mesh.vertices_m.col(triangle[0]), b = mesh.vertices_m.col(triangle[1]),
                          c = mesh.vertices_m.col(triangle[2]);
    const double area2 = (b.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (b.y() - a.y());
    if (area2 == 0) continue;  // seen edge-on from below: no column crosses it
    const int i_begin = std::max(0, static_cast<int>(std::ceil((std::min({a.x(), b.x(), c.x()}) - lower.x()) / h - shift_x)));
    const int i_end = std::min(nx - 1, static_cast<int>(std::floor((std::max({a.x(), b.x(), c.x()}) - lower.x()) / h - shift_x)));
    const int j_begin = std::max(0, static_cast<int>(std::ceil((std::min({a.y(), b.y(), c.y()}) - lower.y()) / h - shift_y)));
    const int j_end = std::min(ny - 1, static_cast<int>(std::floor((std::max({a.y(), b.y(), c.y()}) - lower.y()) / h - shift_y)));
    for (int i = i_begin; i <= i_end; ++i) {
      for (int j = j_begin; j <= j_end; ++j) {
        const double x = column_x(i), y = column_y(j);
        // Barycentric coordinates of the column in the projected triangle.
        const double wa = ((b.x() - x) * (c.y() - y) - (c.x() - x) * (b.y() - y)) / area2;
        const double wb = ((c.x() - x) * (a.y() - y) - (a.x() - x) * (c.y() - y)) / area2;
        const double wc = 1 - wa - wb;
        if (wa < 0 || wb < 0 || wc < 0) continue;
        // Counter-clockwise seen from above means the outward normal points up: leaving.
        crossings.push_back({i * ny + j, wa * a.z() + wb * b.z() + wc * c.z(), area2 > 0 ? -1 : 1});
      }
    }
  }
  std::sort(crossings.begin(), crossings.end(), [](const Crossing& left, const Crossing& right) {
    return left.column != right.column ? left.column < right.column : left.height < right.height;
  });

  // Fill the columns, then share each inside voxel by its nearest vertex's weights.
  // Buckets of about one vertex each where the vertices were spread through the box.
  const Eigen::Vector3d extent = mesh.vertices_m.rowwise().maxCoeff() - mesh.vertices_m.rowwise().minCoeff();
  const double spread_m = std::cbrt((extent.array() + h).prod() / static_cast<double>(num_vertices));
  NearestVertex nearest(mesh.vertices_m, std::max(4 * h, spread_m));
  std::vector<Moments> moments(mesh.num_bones);
  const double voxel_mass = options.density_kg_m3 * h * h * h;
  // A solid cube's own second moment about its centre: m h²/12 on the diagonal.
  const Eigen::Matrix3d voxel_second = voxel_mass * h * h / 12 * Eigen::Matrix3d::Identity();
  VoxelReport local;
  for (size_t begin = 0; begin < crossings.size();) {
    size_t end = begin;
    int total_winding = 0;
    while (end < crossings.size() && crossings[end].column == crossings[begin].column) total_winding += crossings[end++].winding;
    ++local.columns;
    const bool balanced = total_winding == 0;
    local.unbalanced_columns += !balanced;
    const int column = crossings[begin].column;
    const double x = column_x(column / ny), y = column_y(column % ny);
    int winding = 0;
    for (size_t k = begin; k + 1 < end; ++k) {
      winding += balanced ? crossings[k].winding : 1;
      const bool inside = balanced ? winding > 0 : (k - begin) % 2 == 0;
      if (!inside) continue;
      const int k_begin = std::max(0, static_cast<int>(std::ceil((crossings[k].height - lower.z()) / h - 0.5)));
      const int k_end = std::min(nz - 1, static_cast<int>(std::ceil((crossings[k + 1].height - lower.z()) / h - 0.5)) - 1);
      for (int voxel = k_begin; voxel <= k_end; ++voxel) {
        const Eigen::Vector3d centre(x, y, lower.z() + (voxel + 0.5) * h);
        const int v = nearest.Find(centre);
        for (int w = mesh.weight_offsets[v]; w < mesh.weight_offsets[v + 1]; ++w) {
          const double share = mesh.weight_values[w];
          Moments& bone = moments[mesh.weight_bones[w]];
          bone.mass += share * voxel_mass;
          bone.first += share * voxel_mass * centre;
          bone.second += share * (voxel_mass * centre * centre.transpose() + voxel_second);
        }
        ++local.inside_voxels;
      }
    }
    begin = end;
  }
  local.voxel_volume_m3 = local.inside_voxels * h * h * h;
  if (report != nullptr) *report = local;
  std::vector<MassProperties> result;
  for (const Moments& bone : moments) result.push_back(bone.ToMassProperties());
  return result;
}

WeightedMesh SubjectMesh(const BodyModel& model, const BodyShape& shape) {
  shape.CheckFor(model);
  const BodyModelData& data = model.Data();
  WeightedMesh mesh;
  mesh.num_bones = model.NumBones();
  mesh.vertices_m.resize(3, model.NumVertices());
  for (int v = 0; v < model.NumVertices(); ++v) {
    mesh.vertices_m.col(v) = TemplateVertex(model, v, shape.bone_lengths_m.data(), shape.shape.data());
  }
  mesh.triangles = Triangulate(data.faces);
  mesh.weight_offsets.assign(data.weight_offsets.begin(), data.weight_offsets.end());
  mesh.weight_bones.assign(data.weight_bones.begin(), data.weight_bones.end());
  mesh.weight_values.assign(data.weight_values.begin(), data.weight_values.end());
  return mesh;
}

BodyInertia ComputeBodyInertia(const BodyModel& model, const BodyShape& shape, const InertiaOptions& options) {
  const WeightedMesh mesh = SubjectMesh(model, shape);
  BodyInertia result;
  const std::vector<MassProperties> in_model = VoxelMassProperties(mesh, options, &result.voxels);
  std::vector<RigidTransformd> model_from_bone_rest(model.NumBones());
  RestSkeleton(model, shape.bone_lengths_m.data(), model_from_bone_rest.data());
  for (int bone = 0; bone < model.NumBones(); ++bone) {
    result.bones.push_back(in_model[bone].Transformed(model_from_bone_rest[bone].Inverse()));
    result.total_mass_kg += in_model[bone].mass_kg;
  }
  result.mesh_volume_m3 = PolyhedronMassProperties(mesh.vertices_m, mesh.triangles, 1.0).mass_kg;
  result.voxel_volume_m3 = result.voxels.voxel_volume_m3;
  return result;
}

const std::vector<SegmentFraction>& DeLevaMassFractions() {
  // Percent of body mass per segment (one limb), adult males and females.
  static const std::vector<SegmentFraction> fractions = {
      {"Head", 0.0694, 0.0668},     {"Trunk", 0.4346, 0.4257}, {"UpperArm", 0.0271, 0.0255},
      {"Forearm", 0.0162, 0.0138},  {"Hand", 0.0061, 0.0056},  {"Thigh", 0.1416, 0.1478},
      {"Shank", 0.0433, 0.0481},    {"Foot", 0.0137, 0.0129}};
  return fractions;
}

std::vector<int> SegmentBones(const BodyModel& model, const std::string& segment, const std::string& side) {
  const KinematicTree& tree = model.Tree();
  auto subtree = [&tree](const std::string& name) {
    std::vector<int> bones;
    const std::optional<int> top = tree.Find(name);
    if (!top) return bones;
    std::vector<int> stack = {*top};
    while (!stack.empty()) {
      const int bone = stack.back();
      stack.pop_back();
      bones.push_back(bone);
      for (int child : tree.Children(bone)) stack.push_back(child);
    }
    return bones;
  };
  auto one = [&tree](const std::string& name) {
    const std::optional<int> bone = tree.Find(name);
    return bone ? std::vector<int>{*bone} : std::vector<int>{};
  };
  if (segment == "Head") return subtree("Neck");
  if (segment == "UpperArm") return one(side + "Arm");
  if (segment == "Forearm") return one(side + "ForeArm");
  if (segment == "Hand") return subtree(side + "Hand");
  if (segment == "Thigh") return one(side + "UpLeg");
  if (segment == "Shank") return one(side + "Leg");
  if (segment == "Foot") return subtree(side + "Foot");
  if (segment == "Trunk") {
    // Everything the other segments do not hold: pelvis, spine, collar bones.
    std::vector<bool> taken(model.NumBones(), false);
    for (const char* limb : {"UpperArm", "Forearm", "Hand", "Thigh", "Shank", "Foot"}) {
      for (const char* either : {"Left", "Right"}) {
        for (int bone : SegmentBones(model, limb, either)) taken[bone] = true;
      }
    }
    for (int bone : subtree("Neck")) taken[bone] = true;
    std::vector<int> bones;
    for (int bone = 0; bone < model.NumBones(); ++bone) {
      if (!taken[bone]) bones.push_back(bone);
    }
    return bones;
  }
  throw std::invalid_argument("SegmentBones: unknown segment " + segment);
}

}  // namespace mocap
