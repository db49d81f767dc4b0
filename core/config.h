// Reading JSON configuration files strictly: every key must be known, every value of the right
// type and range, and each error names the file and the key path ("tracker.json: silhouette.
// loss_scale_px: expected a number, got "three"").
//
// A config maps onto a plain options struct: its loader reads the keys it knows with Read(),
// then calls Finish(), which rejects every key it did not read.
#pragma once

#include <filesystem>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "core/error.h"

namespace mocap {

// Parses a JSON file; throws InputError with the file, line and column of a syntax error.
nlohmann::json ReadJsonFile(const std::filesystem::path& path);

// Parses JSON text; `source` names it in errors.
nlohmann::json ParseJson(const std::string& text, const std::string& source);

// A point [x, y, z] of finite numbers; throws InputError "where: expected [x, y, z]" otherwise.
Eigen::Vector3d ReadJsonPoint(const nlohmann::json& value, const std::string& where);

// Reads the members of one JSON object, remembering which keys were read.
class JsonObjectReader {
 public:
  // `object` must outlive the reader. `context` names it in errors, e.g. "configs/a.json" or
  // "configs/a.json: silhouette". Throws InputError when `object` is not an object.
  JsonObjectReader(const nlohmann::json& object, std::string context);

  bool Has(const std::string& key) const;

  // Each Read leaves `value` unchanged when the key is absent (the struct's default stands) and
  // throws InputError when it is present with the wrong type.
  void Read(const std::string& key, double* value);
  void Read(const std::string& key, int* value);
  void Read(const std::string& key, bool* value);
  void Read(const std::string& key, std::string* value);
  void Read(const std::string& key, std::vector<double>* value);
  void Read(const std::string& key, std::vector<std::string>* value);

  // Like Read, but an absent key is an error too.
  template <typename Value>
  void ReadRequired(const std::string& key, Value* value) {
    if (!Has(key)) throw InputError(context_ + ": missing required key '" + key + "'");
    Read(key, value);
  }

  // Reads a string that must be one of `names`; the error lists the accepted ones.
  template <typename Enum>
  void ReadEnum(const std::string& key, const std::vector<std::pair<std::string, Enum>>& names,
                Enum* value) {
    if (!Has(key)) return;
    std::string text;
    Read(key, &text);
    std::string accepted;
    for (const auto& [name, enum_value] : names) {
      if (name == text) {
        *value = enum_value;
        return;
      }
      accepted += (accepted.empty() ? "" : ", ") + name;
    }
    throw InputError(Where(key) + ": unknown value \"" + text + "\", expected one of " + accepted);
  }

  // A reader for the nested object under `key` (which must exist and be an object).
  JsonObjectReader Child(const std::string& key);

  // The raw value under `key` (must exist); marks it as read.
  const nlohmann::json& Raw(const std::string& key);

  // Keys of the object in file order.
  std::vector<std::string> Keys() const;

  // Throws InputError naming every key that no Read() consumed.
  void Finish() const;

  // "context: key", for error messages about a value that was read.
  std::string Where(const std::string& key) const { return context_ + ": " + key; }
  const std::string& Context() const { return context_; }

 private:
  const nlohmann::json& Get(const std::string& key);

  const nlohmann::json& object_;
  std::string context_;
  std::set<std::string> read_keys_;
};

// Throws InputError "context: key: must be ..." unless `ok`.
void CheckValue(bool ok, const JsonObjectReader& reader, const std::string& key,
                const std::string& requirement);

}  // namespace mocap
