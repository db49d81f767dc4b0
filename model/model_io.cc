#include "model/model_io.h"

#include <cstring>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/file_util.h"

namespace mocap {
namespace {

constexpr char kMagic[8] = {'M', 'O', 'C', 'A', 'P', 'B', 'M', '\n'};
constexpr size_t kHeaderBytes = 32;

// FNV-1a, 64 bit: cheap and enough to tell a damaged file from a good one.
uint64_t Checksum(const uint8_t* data, size_t size) {
  uint64_t hash = 1469598103934665603ull;
  for (size_t i = 0; i < size; ++i) {
    hash ^= data[i];
    hash *= 1099511628211ull;
  }
  return hash;
}

template <typename Value>
void AppendLittleEndian(Value value, std::string* out) {
  static_assert(std::is_integral_v<Value>);
  for (size_t i = 0; i < sizeof(Value); ++i) out->push_back(static_cast<char>((value >> (8 * i)) & 0xff));
}

template <typename Value>
Value ReadLittleEndian(const std::string& bytes, size_t offset) {
  Value value = 0;
  for (size_t i = 0; i < sizeof(Value); ++i) {
    value |= static_cast<Value>(static_cast<uint8_t>(bytes[offset + i])) << (8 * i);
  }
  return value;
}

// Arrays travel as binary blobs of their elements (this build runs on little-endian machines).
template <typename Element>
nlohmann::json Blob(const Element* data, size_t count) {
  const auto* bytes = reinterpret_cast<const uint8_t*>(data);
  return nlohmann::json::binary(std::vector<uint8_t>(bytes, bytes + count * sizeof(Element)));
}

class PayloadReader {
 public:
  PayloadReader(const nlohmann::json& payload, std::string file)
      : payload_(payload), file_(std::move(file)) {}

  const nlohmann::json& Field(const std::string& key) const {
    if (!payload_.contains(key)) throw InputError(file_ + ": missing field '" + key + "'");
    return payload_.at(key);
  }

  int64_t Integer(const std::string& key) const {
    const nlohmann::json& value = Field(key);
    if (!value.is_number_integer()) throw InputError(file_ + ": field '" + key + "' is not an integer");
    return value.get<int64_t>();
  }

  std::string String(const std::string& key) const {
    const nlohmann::json& value = Field(key);
    if (!value.is_string()) throw InputError(file_ + ": field '" + key + "' is not a string");
    return value.get<std::string>();
  }

  // Copies a blob of exactly `count` elements into `out`.
  template <typename Element>
  void Array(const std::string& key, size_t count, Element* out) const {
    const nlohmann::json& value = Field(key);
    if (!value.is_binary()) throw InputError(file_ + ": field '" + key + "' is not a binary array");
    const std::vector<uint8_t>& bytes = value.get_binary();
    if (bytes.size() != count * sizeof(Element)) {
      throw InputError(file_ + ": field '" + key + "' holds " + std::to_string(bytes.size()) +
                       " bytes, expected " + std::to_string(count * sizeof(Element)));
    }
    if (count > 0) std::memcpy(out, bytes.data(), bytes.size());
  }

  template <typename Element>
  std::vector<Element> Vector(const std::string& key, size_t count) const {
    std::vector<Element> values(count);
    Array(key, count, values.data());
    return values;
  }

  // A count that must be in [minimum, maximum].
  size_t Count(const std::string& key, int64_t minimum, int64_t maximum) const {
    const int64_t value = Integer(key);
    if (value < minimum || value > maximum) {
      throw InputError(file_ + ": field '" + key + "' = " + std::to_string(value) +
                       " is out of range [" + std::to_string(minimum) + ", " +
                       std::to_string(maximum) + "]");
    }
    return static_cast<size_t>(value);
  }

 private:
  const nlohmann::json& payload_;
  std::string file_;
};

}  // namespace

void WriteBodyModel(const BodyModel& model, const std::filesystem::path& path) {
  const BodyModelData& data = model.Data();
  const size_t num_bones = model.NumBones();
  const size_t num_vertices = model.NumVertices();

  nlohmann::json payload;
  payload["name"] = data.name;
  payload["units"] = "m";
  payload["up"] = {data.up_in_model.x(), data.up_in_model.y(), data.up_in_model.z()};
  payload["forward"] = {data.forward_in_model.x(), data.forward_in_model.y(),
                        data.forward_in_model.z()};
  payload["num_bones"] = num_bones;
  payload["num_vertices"] = num_vertices;
  payload["num_shape_components"] = model.NumShapeComponents();
  payload["num_weights"] = model.NumWeights();
  payload["bone_names"] = data.bone_names;
  payload["bone_parents"] = data.bone_parents;
  std::vector<double> rotations;
  for (const Eigen::Quaterniond& rotation : data.rest_rotations) {
    rotations.insert(rotations.end(), rotation.coeffs().data(), rotation.coeffs().data() + 4);
  }
  payload["rest_rotations_xyzw"] = Blob(rotations.data(), rotations.size());
  payload["child_offsets"] = Blob(data.child_offsets.data(), data.child_offsets.size());
  payload["mean_bone_lengths_m"] = Blob(data.mean_bone_lengths_m.data(), num_bones);
  payload["mean_vertices_m"] = Blob(data.mean_vertices_m.data(), data.mean_vertices_m.size());
  payload["length_basis_f32"] = Blob(data.length_basis.data(), data.length_basis.size());
  payload["shape_basis_f32"] = Blob(data.shape_basis.data(), data.shape_basis.size());
  payload["shape_stddev"] = Blob(data.shape_stddev.data(), data.shape_stddev.size());
  payload["weight_offsets_i32"] = Blob(data.weight_offsets.data(), data.weight_offsets.size());
  payload["weight_bones_i32"] = Blob(data.weight_bones.data(), data.weight_bones.size());
  payload["weight_values_f32"] = Blob(data.weight_values.data(), data.weight_values.size());
  std::vector<int32_t> face_sizes;
  std::vector<int32_t> face_indices;
  for (const std::vector<int>& face : data.faces) {
    face_sizes.push_back(static_cast<int32_t>(face.size()));
    face_indices.insert(face_indices.end(), face.begin(), face.end());
  }
  payload["num_faces"] = face_sizes.size();
  payload["num_face_indices"] = face_indices.size();
  payload["face_sizes_i32"] = Blob(face_sizes.data(), face_sizes.size());
  payload["face_indices_i32"] = Blob(face_indices.data(), face_indices.size());

  const std::vector<uint8_t> cbor = nlohmann::json::to_cbor(payload);
  std::string bytes(kMagic, sizeof(kMagic));
  AppendLittleEndian<uint32_t>(kBodyModelFormatVersion, &bytes);
  AppendLittleEndian<uint32_t>(0, &bytes);
  AppendLittleEndian<uint64_t>(cbor.size(), &bytes);
  AppendLittleEndian<uint64_t>(Checksum(cbor.data(), cbor.size()), &bytes);
  bytes.append(reinterpret_cast<const char*>(cbor.data()), cbor.size());
  WriteFileAtomically(path, bytes);
}

BodyModel ReadBodyModel(const std::filesystem::path& path) {
  const std::string file = path.string();
  const std::string bytes = ReadFileToString(path);

  // Header: magic, version, payload size and checksum, each checked before the payload is parsed.
  if (bytes.size() < kHeaderBytes || std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0) {
    throw InputError(file + ": not a mocap body model file (bad header)");
  }
  const uint32_t version = ReadLittleEndian<uint32_t>(bytes, 8);
  if (version != kBodyModelFormatVersion) {
    throw InputError(file + ": body model format version " + std::to_string(version) +
                     ", this build reads version " + std::to_string(kBodyModelFormatVersion));
  }
  const uint64_t payload_size = ReadLittleEndian<uint64_t>(bytes, 16);
  const uint64_t checksum = ReadLittleEndian<uint64_t>(bytes, 24);
  if (bytes.size() - kHeaderBytes != payload_size) {
    throw InputError(file + ": truncated or padded: header announces " +
                     std::to_string(payload_size) + " payload bytes, file holds " +
                     std::to_string(bytes.size() - kHeaderBytes));
  }
  const auto* payload_bytes = reinterpret_cast<const uint8_t*>(bytes.data()) + kHeaderBytes;
  if (Checksum(payload_bytes, payload_size) != checksum) {
    throw InputError(file + ": corrupt (checksum mismatch)");
  }
  nlohmann::json payload;
  try {
    payload = nlohmann::json::from_cbor(payload_bytes, payload_bytes + payload_size);
  } catch (const nlohmann::json::exception& error) {
    throw InputError(file + ": corrupt payload (" + error.what() + ")");
  }
  if (!payload.is_object()) throw InputError(file + ": corrupt payload (not a map)");

  const PayloadReader reader(payload, file);
  constexpr int64_t kMaxCount = int64_t{1} << 31;
  const size_t num_bones = reader.Count("num_bones", 1, 10000);
  const size_t num_vertices = reader.Count("num_vertices", 1, kMaxCount / 3);
  const size_t num_components = reader.Count("num_shape_components", 0, 10000);
  const size_t num_weights = reader.Count("num_weights", 1, kMaxCount);
  const size_t num_faces = reader.Count("num_faces", 0, kMaxCount);
  const size_t num_face_indices = reader.Count("num_face_indices", 0, kMaxCount);

  BodyModelData data;
  data.name = reader.String("name");
  if (reader.String("units") != "m") throw InputError(file + ": field 'units' must be \"m\"");
  try {
    const auto up = reader.Field("up").get<std::vector<double>>();
    if (up.size() != 3) throw InputError(file + ": field 'up' must hold 3 numbers");
    data.up_in_model = Eigen::Vector3d(up[0], up[1], up[2]);
    const auto forward = reader.Field("forward").get<std::vector<double>>();
    if (forward.size() != 3) throw InputError(file + ": field 'forward' must hold 3 numbers");
    data.forward_in_model = Eigen::Vector3d(forward[0], forward[1], forward[2]);
    data.bone_names = reader.Field("bone_names").get<std::vector<std::string>>();
    data.bone_parents = reader.Field("bone_parents").get<std::vector<int>>();
  } catch (const nlohmann::json::exception& error) {
    throw InputError(file + ": malformed skeleton fields (" + error.what() + ")");
  }
  if (data.bone_names.size() != num_bones || data.bone_parents.size() != num_bones) {
    throw InputError(file + ": bone names and parents must have num_bones entries");
  }
  const std::vector<double> rotations = reader.Vector<double>("rest_rotations_xyzw", 4 * num_bones);
  for (size_t bone = 0; bone < num_bones; ++bone) {
    data.rest_rotations.emplace_back(rotations[4 * bone + 3], rotations[4 * bone],
                                     rotations[4 * bone + 1], rotations[4 * bone + 2]);
  }
  data.child_offsets.resize(3, static_cast<Eigen::Index>(num_bones));
  reader.Array("child_offsets", 3 * num_bones, data.child_offsets.data());
  data.mean_bone_lengths_m.resize(static_cast<Eigen::Index>(num_bones));
  reader.Array("mean_bone_lengths_m", num_bones, data.mean_bone_lengths_m.data());
  data.mean_vertices_m.resize(3, static_cast<Eigen::Index>(num_vertices));
  reader.Array("mean_vertices_m", 3 * num_vertices, data.mean_vertices_m.data());
  data.length_basis.resize(static_cast<Eigen::Index>(3 * num_vertices),
                           static_cast<Eigen::Index>(num_bones));
  reader.Array("length_basis_f32", data.length_basis.size(), data.length_basis.data());
  data.shape_basis.resize(static_cast<Eigen::Index>(3 * num_vertices),
                          static_cast<Eigen::Index>(num_components));
  reader.Array("shape_basis_f32", data.shape_basis.size(), data.shape_basis.data());
  data.shape_stddev.resize(static_cast<Eigen::Index>(num_components));
  reader.Array("shape_stddev", num_components, data.shape_stddev.data());
  data.weight_offsets = reader.Vector<int32_t>("weight_offsets_i32", num_vertices + 1);
  data.weight_bones = reader.Vector<int32_t>("weight_bones_i32", num_weights);
  data.weight_values = reader.Vector<float>("weight_values_f32", num_weights);
  const std::vector<int32_t> face_sizes = reader.Vector<int32_t>("face_sizes_i32", num_faces);
  const std::vector<int32_t> face_indices =
      reader.Vector<int32_t>("face_indices_i32", num_face_indices);
  size_t next = 0;
  for (int32_t size : face_sizes) {
    if (size < 3 || next + static_cast<size_t>(size) > face_indices.size()) {
      throw InputError(file + ": face sizes do not match the face index array");
    }
    data.faces.emplace_back(face_indices.begin() + static_cast<std::ptrdiff_t>(next),
                            face_indices.begin() + static_cast<std::ptrdiff_t>(next + size));
    next += static_cast<size_t>(size);
  }
  if (next != face_indices.size()) throw InputError(file + ": unused face indices");
  try {
    return BodyModel(std::move(data));
  } catch (const std::invalid_argument& error) {
    throw InputError(file + ": " + error.what());
  }
}

}  // namespace mocap
