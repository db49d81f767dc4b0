#include "core/calibration.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <utility>

#include <toml++/toml.h>

#include "core/error.h"
#include "core/file_util.h"

namespace mocap {
namespace {

constexpr std::string_view kMetadataSection = "metadata";

// Keys of a camera section; anything else is rejected.
const std::set<std::string>& CameraKeys() {
  static const std::set<std::string> keys = {"name",     "size",        "matrix",     "distortions",
                                             "rotation", "translation", "fisheye"};
  return keys;
}

// The section key a camera is written under: its own, or cam_NN by 1-based position.
std::string SectionKey(const Camera& camera, size_t index) {
  if (!camera.section.empty()) return camera.section;
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "cam_%02zu", index + 1);
  return buffer;
}

// The shortest text that reads back as exactly `value`, as a TOML float ("2.0", "1e-05", "nan").
std::string ShortestFloatText(double value) {
  char buffer[64];
  const std::to_chars_result result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  MOCAP_CHECK(result.ec == std::errc());
  std::string text(buffer, result.ptr);
  if (std::isfinite(value) && text.find_first_of(".e") == std::string::npos) text += ".0";
  return text;
}

// A TOML value as text for error messages; numbers in their shortest exact form.
std::string ValueText(const toml::node& node) {
  if (const auto* floating = node.as_floating_point()) return ShortestFloatText(floating->get());
  if (const auto* array = node.as_array()) {
    std::string text = "[";
    for (size_t i = 0; i < array->size(); ++i) {
      text += (i == 0 ? "" : ", ") + ValueText(*array->get(i));
    }
    return text + "]";
  }
  if (node.is_table()) return "a table";
  std::ostringstream stream;
  node.visit([&stream](const auto& value) { stream << value; });
  return stream.str();
}

// ValueText shortened to a length that suits a one-line message ("got ...").
std::string Describe(const toml::node& node) {
  std::string text = ValueText(node);
  constexpr size_t kMaxLength = 80;
  if (text.size() > kMaxLength) text = text.substr(0, kMaxLength) + "...";
  return text;
}

// Reads the keys of one section, with errors "file:line: [section] key: problem".
class SectionReader {
 public:
  SectionReader(const toml::table& table, std::string file, std::string section)
      : table_(table), file_(std::move(file)), section_(std::move(section)) {}

  // Throws InputError "file:line: [section] key: problem", the line being that of `node`.
  [[noreturn]] void Fail(const std::string& key, const std::string& problem,
                         const toml::node* node = nullptr) const {
    FailSection(key + ": " + problem, node);
  }

  // Throws InputError "file:line: [section] problem".
  [[noreturn]] void FailSection(const std::string& problem, const toml::node* node) const {
    std::string location = file_;
    const toml::source_region& region = node != nullptr ? node->source() : table_.source();
    if (region.begin.line > 0) location += ":" + std::to_string(region.begin.line);
    throw InputError(location + ": [" + section_ + "] " + problem);
  }

  // The node under `key`, or nullptr when the key is absent.
  const toml::node* Optional(const std::string& key) const { return table_.get(key); }

  // The node under `key`; a missing key is an error saying what was expected.
  const toml::node& Required(const std::string& key, const std::string& expected) const {
    const toml::node* node = table_.get(key);
    if (node == nullptr) {
      Fail(key, "missing required key (expected " + expected + ")");
    }
    return *node;
  }

  // A finite number (TOML float or integer). `what` names the element in errors.
  double Number(const toml::node& node, const std::string& key, const std::string& what) const {
    double value = 0.0;
    if (const auto* floating = node.as_floating_point()) {
      value = floating->get();
    } else if (const auto* integer = node.as_integer()) {
      value = static_cast<double>(integer->get());
    } else {
      Fail(key, "expected " + what + " to be a number, got " + Describe(node), &node);
    }
    if (!std::isfinite(value)) {
      Fail(key, "expected " + what + " to be a finite number, got " + Describe(node), &node);
    }
    return value;
  }

  // An array of finite numbers whose length is one of `lengths`; `element_label` names its
  // elements in errors ("element 2", "row 1 element 2").
  std::vector<double> NumberArray(const toml::node& node, const std::string& key,
                                  const std::vector<size_t>& lengths, const std::string& expected,
                                  const std::string& element_label = "element ") const {
    const toml::array* array = node.as_array();
    if (array == nullptr ||
        std::find(lengths.begin(), lengths.end(), array->size()) == lengths.end()) {
      Fail(key, "expected " + expected + ", got " + Describe(node), &node);
    }
    std::vector<double> values;
    for (size_t i = 0; i < array->size(); ++i) {
      values.push_back(Number(*array->get(i), key, element_label + std::to_string(i)));
    }
    return values;
  }

  // A boolean, or `default_value` when the key is absent.
  bool OptionalBool(const std::string& key, bool default_value) const {
    const toml::node* node = Optional(key);
    if (node == nullptr) return default_value;
    const auto* boolean = node->as_boolean();
    if (boolean == nullptr) Fail(key, "expected true or false, got " + Describe(*node), node);
    return boolean->get();
  }

  // Rejects every key of the section that is not in `known`, naming all of them.
  void RejectUnknownKeys(const std::set<std::string>& known) const {
    std::string unknown;
    int num_unknown = 0;
    const toml::node* first_unknown = nullptr;
    for (const auto& [key, node] : table_) {
      if (known.count(std::string(key.str())) != 0) continue;
      unknown += (unknown.empty() ? "'" : ", '") + std::string(key.str()) + "'";
      ++num_unknown;
      if (first_unknown == nullptr) first_unknown = &node;
    }
    if (num_unknown == 0) return;
    std::string accepted;
    for (const std::string& key : known) accepted += (accepted.empty() ? "" : ", ") + key;
    FailSection(std::string(num_unknown == 1 ? "unknown key " : "unknown keys ") + unknown +
                    " (a typo?): expected only the keys " + accepted,
                first_unknown);
  }

 private:
  const toml::table& table_;
  std::string file_;
  std::string section_;
};

// One camera from its section.
Camera ReadCamera(const toml::table& table, const std::string& file, const std::string& section) {
  const SectionReader reader(table, file, section);
  reader.RejectUnknownKeys(CameraKeys());
  Camera camera;
  camera.section = section;

  // name: a non-empty string.
  const toml::node& name_node = reader.Required("name", "a string such as \"cam01\"");
  const auto* name = name_node.as_string();
  if (name == nullptr || name->get().empty()) {
    reader.Fail("name", "expected a non-empty string, got " + Describe(name_node), &name_node);
  }
  camera.name = name->get();

  // size: [width, height], positive whole numbers of pixels.
  const std::string size_expected = "[width, height] in pixels, e.g. [1920.0, 1080.0]";
  const toml::node& size_node = reader.Required("size", size_expected);
  const std::vector<double> size = reader.NumberArray(size_node, "size", {2}, size_expected);
  for (const double extent_px : size) {
    if (!(extent_px >= 1.0) || extent_px != std::floor(extent_px) ||
        extent_px > std::numeric_limits<int>::max()) {
      reader.Fail("size", "expected positive whole numbers of pixels [width, height], got " +
                              Describe(size_node), &size_node);
    }
  }
  camera.intrinsics.width_px = static_cast<int>(size[0]);
  camera.intrinsics.height_px = static_cast<int>(size[1]);

  // matrix: [[fx, 0, cx], [0, fy, cy], [0, 0, 1]].
  const std::string matrix_expected =
      "a 3x3 array [[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]]";
  const toml::node& matrix_node = reader.Required("matrix", matrix_expected);
  const toml::array* matrix_rows = matrix_node.as_array();
  if (matrix_rows == nullptr || matrix_rows->size() != 3) {
    reader.Fail("matrix", "expected " + matrix_expected + ", got " + Describe(matrix_node),
                &matrix_node);
  }
  double matrix[3][3];
  for (size_t row = 0; row < 3; ++row) {
    const std::vector<double> values =
        reader.NumberArray(*matrix_rows->get(row), "matrix", {3},
                           matrix_expected + " (row " + std::to_string(row) + ")",
                           "row " + std::to_string(row) + " element ");
    std::copy(values.begin(), values.end(), matrix[row]);
  }
  if (matrix[0][1] != 0.0) {
    reader.Fail("matrix", "skew matrix[0][1] must be 0 (expected " + matrix_expected + "), got " +
                              Describe(matrix_node), &matrix_node);
  }
  if (matrix[1][0] != 0.0 || matrix[2][0] != 0.0 || matrix[2][1] != 0.0 || matrix[2][2] != 1.0) {
    reader.Fail("matrix", "expected " + matrix_expected + " (zeros and the 1 exactly), got " +
                              Describe(matrix_node), &matrix_node);
  }
  if (!(matrix[0][0] > 0.0) || !(matrix[1][1] > 0.0)) {
    reader.Fail("matrix", "expected positive focal lengths fx = matrix[0][0] and fy = "
                          "matrix[1][1] in pixels, got " + Describe(matrix_node), &matrix_node);
  }
  camera.intrinsics.fx = matrix[0][0];
  camera.intrinsics.fy = matrix[1][1];
  camera.intrinsics.cx = matrix[0][2];
  camera.intrinsics.cy = matrix[1][2];

  // distortions: [k1, k2, p1, p2] or [k1, k2, p1, p2, k3].
  const std::string distortions_expected = "4 or 5 numbers [k1, k2, p1, p2(, k3)] (OpenCV model)";
  const std::vector<double> distortions = reader.NumberArray(
      reader.Required("distortions", distortions_expected), "distortions", {4, 5},
      distortions_expected);
  camera.intrinsics.k1 = distortions[0];
  camera.intrinsics.k2 = distortions[1];
  camera.intrinsics.p1 = distortions[2];
  camera.intrinsics.p2 = distortions[3];
  camera.intrinsics.k3 = distortions.size() == 5 ? distortions[4] : 0.0;

  // rotation and translation: world -> camera.
  const std::string rotation_expected =
      "a Rodrigues vector [rx, ry, rz] in radians, world -> camera";
  const std::vector<double> rotation = reader.NumberArray(
      reader.Required("rotation", rotation_expected), "rotation", {3}, rotation_expected);
  const std::string translation_expected = "[tx, ty, tz] in metres, world -> camera";
  const std::vector<double> translation = reader.NumberArray(
      reader.Required("translation", translation_expected), "translation", {3},
      translation_expected);
  camera.cam_from_world_axis_angle_rad = Eigen::Vector3d(rotation[0], rotation[1], rotation[2]);
  camera.cam_from_world = RigidTransformd::FromAxisAngle(
      camera.cam_from_world_axis_angle_rad,
      Eigen::Vector3d(translation[0], translation[1], translation[2]));

  // fisheye: optional, and only false for now.
  camera.fisheye = reader.OptionalBool("fisheye", false);
  if (camera.fisheye) {
    reader.Fail("fisheye", "the fisheye lens model is not supported yet (expected false)",
                reader.Optional("fisheye"));
  }
  return camera;
}

// The [metadata] section; unknown keys there are ignored (other tools keep notes in it).
void ReadMetadata(const toml::table& table, const std::string& file, Calibration* calibration) {
  const SectionReader reader(table, file, std::string(kMetadataSection));
  calibration->adjusted = reader.OptionalBool("adjusted", false);
  if (const toml::node* error = reader.Optional("error")) {
    calibration->error = reader.Number(*error, "error", "the reprojection error in pixels");
    if (calibration->error < 0.0) {
      reader.Fail("error", "expected a non-negative reprojection error in pixels, got " +
                               Describe(*error), error);
    }
  }
}

// A finite double for the file, in the shortest text that reads back as exactly it.
std::string FormatDouble(double value) {
  if (!std::isfinite(value)) {
    throw std::invalid_argument("calibration: cannot write the non-finite value " +
                                ShortestFloatText(value));
  }
  return ShortestFloatText(value);
}

// "[ a, b, c]" in the spacing Pose2Sim writes.
std::string FormatArray(const std::vector<double>& values) {
  std::string text = "[";
  for (size_t i = 0; i < values.size(); ++i) {
    text += (i == 0 ? " " : ", ") + FormatDouble(values[i]);
  }
  return text + "]";
}

// A TOML basic string with the characters TOML requires escaped.
std::string QuoteString(const std::string& text) {
  std::string quoted = "\"";
  for (const char character : text) {
    const auto code = static_cast<unsigned char>(character);
    if (character == '"' || character == '\\') {
      quoted += '\\';
      quoted += character;
    } else if (code < 0x20 || code == 0x7f) {
      char escape[8];
      std::snprintf(escape, sizeof(escape), "\\u%04x", code);
      quoted += escape;
    } else {
      quoted += character;
    }
  }
  return quoted + "\"";
}

// A TOML key: bare when it only has letters, digits, '_' and '-', quoted otherwise.
std::string FormatKey(const std::string& key) {
  const bool bare = !key.empty() && std::all_of(key.begin(), key.end(), [](char character) {
    return (character >= 'A' && character <= 'Z') || (character >= 'a' && character <= 'z') ||
           (character >= '0' && character <= '9') || character == '_' || character == '-';
  });
  return bare ? key : QuoteString(key);
}

// True when two unit quaternions agree to rounding, either sign.
bool SameRotationToRounding(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  constexpr double kTolerance = 8.0 * std::numeric_limits<double>::epsilon();
  const double difference = (a.coeffs() - b.coeffs()).cwiseAbs().maxCoeff();
  const double sum = (a.coeffs() + b.coeffs()).cwiseAbs().maxCoeff();
  return std::min(difference, sum) <= kTolerance;
}

// The Rodrigues vector to write for a camera: the one it was read with while that still encodes
// its rotation, so that an unchanged calibration round-trips exactly.
Eigen::Vector3d AxisAngleToWrite(const Camera& camera) {
  if (SameRotationToRounding(AxisAngleToQuaternion(camera.cam_from_world_axis_angle_rad),
                             camera.cam_from_world.rotation)) {
    return camera.cam_from_world_axis_angle_rad;
  }
  return camera.cam_from_world.AxisAngle();
}

}  // namespace

const Camera* Calibration::Find(const std::string& name) const {
  for (const Camera& camera : cameras) {
    if (camera.name == name) return &camera;
  }
  return nullptr;
}

Camera* Calibration::Find(const std::string& name) {
  return const_cast<Camera*>(static_cast<const Calibration*>(this)->Find(name));
}

bool Calibration::Check() const {
  bool ok = true;
  if (cameras.empty()) {
    spdlog::error("calibration: has no cameras");
    ok = false;
  }
  std::set<std::string> names;
  std::set<std::string> sections;
  for (size_t i = 0; i < cameras.size(); ++i) {
    const Camera& camera = cameras[i];
    if (!camera.Check()) ok = false;
    if (camera.name.empty()) {
      spdlog::error("calibration: camera {} has an empty name", i);
      ok = false;
    }
    if (!names.insert(camera.name).second) {
      spdlog::error("calibration: two cameras are named '{}'", camera.name);
      ok = false;
    }
    const std::string section = SectionKey(camera, i);
    if (section == kMetadataSection || !sections.insert(section).second) {
      spdlog::error("calibration: camera '{}' has the section key [{}], which is {}", camera.name,
                    section, section == kMetadataSection ? "reserved" : "already used");
      ok = false;
    }
    if (!camera.cam_from_world_axis_angle_rad.allFinite()) {
      spdlog::error("calibration: camera '{}' has a non-finite cam_from_world_axis_angle_rad",
                    camera.name);
      ok = false;
    }
  }
  if (!std::isfinite(error) || error < 0.0) {
    spdlog::error("calibration: error must be a non-negative reprojection error, got {}", error);
    ok = false;
  }
  return ok;
}

Calibration ReadCalibrationToml(const std::filesystem::path& path, std::vector<std::string>* rejected_cameras) {
  const std::string file = path.string();
  const std::string text = ReadFileToString(path);

  // Parse, turning toml++'s exception into ours with file:line:column.
  toml::table root;
  try {
    root = toml::parse(text, file);
  } catch (const toml::parse_error& error) {
    const toml::source_position& begin = error.source().begin;
    throw InputError(file + ":" + std::to_string(begin.line) + ":" +
                     std::to_string(begin.column) + ": invalid TOML: " +
                     std::string(error.description()));
  }

  // Sections in file order (toml++ keeps tables sorted by key).
  std::vector<std::pair<std::string, const toml::node*>> sections;
  for (const auto& [key, node] : root) sections.emplace_back(std::string(key.str()), &node);
  std::stable_sort(sections.begin(), sections.end(), [](const auto& a, const auto& b) {
    return a.second->source().begin < b.second->source().begin;
  });

  Calibration calibration;
  for (const auto& [section, node] : sections) {
    const toml::table* table = node->as_table();
    if (table == nullptr) {
      std::string location = file;
      const int line = static_cast<int>(node->source().begin.line);
      if (line > 0) location += ":" + std::to_string(line);
      throw InputError(location + ": top-level key '" + section +
                       "': expected only sections ([cam_01], ..., [metadata]), got " +
                       Describe(*node));
    }
    if (section == kMetadataSection) {
      ReadMetadata(*table, file, &calibration);
      continue;
    }
    try {
      Camera camera = ReadCamera(*table, file, section);
      if (calibration.Find(camera.name) != nullptr) {
        SectionReader(*table, file, section)
            .Fail("name", "expected a name no other camera has, got \"" + camera.name +
                              "\" a second time", table->get("name"));
      }
      calibration.cameras.push_back(std::move(camera));
    } catch (const InputError& error) {
      if (rejected_cameras == nullptr) throw;
      rejected_cameras->push_back(error.what());
    }
  }
  if (calibration.cameras.empty() && rejected_cameras != nullptr && !rejected_cameras->empty()) {
    throw InputError(file + ": no usable camera section; the first problem: " + rejected_cameras->front());
  }
  if (calibration.cameras.empty()) {
    throw InputError(file + ": no camera sections: expected at least one section like [cam_01] "
                            "with name, size, matrix, distortions, rotation and translation");
  }
  return calibration;
}

std::string CalibrationToTomlString(const Calibration& calibration) {
  if (!calibration.Check()) {
    throw std::invalid_argument("calibration: not written, it does not pass Check() (see log)");
  }
  std::string text;
  for (size_t i = 0; i < calibration.cameras.size(); ++i) {
    const Camera& camera = calibration.cameras[i];
    const CameraIntrinsics& intrinsics = camera.intrinsics;
    const Eigen::Vector3d axis_angle_rad = AxisAngleToWrite(camera);
    const Eigen::Vector3d& translation_m = camera.cam_from_world.translation;
    text += "[" + FormatKey(SectionKey(camera, i)) + "]\n";
    text += "name = " + QuoteString(camera.name) + "\n";
    text += "size = " + FormatArray({static_cast<double>(intrinsics.width_px),
                                     static_cast<double>(intrinsics.height_px)}) + "\n";
    text += "matrix = [ " + FormatArray({intrinsics.fx, 0.0, intrinsics.cx}) + ", " +
            FormatArray({0.0, intrinsics.fy, intrinsics.cy}) + ", " +
            FormatArray({0.0, 0.0, 1.0}) + "]\n";
    // Four coefficients, as Pose2Sim writes them, unless k3 is used.
    std::vector<double> distortions = {intrinsics.k1, intrinsics.k2, intrinsics.p1, intrinsics.p2};
    if (intrinsics.k3 != 0.0) distortions.push_back(intrinsics.k3);
    text += "distortions = " + FormatArray(distortions) + "\n";
    text += "rotation = " + FormatArray({axis_angle_rad(0), axis_angle_rad(1), axis_angle_rad(2)}) +
            "\n";
    text += "translation = " +
            FormatArray({translation_m(0), translation_m(1), translation_m(2)}) + "\n";
    text += std::string("fisheye = ") + (camera.fisheye ? "true" : "false") + "\n\n";
  }
  text += "[metadata]\n";
  text += std::string("adjusted = ") + (calibration.adjusted ? "true" : "false") + "\n";
  text += "error = " + FormatDouble(calibration.error) + "\n";
  return text;
}

void WriteCalibrationToml(const Calibration& calibration, const std::filesystem::path& path) {
  WriteFileAtomically(path, CalibrationToTomlString(calibration));
}

}  // namespace mocap
