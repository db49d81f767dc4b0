#include "tracking/inertia.h"

#include <cmath>
#include <cstdio>
#include <filesystem>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "model/model_io.h"
#include "tests/tracking/default_model.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;

using testing::DefaultModel;
using testing::kSource;

// A box of half extents `half` around the origin, turned by `rotation` and moved by `offset`;
// vertices whose local z is positive carry `top_bone`, the others bone 0.
WeightedMesh BoxMesh(const Eigen::Vector3d& half, const Eigen::Matrix3d& rotation, const Eigen::Vector3d& offset,
                     int top_bone) {
  WeightedMesh mesh;
  mesh.num_bones = top_bone + 1;
  mesh.vertices_m.resize(3, 8);
  for (int v = 0; v < 8; ++v) {
    const Eigen::Vector3d corner((v & 1) ? half.x() : -half.x(), (v & 2) ? half.y() : -half.y(),
                                 (v & 4) ? half.z() : -half.z());
    mesh.vertices_m.col(v) = rotation * corner + offset;
    mesh.weight_offsets.push_back(v);
    mesh.weight_bones.push_back((v & 4) ? top_bone : 0);
    mesh.weight_values.push_back(1.0);
  }
  mesh.weight_offsets.push_back(8);
  // Outward-facing quads (counter-clockwise seen from outside), split into triangles.
  const std::vector<std::vector<int>> quads = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                                               {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  mesh.triangles = Triangulate(quads);
  return mesh;
}

// A closed cylinder along z: radius r, from z = 0 to z = length, `sides` facets around.
WeightedMesh CylinderMesh(double radius, double length, int sides) {
  WeightedMesh mesh;
  mesh.num_bones = 1;
  mesh.vertices_m.resize(3, 2 * sides + 2);
  for (int k = 0; k < sides; ++k) {
    const double angle = 2 * M_PI * k / sides;
    mesh.vertices_m.col(k) = Eigen::Vector3d(radius * std::cos(angle), radius * std::sin(angle), 0);
    mesh.vertices_m.col(sides + k) = Eigen::Vector3d(radius * std::cos(angle), radius * std::sin(angle), length);
  }
  const int bottom = 2 * sides, top = 2 * sides + 1;
  mesh.vertices_m.col(bottom) = Eigen::Vector3d(0, 0, 0);
  mesh.vertices_m.col(top) = Eigen::Vector3d(0, 0, length);
  for (int k = 0; k < sides; ++k) {
    const int next = (k + 1) % sides;
    mesh.triangles.push_back({k, next, sides + next});
    mesh.triangles.push_back({k, sides + next, sides + k});
    mesh.triangles.push_back({bottom, next, k});
    mesh.triangles.push_back({top, sides + k, sides + next});
  }
  for (int v = 0; v <= top; ++v) {
    mesh.weight_offsets.push_back(v);
    mesh.weight_bones.push_back(0);
    mesh.weight_values.push_back(1.0);
  }
  mesh.weight_offsets.push_back(top + 1);
  return mesh;
}

TEST(InertiaTest, BoxIsExactFromPolyhedronAndCloseFromVoxels) {
  const Eigen::Vector3d half(0.15, 0.1, 0.25);
  const Eigen::Matrix3d rotation = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3d offset(0.3, -0.2, 0.5);
  const WeightedMesh mesh = BoxMesh(half, rotation, offset, 0);
  EXPECT_EQ(CountBoundaryEdges(mesh.triangles), 0);
  const double density = 1000;
  const double mass = density * 8 * half.prod();
  const Eigen::Matrix3d inertia_local =
      (mass / 3 * Eigen::Vector3d(half.y() * half.y() + half.z() * half.z(), half.x() * half.x() + half.z() * half.z(),
                                  half.x() * half.x() + half.y() * half.y()))
          .asDiagonal();
  const Eigen::Matrix3d inertia = rotation * inertia_local * rotation.transpose();

  const MassProperties exact = PolyhedronMassProperties(mesh.vertices_m, mesh.triangles, density);
  EXPECT_NEAR(exact.mass_kg, mass, 1e-9 * mass);
  EXPECT_LT((exact.centre_of_mass_m - offset).norm(), 1e-12);
  EXPECT_LT((exact.inertia_kg_m2 - inertia).norm(), 1e-9 * inertia.norm());

  InertiaOptions options;
  options.density_kg_m3 = density;
  options.voxel_size_m = 0.004;
  VoxelReport report;
  const std::vector<MassProperties> voxels = VoxelMassProperties(mesh, options, &report);
  ASSERT_EQ(voxels.size(), 1u);
  EXPECT_EQ(report.unbalanced_columns, 0);
  // A tilted box on a 4 mm grid: the staircase of its surface averages out to well under 1 %.
  EXPECT_NEAR(voxels[0].mass_kg, mass, 0.01 * mass);
  EXPECT_LT((voxels[0].centre_of_mass_m - offset).norm(), 1e-3);
  EXPECT_LT((voxels[0].inertia_kg_m2 - inertia).norm(), 0.02 * inertia.norm());
}

TEST(InertiaTest, CylinderMatchesTheFormulas) {
  const double radius = 0.1, length = 0.4, density = 1050;
  const WeightedMesh mesh = CylinderMesh(radius, length, 256);
  EXPECT_EQ(CountBoundaryEdges(mesh.triangles), 0);
  const double mass = density * M_PI * radius * radius * length;
  const double across = mass * (3 * radius * radius + length * length) / 12, along = mass * radius * radius / 2;
  const MassProperties exact = PolyhedronMassProperties(mesh.vertices_m, mesh.triangles, density);
  // 256 facets hold (256 / 2π) sin(2π / 256) = 99.990 % of the circle's area.
  EXPECT_NEAR(exact.mass_kg, mass, 2e-4 * mass);
  EXPECT_NEAR(exact.centre_of_mass_m.z(), length / 2, 1e-12);
  EXPECT_NEAR(exact.inertia_kg_m2(0, 0), across, 3e-4 * across);
  EXPECT_NEAR(exact.inertia_kg_m2(2, 2), along, 5e-4 * along);

  InertiaOptions options;
  options.density_kg_m3 = density;
  options.voxel_size_m = 0.005;
  const std::vector<MassProperties> voxels = VoxelMassProperties(mesh, options);
  std::printf("cylinder, %.0f mm voxels: mass %+.3f %%, inertia across %+.3f %%, along %+.3f %%\n",
              1000 * options.voxel_size_m, 100 * (voxels[0].mass_kg / mass - 1),
              100 * (voxels[0].inertia_kg_m2(0, 0) / across - 1), 100 * (voxels[0].inertia_kg_m2(2, 2) / along - 1));
  EXPECT_NEAR(voxels[0].mass_kg, mass, 0.01 * mass);
  EXPECT_NEAR(voxels[0].centre_of_mass_m.z(), length / 2, 1e-3);
  EXPECT_NEAR(voxels[0].inertia_kg_m2(0, 0), across, 0.01 * across);
  EXPECT_NEAR(voxels[0].inertia_kg_m2(2, 2), along, 0.03 * along);
  EXPECT_NEAR(voxels[0].inertia_kg_m2(0, 1), 0.0, 0.01 * along);
}

TEST(InertiaTest, WeightsShareTheSolidBetweenBones) {
  // Top corners carry bone 1: the nearest-vertex rule gives each bone one half of the box.
  const Eigen::Vector3d half(0.1, 0.1, 0.2);
  const WeightedMesh mesh = BoxMesh(half, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), 1);
  InertiaOptions options;
  options.density_kg_m3 = 1000;
  options.voxel_size_m = 0.01;
  const std::vector<MassProperties> bones = VoxelMassProperties(mesh, options);
  const double half_mass = 1000 * 4 * half.prod();
  ASSERT_EQ(bones.size(), 2u);
  EXPECT_NEAR(bones[0].mass_kg, half_mass, 1e-9 * half_mass);
  EXPECT_NEAR(bones[1].mass_kg, half_mass, 1e-9 * half_mass);
  EXPECT_NEAR(bones[0].centre_of_mass_m.z(), -half.z() / 2, 1e-9);
  EXPECT_NEAR(bones[1].centre_of_mass_m.z(), half.z() / 2, 1e-9);
  // Together they are the whole box again (parallel-axis theorem in Combined).
  const MassProperties whole = Combined(bones);
  const MassProperties exact = PolyhedronMassProperties(mesh.vertices_m, mesh.triangles, 1000);
  EXPECT_LT((whole.inertia_kg_m2 - exact.inertia_kg_m2).norm(), 1e-9 + 1e-6 * exact.inertia_kg_m2.norm());
}

TEST(InertiaTest, RejectsBadInput) {
  WeightedMesh mesh = BoxMesh(Eigen::Vector3d::Constant(0.1), Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), 0);
  InertiaOptions options;
  options.voxel_size_m = 0;
  EXPECT_THROW(VoxelMassProperties(mesh, options), std::invalid_argument);
  options = InertiaOptions();
  mesh.triangles[0][1] = 99;
  EXPECT_THROW(VoxelMassProperties(mesh, options), std::invalid_argument);
}

// The default model's mean subject: total mass against the closed mesh's volume, and the
// segment fractions against de Leva (1996), printed.
TEST(InertiaTest, DefaultModelMassAndSegmentFractions) {
  const BodyModel& model = DefaultModel();
  const BodyShape shape = BodyShape::Mean(model);
  InertiaOptions options;
  const BodyInertia inertia = ComputeBodyInertia(model, shape, options);
  const WeightedMesh mesh = SubjectMesh(model, shape);
  const int boundary = CountBoundaryEdges(mesh.triangles);
  std::printf("default model: %d boundary edges, %d of %d voxel columns unbalanced\n", boundary,
              inertia.voxels.unbalanced_columns, inertia.voxels.columns);
  std::printf("mass %.2f kg at %.0f kg/m3; voxel volume %.6f m3, closed-mesh volume %.6f m3 (%+.3f %%)\n",
              inertia.total_mass_kg, options.density_kg_m3, inertia.voxel_volume_m3, inertia.mesh_volume_m3,
              100 * (inertia.voxel_volume_m3 / inertia.mesh_volume_m3 - 1));
  EXPECT_NEAR(inertia.voxel_volume_m3, inertia.mesh_volume_m3, 0.02 * inertia.mesh_volume_m3);
  EXPECT_NEAR(inertia.total_mass_kg, options.density_kg_m3 * inertia.voxel_volume_m3, 1e-6 * inertia.total_mass_kg);
  EXPECT_GT(inertia.total_mass_kg, 45);
  EXPECT_LT(inertia.total_mass_kg, 110);

  std::printf("%-10s %8s %8s %8s %8s\n", "segment", "model", "deLeva_m", "deLeva_f", "ratio_m");
  for (const SegmentFraction& reference : DeLevaMassFractions()) {
    for (const char* side : {"Left", "Right"}) {
      double mass = 0;
      for (int bone : SegmentBones(model, reference.segment, side)) mass += inertia.bones[bone].mass_kg;
      const double fraction = mass / inertia.total_mass_kg;
      std::printf("%-10s %8.4f %8.4f %8.4f %8.2f %s\n", reference.segment, fraction, reference.male, reference.female,
                  fraction / reference.male, side);
      // The model's segments end at its joints, not at de Leva's landmarks, so only the
      // proportions are held to: within a factor 1.6 of the nearer of the two columns.
      const double nearer = std::abs(fraction - reference.male) < std::abs(fraction - reference.female) ? reference.male
                                                                                                      : reference.female;
      EXPECT_GT(fraction, nearer / 1.6) << reference.segment;
      EXPECT_LT(fraction, nearer * 1.6) << reference.segment;
      if (std::string(reference.segment) == "Head" || std::string(reference.segment) == "Trunk") break;
    }
  }
  // Every bone carrying mass has its centre near its own bone: within 0.3 m of its head.
  for (int bone = 0; bone < model.NumBones(); ++bone) {
    if (inertia.bones[bone].mass_kg <= 0) continue;
    EXPECT_LT(inertia.bones[bone].centre_of_mass_m.norm(), 0.3) << model.Tree().Name(bone);
    // Inertia tensors are symmetric positive semi-definite and obey the triangle inequality.
    const Eigen::Vector3d principal =
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(inertia.bones[bone].inertia_kg_m2).eigenvalues();
    EXPECT_GE(principal.minCoeff(), 0) << model.Tree().Name(bone);
    EXPECT_LE(principal[2], principal[0] + principal[1] + 1e-12) << model.Tree().Name(bone);
  }
}

}  // namespace
}  // namespace mocap
