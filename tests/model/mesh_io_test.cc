#include "model/mesh_io.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "core/file_util.h"
#include "tests/scratch_folder.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;

// A cube of quads with an off-centre position, so that rounding and order show.
Mesh Cube() {
  Mesh mesh;
  mesh.vertices.resize(3, 8);
  for (int i = 0; i < 8; ++i) {
    mesh.vertices.col(i) = Eigen::Vector3d((i & 1) ? 1.25 : -0.5, (i & 2) ? 1.8123456 : 0.1,
                                           (i & 4) ? 0.333333333 : -0.2);
  }
  mesh.faces = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  return mesh;
}

class MeshFormatTest : public ::testing::TestWithParam<std::pair<std::string, double>> {};

TEST_P(MeshFormatTest, RoundTripKeepsVerticesOrderAndFaces) {
  const auto& [extension, tolerance_m] = GetParam();
  const Mesh mesh = Cube();
  const testing::ScratchFolder folder;
  const fs::path path = folder / ("cube" + extension);
  WriteMesh(mesh, path);
  const Mesh loaded = ReadMesh(path);
  ASSERT_EQ(loaded.vertices.cols(), 8);
  EXPECT_LT((loaded.vertices - mesh.vertices).cwiseAbs().maxCoeff(), tolerance_m);
  EXPECT_EQ(loaded.faces, mesh.faces);
}

// OpenMesh's writers store single-precision coordinates: 6e-8 relative, 1.2e-7 m at 2 m.
INSTANTIATE_TEST_SUITE_P(Formats, MeshFormatTest,
                         ::testing::Values(std::make_pair(std::string(".obj"), 1.2e-7),
                                           std::make_pair(std::string(".off"), 1.2e-7),
                                           std::make_pair(std::string(".ply"), 1.2e-7)));

TEST(MeshIoTest, BadFilesNameThePath) {
  const testing::ScratchFolder folder;
  EXPECT_THROW(ReadMesh(folder / "absent.ply"), InputError);
  EXPECT_THROW(WriteMesh(Cube(), folder / "cube.xyz"), InputError);
  const fs::path garbage = folder / "garbage.off";
  WriteFileAtomically(garbage, "OFF\nthis is not a mesh\n");
  try {
    ReadMesh(garbage);
    FAIL();
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), ::testing::HasSubstr("garbage.off"));
  }
}

}  // namespace
}  // namespace mocap
