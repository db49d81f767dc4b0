#include "model/mesh_io.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <fstream>

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/PolyMesh_ArrayKernelT.hh>
#include <OpenMesh/Core/System/omstream.hh>

#include "core/error.h"

namespace mocap {
namespace {

struct MeshTraits : public OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
};
using PolyMesh = OpenMesh::PolyMesh_ArrayKernelT<MeshTraits>;

// OpenMesh chats on stdout ("[OBJWriter] : write file"); our own messages say what matters.
void SilenceOpenMesh() {
  static const bool silenced = [] {
    omlog().disable();
    omout().disable();
    return true;
  }();
  (void)silenced;
}

std::string Extension(const std::filesystem::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return extension;
}

void CheckExtension(const std::filesystem::path& path) {
  const std::string extension = Extension(path);
  if (extension != ".ply" && extension != ".obj" && extension != ".off" && extension != ".stl") {
    throw InputError(path.string() + ": unknown mesh format '" + extension +
                     "' (expected .ply, .obj, .off or .stl)");
  }
}

// Counts vertex records in a text OBJ or OFF file, to notice vertices OpenMesh added.
long CountFileVertices(const std::filesystem::path& path) {
  const std::string extension = Extension(path);
  std::ifstream stream(path);
  std::string line;
  if (extension == ".obj") {
    long count = 0;
    while (std::getline(stream, line)) {
      if (line.size() > 2 && line[0] == 'v' && (line[1] == ' ' || line[1] == '\t')) ++count;
    }
    return count;
  }
  if (extension == ".off") {
    while (std::getline(stream, line)) {
      if (line.empty() || line[0] == '#' || line.rfind("OFF", 0) == 0) continue;
      return std::stol(line);
    }
  }
  return -1;  // binary or other formats: not counted
}

}  // namespace

Mesh ReadMesh(const std::filesystem::path& path) {
  SilenceOpenMesh();
  CheckExtension(path);
  if (!std::filesystem::is_regular_file(path)) throw InputError(path.string() + ": no such mesh file");
  PolyMesh poly_mesh;
  OpenMesh::IO::Options options;
  if (!OpenMesh::IO::read_mesh(poly_mesh, path.string(), options)) {
    throw InputError(path.string() + ": cannot read mesh (malformed or unsupported file)");
  }
  long file_vertices = -1;
  try {
    file_vertices = CountFileVertices(path);
  } catch (const std::exception&) {
    throw InputError(path.string() + ": malformed vertex count");
  }
  if (file_vertices >= 0 && file_vertices != static_cast<long>(poly_mesh.n_vertices())) {
    throw InputError(path.string() + ": holds " + std::to_string(file_vertices) +
                     " vertices but loads as " + std::to_string(poly_mesh.n_vertices()) +
                     " (non-manifold faces were split); the vertex order is not reliable");
  }
  Mesh mesh;
  mesh.vertices.resize(3, static_cast<Eigen::Index>(poly_mesh.n_vertices()));
  for (const auto vertex : poly_mesh.vertices()) {
    const OpenMesh::Vec3d& point = poly_mesh.point(vertex);
    mesh.vertices.col(vertex.idx()) = Eigen::Vector3d(point[0], point[1], point[2]);
  }
  if (!mesh.vertices.allFinite()) {
    throw InputError(path.string() + ": holds non-finite vertex coordinates");
  }
  mesh.faces.reserve(poly_mesh.n_faces());
  for (const auto face : poly_mesh.faces()) {
    std::vector<int> indices;
    for (const auto vertex : poly_mesh.fv_range(face)) indices.push_back(vertex.idx());
    mesh.faces.push_back(std::move(indices));
  }
  return mesh;
}

void WriteMesh(const Mesh& mesh, const std::filesystem::path& path) {
  SilenceOpenMesh();
  CheckExtension(path);
  PolyMesh poly_mesh;
  std::vector<PolyMesh::VertexHandle> handles;
  handles.reserve(static_cast<size_t>(mesh.vertices.cols()));
  for (Eigen::Index i = 0; i < mesh.vertices.cols(); ++i) {
    handles.push_back(poly_mesh.add_vertex(
        OpenMesh::Vec3d(mesh.vertices(0, i), mesh.vertices(1, i), mesh.vertices(2, i))));
  }
  // OpenMesh refuses non-manifold faces; those are reported rather than silently dropped.
  size_t rejected = 0;
  for (const std::vector<int>& face : mesh.faces) {
    std::vector<PolyMesh::VertexHandle> face_handles;
    for (int index : face) {
      if (index < 0 || index >= static_cast<int>(handles.size())) {
        throw std::invalid_argument("WriteMesh: face refers to vertex " + std::to_string(index));
      }
      face_handles.push_back(handles[static_cast<size_t>(index)]);
    }
    if (!poly_mesh.add_face(face_handles).is_valid()) ++rejected;
  }
  if (rejected > 0) {
    throw InputError(path.string() + ": " + std::to_string(rejected) +
                     " faces are non-manifold and cannot be written");
  }

  static std::atomic<unsigned> counter{0};
  const std::filesystem::path parent = path.has_parent_path() ? path.parent_path() : ".";
  std::error_code error;
  std::filesystem::create_directories(parent, error);
  const std::filesystem::path temporary =
      parent / ("." + path.stem().string() + ".tmp" + std::to_string(::getpid()) + "_" +
                std::to_string(counter++) + path.extension().string());
  OpenMesh::IO::Options options;
  if (Extension(path) == ".ply" || Extension(path) == ".stl") options += OpenMesh::IO::Options::Binary;
  if (!OpenMesh::IO::write_mesh(poly_mesh, temporary.string(), options, /*precision=*/9)) {
    std::filesystem::remove(temporary, error);
    throw InputError(path.string() + ": cannot write mesh");
  }
  std::filesystem::rename(temporary, path, error);
  if (error) {
    std::filesystem::remove(temporary, error);
    throw InputError(path.string() + ": cannot rename into place (" + error.message() + ")");
  }
}

}  // namespace mocap
