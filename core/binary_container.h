// The project's binary file container: a 32-byte header (8-byte magic, format version, payload
// size, FNV-1a checksum of the payload) followed by a CBOR map whose arrays are little-endian
// binary blobs. Body models (docs/model_format.md) and the MakeHuman asset pack use it.
#pragma once

#include <array>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/error.h"

namespace mocap {

// The 8-byte magic of a container kind, e.g. "MOCAPBM\n".
using ContainerMagic = std::array<char, 8>;

// 64-bit FNV-1a hash, the container's checksum.
uint64_t Fnv1a64(const uint8_t* data, size_t size);

// Writes `payload` (a JSON object, encoded as CBOR) in a container, atomically.
void WriteContainer(const std::filesystem::path& path, const ContainerMagic& magic,
                    uint32_t version, const nlohmann::json& payload);

// Reads a container and returns its payload. Throws InputError naming the file when the magic
// differs ("not a <kind> file"), the version differs, the file is truncated, the checksum fails
// or the CBOR is malformed.
nlohmann::json ReadContainer(const std::filesystem::path& path, const ContainerMagic& magic,
                             uint32_t version, const std::string& kind);

// An array as a CBOR binary blob of its elements.
template <typename Element>
nlohmann::json Blob(const Element* data, size_t count) {
  const auto* bytes = reinterpret_cast<const uint8_t*>(data);
  return nlohmann::json::binary(std::vector<uint8_t>(bytes, bytes + count * sizeof(Element)));
}

// Typed access to a container payload; every error names the file and the field.
class PayloadReader {
 public:
  PayloadReader(const nlohmann::json& payload, std::string file)
      : payload_(payload), file_(std::move(file)) {}

  const nlohmann::json& Field(const std::string& key) const;
  int64_t Integer(const std::string& key) const;
  double Number(const std::string& key) const;
  std::string String(const std::string& key) const;
  // A count that must lie in [minimum, maximum].
  size_t Count(const std::string& key, int64_t minimum, int64_t maximum) const;
  // The raw bytes of a blob.
  const std::vector<uint8_t>& Bytes(const std::string& key) const;

  // Copies a blob of exactly `count` elements into `out`.
  template <typename Element>
  void Array(const std::string& key, size_t count, Element* out) const {
    const std::vector<uint8_t>& bytes = Bytes(key);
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

  const std::string& File() const { return file_; }

 private:
  const nlohmann::json& payload_;
  std::string file_;
};

// Polygon lists as two blobs: "<prefix>_sizes_i32" and "<prefix>_indices_i32", with counts
// "num_<prefix>s" and "num_<prefix>_indices" (e.g. prefix "face").
void WritePolygons(const std::vector<std::vector<int>>& polygons, const std::string& prefix, nlohmann::json* payload);
std::vector<std::vector<int>> ReadPolygons(const PayloadReader& reader, const std::string& prefix);

// Sparse rows of (index, weight) pairs as a map {num_weights, offsets_i32, vertices_i32,
// weights_f64} (compressed rows; skinning-style weights and regressors).
nlohmann::json SparseRowsPayload(const std::vector<std::vector<std::pair<int, double>>>& rows);
std::vector<std::vector<std::pair<int, double>>> ReadSparseRows(const PayloadReader& reader, size_t num_rows);

}  // namespace mocap
