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

}  // namespace mocap
