#include "core/binary_container.h"

#include "core/file_util.h"

namespace mocap {
namespace {

constexpr size_t kHeaderBytes = 32;

template <typename Value>
void AppendLittleEndian(Value value, std::string* out) {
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

}  // namespace

uint64_t Fnv1a64(const uint8_t* data, size_t size) {
  uint64_t hash = 1469598103934665603ull;
  for (size_t i = 0; i < size; ++i) {
    hash ^= data[i];
    hash *= 1099511628211ull;
  }
  return hash;
}

void WriteContainer(const std::filesystem::path& path, const ContainerMagic& magic,
                    uint32_t version, const nlohmann::json& payload) {
  const std::vector<uint8_t> cbor = nlohmann::json::to_cbor(payload);
  std::string bytes(magic.data(), magic.size());
  AppendLittleEndian<uint32_t>(version, &bytes);
  AppendLittleEndian<uint32_t>(0, &bytes);
  AppendLittleEndian<uint64_t>(cbor.size(), &bytes);
  AppendLittleEndian<uint64_t>(Fnv1a64(cbor.data(), cbor.size()), &bytes);
  bytes.append(reinterpret_cast<const char*>(cbor.data()), cbor.size());
  WriteFileAtomically(path, bytes);
}

nlohmann::json ReadContainer(const std::filesystem::path& path, const ContainerMagic& magic,
                             uint32_t version, const std::string& kind) {
  const std::string file = path.string();
  const std::string bytes = ReadFileToString(path);
  // Header: magic, version, payload size and checksum, each checked before the payload is parsed.
  if (bytes.size() < kHeaderBytes || std::memcmp(bytes.data(), magic.data(), magic.size()) != 0) {
    throw InputError(file + ": not a " + kind + " file (bad header)");
  }
  const uint32_t file_version = ReadLittleEndian<uint32_t>(bytes, 8);
  if (file_version != version) {
    throw InputError(file + ": " + kind + " format version " + std::to_string(file_version) +
                     ", this build reads version " + std::to_string(version));
  }
  const uint64_t payload_size = ReadLittleEndian<uint64_t>(bytes, 16);
  const uint64_t checksum = ReadLittleEndian<uint64_t>(bytes, 24);
  if (bytes.size() - kHeaderBytes != payload_size) {
    throw InputError(file + ": truncated or padded: header announces " +
                     std::to_string(payload_size) + " payload bytes, file holds " +
                     std::to_string(bytes.size() - kHeaderBytes));
  }
  const auto* payload_bytes = reinterpret_cast<const uint8_t*>(bytes.data()) + kHeaderBytes;
  if (Fnv1a64(payload_bytes, payload_size) != checksum) {
    throw InputError(file + ": corrupt (checksum mismatch)");
  }
  nlohmann::json payload;
  try {
    payload = nlohmann::json::from_cbor(payload_bytes, payload_bytes + payload_size);
  } catch (const nlohmann::json::exception& error) {
    throw InputError(file + ": corrupt payload (" + error.what() + ")");
  }
  if (!payload.is_object()) throw InputError(file + ": corrupt payload (not a map)");
  return payload;
}

const nlohmann::json& PayloadReader::Field(const std::string& key) const {
  if (!payload_.contains(key)) throw InputError(file_ + ": missing field '" + key + "'");
  return payload_.at(key);
}

int64_t PayloadReader::Integer(const std::string& key) const {
  const nlohmann::json& value = Field(key);
  if (!value.is_number_integer()) throw InputError(file_ + ": field '" + key + "' is not an integer");
  return value.get<int64_t>();
}

double PayloadReader::Number(const std::string& key) const {
  const nlohmann::json& value = Field(key);
  if (!value.is_number()) throw InputError(file_ + ": field '" + key + "' is not a number");
  return value.get<double>();
}

std::string PayloadReader::String(const std::string& key) const {
  const nlohmann::json& value = Field(key);
  if (!value.is_string()) throw InputError(file_ + ": field '" + key + "' is not a string");
  return value.get<std::string>();
}

size_t PayloadReader::Count(const std::string& key, int64_t minimum, int64_t maximum) const {
  const int64_t value = Integer(key);
  if (value < minimum || value > maximum) {
    throw InputError(file_ + ": field '" + key + "' = " + std::to_string(value) +
                     " is out of range [" + std::to_string(minimum) + ", " +
                     std::to_string(maximum) + "]");
  }
  return static_cast<size_t>(value);
}

const std::vector<uint8_t>& PayloadReader::Bytes(const std::string& key) const {
  const nlohmann::json& value = Field(key);
  if (!value.is_binary()) throw InputError(file_ + ": field '" + key + "' is not a binary array");
  return value.get_binary();
}

void WritePolygons(const std::vector<std::vector<int>>& polygons, const std::string& prefix, nlohmann::json* payload) {
  std::vector<int32_t> sizes, indices;
  for (const std::vector<int>& polygon : polygons) {
    sizes.push_back(static_cast<int32_t>(polygon.size()));
    indices.insert(indices.end(), polygon.begin(), polygon.end());
  }
  (*payload)["num_" + prefix + "s"] = sizes.size();
  (*payload)["num_" + prefix + "_indices"] = indices.size();
  (*payload)[prefix + "_sizes_i32"] = Blob(sizes.data(), sizes.size());
  (*payload)[prefix + "_indices_i32"] = Blob(indices.data(), indices.size());
}

std::vector<std::vector<int>> ReadPolygons(const PayloadReader& reader, const std::string& prefix) {
  constexpr int64_t kMaxCount = int64_t{1} << 31;
  const auto sizes = reader.Vector<int32_t>(prefix + "_sizes_i32", reader.Count("num_" + prefix + "s", 0, kMaxCount));
  const auto indices =
      reader.Vector<int32_t>(prefix + "_indices_i32", reader.Count("num_" + prefix + "_indices", 0, kMaxCount));
  std::vector<std::vector<int>> polygons;
  size_t next = 0;
  for (int32_t size : sizes) {
    if (size < 3 || next + static_cast<size_t>(size) > indices.size()) {
      throw InputError(reader.File() + ": " + prefix + " sizes do not match the " + prefix + " index array");
    }
    polygons.emplace_back(indices.begin() + static_cast<std::ptrdiff_t>(next),
                          indices.begin() + static_cast<std::ptrdiff_t>(next + size));
    next += static_cast<size_t>(size);
  }
  if (next != indices.size()) throw InputError(reader.File() + ": unused " + prefix + " indices");
  return polygons;
}

nlohmann::json SparseRowsPayload(const std::vector<std::vector<std::pair<int, double>>>& rows) {
  std::vector<int32_t> offsets = {0}, vertices;
  std::vector<double> weights;
  for (const auto& row : rows) {
    for (const auto& [vertex, weight] : row) {
      vertices.push_back(vertex);
      weights.push_back(weight);
    }
    offsets.push_back(static_cast<int32_t>(vertices.size()));
  }
  return {{"num_weights", vertices.size()},
          {"offsets_i32", Blob(offsets.data(), offsets.size())},
          {"vertices_i32", Blob(vertices.data(), vertices.size())},
          {"weights_f64", Blob(weights.data(), weights.size())}};
}

std::vector<std::vector<std::pair<int, double>>> ReadSparseRows(const PayloadReader& reader, size_t num_rows) {
  const size_t count = reader.Count("num_weights", 0, int64_t{1} << 31);
  const auto offsets = reader.Vector<int32_t>("offsets_i32", num_rows + 1);
  const auto vertices = reader.Vector<int32_t>("vertices_i32", count);
  const auto weights = reader.Vector<double>("weights_f64", count);
  std::vector<std::vector<std::pair<int, double>>> rows;
  for (size_t row = 0; row < num_rows; ++row) {
    if (offsets[row] < 0 || offsets[row] > offsets[row + 1] || offsets[row + 1] > static_cast<int32_t>(count)) {
      throw InputError(reader.File() + ": inconsistent row offsets");
    }
    std::vector<std::pair<int, double>> entries;
    for (int k = offsets[row]; k < offsets[row + 1]; ++k) entries.emplace_back(vertices[k], weights[k]);
    rows.push_back(std::move(entries));
  }
  return rows;
}

}  // namespace mocap
