// Inertial parameters of every bone from the body model's own mesh (issue 8, DESIGN.md "The
// physics prior"): the volume each bone carries, times a body density, with its centre of mass
// and inertia tensor, so that they follow the subject's bone lengths and shape.
//
// How: the template mesh (rest pose) is voxelised on a regular grid: each column of voxels along
// one axis is crossed with every triangle, and a voxel is inside where the winding number of the
// crossings below it is positive (robust to the few open seams a scan-like mesh has; a column
// whose crossings do not balance is filled by parity instead and counted in the report). Each
// inside voxel's mass goes to bones by the skinning weights of its nearest mesh vertex. Mass,
// first and second moments add up exactly per voxel (each voxel a small solid cube), so the
// per-bone sums are the mass properties of that bone's share of the solid. The whole closed
// mesh's exact polyhedral mass properties (divergence theorem over tetrahedra) check them.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>

#include "core/rigid_transform.h"
#include "model/body_model.h"

namespace mocap {

// Mass properties of one rigid body in some frame.
struct MassProperties {
  double mass_kg = 0;
  // Centre of mass.
  Eigen::Vector3d centre_of_mass_m = Eigen::Vector3d::Zero();
  // Inertia tensor about the centre of mass, in the frame's axes (kg m²).
  Eigen::Matrix3d inertia_kg_m2 = Eigen::Matrix3d::Zero();

  // The same body seen from another frame: `target_from_source` maps this frame to the target.
  MassProperties Transformed(const RigidTransformd& target_from_source) const;
};

// Adds bodies (masses, combined centre, parallel-axis theorem); all in one frame.
MassProperties Combined(const std::vector<MassProperties>& parts);

struct InertiaOptions {
  // Body density, kg/m³ (the whole body's mean; published values are about 1,000 to 1,060).
  double density_kg_m3 = 1030;
  // Edge of a voxel, metres.
  double voxel_size_m = 0.008;
  bool Check() const;  // logs each violated constraint and returns false
};

// A triangle mesh whose vertices carry sparse bone weights (each vertex's weights sum to 1),
// in the compressed-row layout of BodyModelData.
struct WeightedMesh {
  Eigen::Matrix3Xd vertices_m;
  std::vector<std::array<int, 3>> triangles;
  std::vector<int> weight_offsets;
  std::vector<int> weight_bones;
  std::vector<double> weight_values;
  int num_bones = 0;
};

// What the voxelisation saw, for reports and tests.
struct VoxelReport {
  int inside_voxels = 0;
  // Columns whose crossings do not balance (open mesh there), filled by parity.
  int unbalanced_columns = 0;
  int columns = 0;
  double voxel_volume_m3 = 0;
};

// Per-bone mass properties (in the mesh's frame) of the solid the closed mesh bounds, shared
// by the nearest vertex's weights. Throws std::invalid_argument on a malformed mesh or options.
std::vector<MassProperties> VoxelMassProperties(const WeightedMesh& mesh, const InertiaOptions& options,
                                                VoxelReport* report = nullptr);

// Exact mass properties of the solid a closed, outward-oriented triangle mesh bounds, at
// uniform density (divergence theorem: signed tetrahedra from the origin to each triangle).
MassProperties PolyhedronMassProperties(const Eigen::Matrix3Xd& vertices_m,
                                        const std::vector<std::array<int, 3>>& triangles, double density_kg_m3);

// The model's faces as triangles (quads and polygons fanned from their first vertex).
std::vector<std::array<int, 3>> Triangulate(const std::vector<std::vector<int>>& faces);

// Number of edges used by one face only (0 for a closed mesh).
int CountBoundaryEdges(const std::vector<std::array<int, 3>>& triangles);

// Inertial parameters of every bone of a subject, each in its own rest frame.
struct BodyInertia {
  // Per bone: centre of mass in the bone's frame (origin at its head) and inertia about it in
  // the bone's axes. The frame is the bone's, so these hold in every pose.
  std::vector<MassProperties> bones;
  double total_mass_kg = 0;
  // The whole closed template's volume from the divergence theorem (exact for the mesh), and
  // the voxels' total (what the bones' masses add up to), m³.
  double mesh_volume_m3 = 0;
  double voxel_volume_m3 = 0;
  VoxelReport voxels;
};

// The subject's template mesh (rest pose, model frame) with the model's skinning weights.
WeightedMesh SubjectMesh(const BodyModel& model, const BodyShape& shape);

// Voxelises the subject's template and expresses each bone's share in its rest frame.
BodyInertia ComputeBodyInertia(const BodyModel& model, const BodyShape& shape, const InertiaOptions& options);

// Segment mass fractions of the whole body from de Leva (1996), "Adjustments to
// Zatsiorsky-Seluyanov's segment inertia parameters", J. Biomech. 29(9), Table 4.
struct SegmentFraction {
  const char* segment;
  double male;
  double female;
};
const std::vector<SegmentFraction>& DeLevaMassFractions();

// The model's bones that make up each de Leva segment (cmu_mb names; one side for the limbs,
// which the table gives per limb): "Head" (head and neck), "Trunk", "UpperArm", "Forearm",
// "Hand", "Thigh", "Shank", "Foot". `side` is "Left" or "Right".
std::vector<int> SegmentBones(const BodyModel& model, const std::string& segment, const std::string& side);

}  // namespace mocap
