#include "model/makehuman_assets.h"

#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "core/binary_container.h"
#include "core/config.h"
#include "core/error.h"
#include "core/file_util.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;

constexpr ContainerMagic kMagic = {'M', 'O', 'C', 'A', 'P', 'M', 'H', '\n'};
constexpr uint32_t kPackVersion = 1;

std::vector<uint8_t> Compress(const std::vector<uint8_t>& bytes) {
  uLongf size = compressBound(bytes.size());
  std::vector<uint8_t> compressed(size);
  if (compress2(compressed.data(), &size, bytes.data(), bytes.size(), 9) != Z_OK) {
    throw std::runtime_error("zlib compression failed");
  }
  compressed.resize(size);
  return compressed;
}

std::vector<uint8_t> Decompress(const std::vector<uint8_t>& bytes, size_t size, const std::string& what) {
  if (size == 0) return {};
  std::vector<uint8_t> out(size);
  uLongf out_size = size;
  if (uncompress(out.data(), &out_size, bytes.data(), bytes.size()) != Z_OK || out_size != size) {
    throw InputError(what + ": corrupt compressed data");
  }
  return out;
}

template <typename Element>
std::vector<uint8_t> AsBytes(const std::vector<Element>& values) {
  const auto* bytes = reinterpret_cast<const uint8_t*>(values.data());
  return std::vector<uint8_t>(bytes, bytes + values.size() * sizeof(Element));
}

template <typename Element>
std::vector<Element> FromBytes(const std::vector<uint8_t>& bytes) {
  std::vector<Element> values(bytes.size() / sizeof(Element));
  if (!values.empty()) std::memcpy(values.data(), bytes.data(), values.size() * sizeof(Element));
  return values;
}

nlohmann::json CompressedText(const std::string& text) {
  return {{"size", text.size()},
          {"zlib", nlohmann::json::binary(Compress(std::vector<uint8_t>(text.begin(), text.end())))}};
}

std::string DecompressedText(const PayloadReader& reader, const std::string& key) {
  const PayloadReader section(reader.Field(key), reader.File() + ": " + key);
  const std::vector<uint8_t> bytes =
      Decompress(section.Bytes("zlib"), section.Count("size", 0, int64_t{1} << 32), reader.File() + ": " + key);
  return std::string(bytes.begin(), bytes.end());
}

// The targets the project uses: adult macro details (young and old) and all measures.
bool IsUsedTarget(const std::string& name) {
  if (name.rfind("measure/", 0) == 0) return true;
  if (name.rfind("macrodetails/", 0) != 0) return false;
  return name.find("-young") != std::string::npos || name.find("-old") != std::string::npos;
}

std::vector<int> ReadMirror(const fs::path& path) {
  std::ifstream stream(path);
  if (!stream) throw InputError(path.string() + ": cannot open the mirror map");
  std::vector<int> mirror(kMakeHumanBodyVertices, -1);
  int a = 0, b = 0, line_number = 0;
  std::string side, line;
  while (std::getline(stream, line)) {
    ++line_number;
    std::istringstream fields(line);
    if (!(fields >> a >> b)) throw InputError(path.string() + ":" + std::to_string(line_number) + ": expected 'vertex vertex side'");
    if (a < 0 || a >= kMakeHumanAllVertices || b < 0 || b >= kMakeHumanAllVertices) {
      throw InputError(path.string() + ":" + std::to_string(line_number) + ": vertex out of range");
    }
    if (a < kMakeHumanBodyVertices) mirror[a] = b;
  }
  for (int v = 0; v < kMakeHumanBodyVertices; ++v) {
    if (mirror[v] < 0 || mirror[v] >= kMakeHumanBodyVertices) {
      throw InputError(path.string() + ": body vertex " + std::to_string(v) + " has no body mirror");
    }
  }
  return mirror;
}

}  // namespace

fs::path ShippedMakeHumanPack(const fs::path& data_dir) { return data_dir / "makehuman" / "makehuman.pack"; }

void MakeHumanAssets::BuildShapedVertexSet() {
  std::set<int> vertices;
  for (int v = 0; v < kMakeHumanBodyVertices; ++v) vertices.insert(v);
  for (const MakeHumanRig* rig : {&cmu_rig_, &default_rig_}) {
    for (const auto& [name, group] : rig->joints) vertices.insert(group.begin(), group.end());
  }
  shaped_vertices_.assign(vertices.begin(), vertices.end());
}

MakeHumanAssets MakeHumanAssets::ReadOriginals(const fs::path& folder) {
  MakeHumanAssets assets;
  assets.base_ = ReadMakeHumanBaseMesh(folder / "3dobjs" / "base.obj");
  const fs::path rigs = folder / "rigs";
  // Rig and weight texts are kept minified: the same content, a third of the size.
  auto minified = [](const fs::path& path) { return ParseJson(ReadFileToString(path), path.string()).dump(); };
  assets.cmu_rig_text_ = minified(rigs / "cmu_mb.mhskel");
  assets.cmu_weights_text_ = minified(rigs / "weights.cmu_mb.json");
  assets.default_rig_text_ = minified(rigs / "default.mhskel");
  assets.default_weights_text_ = minified(rigs / "default_weights.mhw");
  assets.cmu_rig_ = ParseMakeHumanRig(assets.cmu_rig_text_, (rigs / "cmu_mb.mhskel").string());
  assets.cmu_weights_ = ParseMakeHumanWeights(assets.cmu_weights_text_, (rigs / "weights.cmu_mb.json").string(), assets.cmu_rig_);
  assets.default_rig_ = ParseMakeHumanRig(assets.default_rig_text_, (rigs / "default.mhskel").string());
  assets.default_weights_ = ParseMakeHumanWeights(assets.default_weights_text_, (rigs / "default_weights.mhw").string(), assets.default_rig_);
  assets.mirror_ = ReadMirror(folder / "mesh_metadata" / "hm08.mirror");
  assets.BuildShapedVertexSet();

  // Targets, restricted to the vertices that are shaped.
  std::vector<bool> shaped(kMakeHumanAllVertices, false);
  for (int v : assets.shaped_vertices_) shaped[v] = true;
  const fs::path targets = folder / "targets";
  for (const auto& entry : fs::recursive_directory_iterator(targets)) {
    if (!entry.is_regular_file() || entry.path().extension() != ".target") continue;
    std::string name = fs::relative(entry.path(), targets).replace_extension("").generic_string();
    if (!IsUsedTarget(name)) continue;
    const MorphTarget full = ReadMorphTarget(entry.path());
    MorphTarget kept;
    std::vector<Eigen::Index> columns;
    for (size_t i = 0; i < full.vertices.size(); ++i) {
      if (shaped[full.vertices[i]]) {
        kept.vertices.push_back(full.vertices[i]);
        columns.push_back(static_cast<Eigen::Index>(i));
      }
    }
    kept.offsets_m = full.offsets_m(Eigen::all, columns);
    assets.targets_[name] = std::move(kept);
  }
  if (assets.targets_.empty()) throw InputError(targets.string() + ": no targets found");
  return assets;
}

void MakeHumanAssets::WritePack(const fs::path& path) const {
  nlohmann::json payload;
  payload["source"] = "MakeHuman CC0 assets (base mesh hm08, targets, cmu_mb and default rigs)";
  payload["units"] = "m";
  payload["base_vertices_m"] = Blob(base_.vertices_m.data(), base_.vertices_m.size());
  WritePolygons(base_.body_faces, "face", &payload);
  payload["mirror_i32"] = Blob(mirror_.data(), mirror_.size());
  payload["cmu_rig"] = CompressedText(cmu_rig_text_);
  payload["cmu_weights"] = CompressedText(cmu_weights_text_);
  payload["default_rig"] = CompressedText(default_rig_text_);
  payload["default_weights"] = CompressedText(default_weights_text_);

  // Each target: vertex indices and offsets quantised to int16 with its own step.
  nlohmann::json targets = nlohmann::json::object();
  for (const auto& [name, target] : targets_) {
    const double largest = target.offsets_m.size() > 0 ? target.offsets_m.cwiseAbs().maxCoeff() : 0.0;
    const double step_m = largest > 0 ? largest / 32767.0 : 1.0;
    // Planar (all x, then y, then z) and delta-coded indices: a third of the compressed size.
    const size_t count = target.vertices.size();
    std::vector<int16_t> quantised(3 * count);
    for (size_t i = 0; i < count; ++i) {
      for (int axis = 0; axis < 3; ++axis) {
        quantised[axis * count + i] = static_cast<int16_t>(
            std::lround(target.offsets_m(axis, static_cast<Eigen::Index>(i)) / step_m));
      }
    }
    std::vector<int32_t> indices(count);
    for (size_t i = 0; i < count; ++i) indices[i] = target.vertices[i] - (i > 0 ? target.vertices[i - 1] : 0);
    targets[name] = {{"count", indices.size()},
                     {"step_m", step_m},
                     {"indices_zlib", nlohmann::json::binary(Compress(AsBytes(indices)))},
                     {"offsets_zlib", nlohmann::json::binary(Compress(AsBytes(quantised)))}};
  }
  payload["targets"] = targets;

  nlohmann::json regressor = SparseRowsPayload(regressor_.weights);
  regressor["joint_names"] = regressor_.joint_names;
  payload["joint_regressor"] = regressor;
  WriteContainer(path, kMagic, kPackVersion, payload);
}

MakeHumanAssets MakeHumanAssets::ReadPack(const fs::path& path) {
  const std::string file = path.string();
  const nlohmann::json payload = ReadContainer(path, kMagic, kPackVersion, "mocap MakeHuman asset pack");
  const PayloadReader reader(payload, file);
  MakeHumanAssets assets;
  try {
    assets.base_.vertices_m.resize(3, kMakeHumanAllVertices);
    reader.Array("base_vertices_m", 3 * kMakeHumanAllVertices, assets.base_.vertices_m.data());
    assets.base_.body_faces = ReadPolygons(reader, "face");
    assets.mirror_ = reader.Vector<int>("mirror_i32", kMakeHumanBodyVertices);
    assets.cmu_rig_text_ = DecompressedText(reader, "cmu_rig");
    assets.cmu_weights_text_ = DecompressedText(reader, "cmu_weights");
    assets.default_rig_text_ = DecompressedText(reader, "default_rig");
    assets.default_weights_text_ = DecompressedText(reader, "default_weights");
    assets.cmu_rig_ = ParseMakeHumanRig(assets.cmu_rig_text_, file + ": cmu_rig");
    assets.cmu_weights_ = ParseMakeHumanWeights(assets.cmu_weights_text_, file + ": cmu_weights", assets.cmu_rig_);
    assets.default_rig_ = ParseMakeHumanRig(assets.default_rig_text_, file + ": default_rig");
    assets.default_weights_ = ParseMakeHumanWeights(assets.default_weights_text_, file + ": default_weights", assets.default_rig_);

    const nlohmann::json& targets = reader.Field("targets");
    if (!targets.is_object()) throw InputError(file + ": field 'targets' is not a map");
    for (const auto& [name, entry] : targets.items()) {
      const PayloadReader target_reader(entry, file + ": targets: " + name);
      const size_t count = target_reader.Count("count", 0, kMakeHumanAllVertices);
      const double step_m = target_reader.Number("step_m");
      const auto indices = FromBytes<int32_t>(Decompress(target_reader.Bytes("indices_zlib"), 4 * count, file + ": " + name));
      const auto quantised = FromBytes<int16_t>(Decompress(target_reader.Bytes("offsets_zlib"), 6 * count, file + ": " + name));
      MorphTarget target;
      target.vertices.resize(count);
      target.offsets_m.resize(3, static_cast<Eigen::Index>(count));
      for (size_t i = 0; i < count; ++i) {
        target.vertices[i] = indices[i] + (i > 0 ? target.vertices[i - 1] : 0);
        for (int axis = 0; axis < 3; ++axis) {
          target.offsets_m(axis, static_cast<Eigen::Index>(i)) = quantised[axis * count + i] * step_m;
        }
      }
      for (int vertex : target.vertices) {
        if (vertex < 0 || vertex >= kMakeHumanAllVertices) throw InputError(file + ": " + name + ": vertex out of range");
      }
      assets.targets_[name] = std::move(target);
    }
    const PayloadReader regressor(reader.Field("joint_regressor"), file + ": joint_regressor");
    assets.regressor_.joint_names = regressor.Field("joint_names").get<std::vector<std::string>>();
    assets.regressor_.weights = ReadSparseRows(regressor, assets.regressor_.joint_names.size());
    assets.regressor_.CheckFor(kMakeHumanBodyVertices);
  } catch (const nlohmann::json::exception& error) {
    throw InputError(file + ": malformed pack (" + error.what() + ")");
  } catch (const std::invalid_argument& error) {
    throw InputError(file + ": " + error.what());
  }
  assets.BuildShapedVertexSet();
  return assets;
}

Eigen::Matrix3Xd MakeHumanAssets::ShapedVertices(const MakeHumanAttributes& attributes) const {
  if (!attributes.Check()) throw InputError("MakeHuman attributes out of range (see above)");
  Eigen::Matrix3Xd vertices = base_.vertices_m;
  std::string missing;
  for (const auto& [name, weight] : MacroTargetWeights(attributes)) {
    const auto it = targets_.find(name);
    if (it == targets_.end()) {
      missing += (missing.empty() ? "" : ", ") + name;
      continue;
    }
    const MorphTarget& target = it->second;
    for (size_t i = 0; i < target.vertices.size(); ++i) {
      vertices.col(target.vertices[i]) += weight * target.offsets_m.col(static_cast<Eigen::Index>(i));
    }
  }
  if (!missing.empty()) {
    throw InputError("MakeHuman assets lack the targets " + missing +
                     " (the pack holds adults only: age 0.5 to 1)");
  }
  return vertices;
}

}  // namespace mocap
