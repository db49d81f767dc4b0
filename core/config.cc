#include "core/config.h"

#include <cmath>

#include "core/file_util.h"

namespace mocap {
namespace {

std::string TypeName(const nlohmann::json& value) { return value.type_name(); }

std::string Excerpt(const nlohmann::json& value) {
  std::string text = value.dump();
  if (text.size() > 40) text = text.substr(0, 37) + "...";
  return text;
}

}  // namespace

nlohmann::json ParseJson(const std::string& text, const std::string& source) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& error) {
    // Turn the byte offset into a line and column a person can find.
    const size_t offset = std::min(error.byte == 0 ? 0 : error.byte - 1, text.size());
    int line = 1;
    size_t line_start = 0;
    for (size_t i = 0; i < offset; ++i) {
      if (text[i] == '\n') {
        ++line;
        line_start = i + 1;
      }
    }
    const size_t column = offset - line_start + 1;
    std::string reason = error.what();
    const size_t cut = reason.find("parse error");
    if (cut != std::string::npos) reason = reason.substr(cut);
    throw InputError(source + ":" + std::to_string(line) + ":" + std::to_string(column) +
                     ": invalid JSON (" + reason + ")");
  }
}

nlohmann::json ReadJsonFile(const std::filesystem::path& path) {
  return ParseJson(ReadFileToString(path), path.string());
}

Eigen::Vector3d ReadJsonPoint(const nlohmann::json& value, const std::string& where) {
  if (!value.is_array() || value.size() != 3 || !value[0].is_number() || !value[1].is_number() ||
      !value[2].is_number()) {
    throw InputError(where + ": expected [x, y, z]");
  }
  const Eigen::Vector3d point(value[0].get<double>(), value[1].get<double>(), value[2].get<double>());
  if (!point.allFinite()) throw InputError(where + ": non-finite coordinate");
  return point;
}

JsonObjectReader::JsonObjectReader(const nlohmann::json& object, std::string context)
    : object_(object), context_(std::move(context)) {
  if (!object_.is_object()) {
    throw InputError(context_ + ": expected a JSON object, got " + TypeName(object_));
  }
}

bool JsonObjectReader::Has(const std::string& key) const { return object_.contains(key); }

const nlohmann::json& JsonObjectReader::Get(const std::string& key) {
  read_keys_.insert(key);
  return object_.at(key);
}

void JsonObjectReader::Read(const std::string& key, double* value) {
  if (!Has(key)) return;
  const nlohmann::json& item = Get(key);
  if (!item.is_number()) {
    throw InputError(Where(key) + ": expected a number, got " + Excerpt(item));
  }
  const double number = item.get<double>();
  if (!std::isfinite(number)) throw InputError(Where(key) + ": expected a finite number");
  *value = number;
}

void JsonObjectReader::Read(const std::string& key, int* value) {
  if (!Has(key)) return;
  const nlohmann::json& item = Get(key);
  if (!item.is_number_integer()) {
    throw InputError(Where(key) + ": expected a whole number, got " + Excerpt(item));
  }
  const auto number = item.get<long long>();
  if (number < INT32_MIN || number > INT32_MAX) {
    throw InputError(Where(key) + ": whole number out of range: " + Excerpt(item));
  }
  *value = static_cast<int>(number);
}

void JsonObjectReader::Read(const std::string& key, bool* value) {
  if (!Has(key)) return;
  const nlohmann::json& item = Get(key);
  if (!item.is_boolean()) {
    throw InputError(Where(key) + ": expected true or false, got " + Excerpt(item));
  }
  *value = item.get<bool>();
}

void JsonObjectReader::Read(const std::string& key, std::string* value) {
  if (!Has(key)) return;
  const nlohmann::json& item = Get(key);
  if (!item.is_string()) {
    throw InputError(Where(key) + ": expected a string, got " + Excerpt(item));
  }
  *value = item.get<std::string>();
}

void JsonObjectReader::Read(const std::string& key, std::vector<double>* value) {
  if (!Has(key)) return;
  const nlohmann::json& item = Get(key);
  if (!item.is_array()) {
    throw InputError(Where(key) + ": expected an array of numbers, got " + Excerpt(item));
  }
  std::vector<double> numbers;
  for (size_t i = 0; i < item.size(); ++i) {
    if (!item[i].is_number() || !std::isfinite(item[i].get<double>())) {
      throw InputError(Where(key) + "[" + std::to_string(i) + "]: expected a finite number, got " +
                       Excerpt(item[i]));
    }
    numbers.push_back(item[i].get<double>());
  }
  *value = std::move(numbers);
}

void JsonObjectReader::Read(const std::string& key, std::vector<std::string>* value) {
  if (!Has(key)) return;
  const nlohmann::json& item = Get(key);
  if (!item.is_array()) {
    throw InputError(Where(key) + ": expected an array of strings, got " + Excerpt(item));
  }
  std::vector<std::string> strings;
  for (size_t i = 0; i < item.size(); ++i) {
    if (!item[i].is_string()) {
      throw InputError(Where(key) + "[" + std::to_string(i) + "]: expected a string, got " +
                       Excerpt(item[i]));
    }
    strings.push_back(item[i].get<std::string>());
  }
  *value = std::move(strings);
}

JsonObjectReader JsonObjectReader::Child(const std::string& key) {
  if (!Has(key)) throw InputError(context_ + ": missing required key '" + key + "'");
  return JsonObjectReader(Get(key), Where(key));
}

const nlohmann::json& JsonObjectReader::Raw(const std::string& key) {
  if (!Has(key)) throw InputError(context_ + ": missing required key '" + key + "'");
  return Get(key);
}

std::vector<std::string> JsonObjectReader::Keys() const {
  std::vector<std::string> keys;
  for (auto it = object_.begin(); it != object_.end(); ++it) keys.push_back(it.key());
  return keys;
}

void JsonObjectReader::Finish() const {
  std::string unknown;
  for (auto it = object_.begin(); it != object_.end(); ++it) {
    if (read_keys_.count(it.key()) == 0) unknown += (unknown.empty() ? "'" : ", '") + it.key() + "'";
  }
  if (!unknown.empty()) throw InputError(context_ + ": unknown key " + unknown);
}

void CheckValue(bool ok, const JsonObjectReader& reader, const std::string& key,
                const std::string& requirement) {
  if (!ok) throw InputError(reader.Where(key) + ": " + requirement);
}

}  // namespace mocap
