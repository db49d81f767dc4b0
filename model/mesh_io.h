// Reading and writing polygon meshes (PLY, OBJ, OFF, STL) through OpenMesh. OpenMesh types stay
// inside mesh_io.cc.
#pragma once

#include <filesystem>
#include <vector>

#include <Eigen/Core>

namespace mocap {

struct Mesh {
  // Vertex positions (3 x V), in the file's units.
  Eigen::Matrix3Xd vertices;
  // Faces as lists of vertex indices (triangles, quads or larger polygons).
  std::vector<std::vector<int>> faces;
};

// Reads a mesh, keeping the file's vertex order. Throws InputError naming the file when it is
// missing, of an unknown extension, unreadable, holds non-finite coordinates, or when OpenMesh
// had to duplicate vertices to load non-manifold faces (the vertex order would then not be the
// file's).
Mesh ReadMesh(const std::filesystem::path& path);

// Writes a mesh atomically; the format follows the extension (.ply and .stl binary, .obj and
// .off text). OpenMesh's writers store single-precision coordinates (about 0.1 µm at 1 m).
// Throws InputError on failure.
void WriteMesh(const Mesh& mesh, const std::filesystem::path& path);

}  // namespace mocap
