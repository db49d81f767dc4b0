#include "capture/calibration_import.h"

#include <libxml/parser.h>
#include <libxml/tree.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <opencv2/core/persistence.hpp>

#include "core/error.h"
#include "core/log.h"
#include "core/rotation.h"

namespace mocap {

namespace fs = std::filesystem;

namespace {

// Qualisys stores intrinsics in sub-pixel units of 1/64 pixel.
constexpr double kQualisysSubPixelsPerPixel = 64.0;
// Largest deviation of a read rotation matrix from orthonormal that is taken as rounding.
constexpr double kRotationTolerance = 1e-6;

// Throws "file: camera 'name': problem".
[[noreturn]] void FailCamera(const fs::path& file, const std::string& camera,
                             const std::string& problem) {
  throw InputError(file.string() + ": camera '" + camera + "': " + problem);
}

// Rejects a matrix that is not a rotation (to kRotationTolerance).
void CheckRotation(const Eigen::Matrix3d& rotation, const fs::path& file, const std::string& camera,
                   const std::string& what) {
  if (!rotation.allFinite()) FailCamera(file, camera, what + " has non-finite values");
  const double orthonormal_error =
      (rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orthonormal_error > kRotationTolerance || rotation.determinant() < 0) {
    FailCamera(file, camera, what + " is not a rotation matrix (|R^T R - I| = " +
                                 std::to_string(orthonormal_error) + ", det = " +
                                 std::to_string(rotation.determinant()) + ")");
  }
}

// Sets the pose from a rotation matrix, keeping the Rodrigues vector the writer prints.
void SetPose(const Eigen::Matrix3d& cam_from_world_rotation,
             const Eigen::Vector3d& cam_from_world_translation_m, Camera* camera) {
  camera->cam_from_world =
      RigidTransformd::FromMatrix(cam_from_world_rotation, cam_from_world_translation_m);
  camera->cam_from_world_axis_angle_rad = MatrixToAxisAngle(cam_from_world_rotation);
}

// Final guard: the camera passes Camera::Check (which logs what failed).
void CheckCamera(const Camera& camera, const fs::path& file) {
  if (!camera.Check()) FailCamera(file, camera.name, "fails the camera checks (logged above)");
}

// ---------------------------------------------------------------------------------------------
// EasyMocap (OpenCV FileStorage YAML)

// An open FileStorage; cv::Exception from parsing becomes an InputError naming the file.
class YamlFile {
 public:
  explicit YamlFile(const fs::path& path) : path_(path) {
    if (!fs::is_regular_file(path)) throw InputError(path.string() + ": no such file");
    try {
      if (!storage_.open(path.string(), cv::FileStorage::READ)) {
        throw InputError(path.string() + ": cannot be read as OpenCV FileStorage YAML");
      }
    } catch (const cv::Exception& error) {
      std::string message = error.msg;
      while (!message.empty() && std::isspace(static_cast<unsigned char>(message.back()))) {
        message.pop_back();
      }
      throw InputError(path.string() + ": malformed OpenCV FileStorage YAML: " + message);
    }
  }

  const fs::path& path() const { return path_; }

  // The node `key` at the top level (empty when there is none).
  cv::FileNode Node(const std::string& key) const { return storage_[key]; }

  // The matrix `key` of `camera` as doubles, or nothing when the key is absent. Rejects a
  // node that is not a matrix and non-finite values.
  std::optional<Eigen::MatrixXd> Matrix(const std::string& key, const std::string& camera) const {
    const cv::FileNode node = storage_[key];
    if (node.empty() || node.isNone()) return std::nullopt;
    cv::Mat mat;
    try {
      node >> mat;
    } catch (const cv::Exception& error) {
      FailCamera(path_, camera, key + ": not an !!opencv-matrix (" + error.msg + ")");
    }
    if (mat.empty()) FailCamera(path_, camera, key + ": not an !!opencv-matrix or empty");
    if (mat.channels() != 1) FailCamera(path_, camera, key + ": expected a one-channel matrix");
    cv::Mat mat_double;
    mat.convertTo(mat_double, CV_64F);
    Eigen::MatrixXd matrix(mat_double.rows, mat_double.cols);
    for (int r = 0; r < mat_double.rows; ++r) {
      for (int c = 0; c < mat_double.cols; ++c) matrix(r, c) = mat_double.at<double>(r, c);
    }
    if (!matrix.allFinite()) FailCamera(path_, camera, key + ": non-finite values");
    return matrix;
  }

  // Like Matrix, with a required shape: `rows` x `cols`, or any shape with as many entries when
  // that is a vector (a 3x1 written as 1x3).
  std::optional<Eigen::MatrixXd> SizedMatrix(const std::string& key, const std::string& camera,
                                             int rows, int cols) const {
    std::optional<Eigen::MatrixXd> matrix = Matrix(key, camera);
    if (!matrix) return matrix;
    const bool is_vector = rows == 1 || cols == 1;
    const bool shape_ok = (matrix->rows() == rows && matrix->cols() == cols) ||
                          (is_vector && matrix->size() == rows * cols);
    if (!shape_ok) {
      FailCamera(path_, camera, key + ": expected " + std::to_string(rows) + "x" +
                                    std::to_string(cols) + ", got " +
                                    std::to_string(matrix->rows()) + "x" +
                                    std::to_string(matrix->cols()));
    }
    return matrix;
  }

  // A positive integer `key` of `camera` (e.g. W_1: 1920), or nothing when absent.
  std::optional<int> PositiveInt(const std::string& key, const std::string& camera) const {
    const cv::FileNode node = storage_[key];
    if (node.empty() || node.isNone()) return std::nullopt;
    if (!node.isInt() && !node.isReal()) FailCamera(path_, camera, key + ": expected a number");
    const double value = node.real();
    if (!std::isfinite(value) || value <= 0 || value != std::floor(value) || value > 1e6) {
      FailCamera(path_, camera, key + ": expected a positive whole number of pixels");
    }
    return static_cast<int>(value);
  }

 private:
  fs::path path_;
  cv::FileStorage storage_;
};

// The `names` list of intri.yml (strings, or numbers written unquoted).
std::vector<std::string> ReadNames(const YamlFile& file) {
  const cv::FileNode node = file.Node("names");
  if (node.empty() || !node.isSeq()) {
    throw InputError(file.path().string() + ": names: expected a list of camera names");
  }
  std::vector<std::string> names;
  for (const cv::FileNode& item : node) {
    if (item.isString()) {
      names.push_back(item.string());
    } else if (item.isInt()) {
      names.push_back(std::to_string(static_cast<int>(item.real())));
    } else {
      throw InputError(file.path().string() + ": names: expected strings");
    }
  }
  if (names.empty()) throw InputError(file.path().string() + ": names: the list is empty");
  return names;
}

// The intrinsics of `name` from intri.yml.
CameraIntrinsics ReadEasyMocapIntrinsics(const YamlFile& intri, const std::string& name,
                                         const EasyMocapImportOptions& options) {
  const std::optional<Eigen::MatrixXd> matrix = intri.SizedMatrix("K_" + name, name, 3, 3);
  if (!matrix) FailCamera(intri.path(), name, "K_" + name + " is missing");
  const Eigen::MatrixXd& k = *matrix;
  if (k(0, 1) != 0 || k(1, 0) != 0 || k(2, 0) != 0 || k(2, 1) != 0 || k(2, 2) != 1) {
    FailCamera(intri.path(), name,
               "K_" + name + ": expected a pinhole matrix [fx 0 cx; 0 fy cy; 0 0 1]");
  }
  CameraIntrinsics intrinsics;
  intrinsics.fx = k(0, 0);
  intrinsics.fy = k(1, 1);
  intrinsics.cx = k(0, 2);
  intrinsics.cy = k(1, 2);

  // dist: k1 k2 p1 p2 [k3]. EasyMocap always writes it, so a missing one means a broken file,
  // not "no distortion".
  const std::optional<Eigen::MatrixXd> dist = intri.Matrix("dist_" + name, name);
  if (!dist) FailCamera(intri.path(), name, "dist_" + name + " is missing");
  if (dist->size() != 4 && dist->size() != 5) {
    FailCamera(intri.path(), name,
               "dist_" + name + ": expected 4 or 5 coefficients (k1 k2 p1 p2 [k3]), got " +
                   std::to_string(dist->size()));
  }
  const Eigen::VectorXd coefficients = dist->reshaped();
  intrinsics.k1 = coefficients(0);
  intrinsics.k2 = coefficients(1);
  intrinsics.p1 = coefficients(2);
  intrinsics.p2 = coefficients(3);
  intrinsics.k3 = coefficients.size() == 5 ? coefficients(4) : 0.0;

  const std::optional<int> width_px = intri.PositiveInt("W_" + name, name);
  const std::optional<int> height_px = intri.PositiveInt("H_" + name, name);
  intrinsics.width_px = width_px.value_or(options.width_px_when_missing);
  intrinsics.height_px = height_px.value_or(options.height_px_when_missing);
  if (intrinsics.width_px <= 0 || intrinsics.height_px <= 0) {
    FailCamera(intri.path(), name,
               "W_" + name + " / H_" + name + " (image size) missing and no size given for it");
  }
  return intrinsics;
}

// The pose of `name` from extri.yml.
void ReadEasyMocapPose(const YamlFile& extri, const std::string& name, Camera* camera) {
  const std::optional<Eigen::MatrixXd> rodrigues = extri.SizedMatrix("R_" + name, name, 3, 1);
  const std::optional<Eigen::MatrixXd> matrix = extri.SizedMatrix("Rot_" + name, name, 3, 3);
  const std::optional<Eigen::MatrixXd> translation = extri.SizedMatrix("T_" + name, name, 3, 1);
  if (!rodrigues && !matrix) {
    FailCamera(extri.path(), name, "neither R_" + name + " nor Rot_" + name + " is present");
  }
  if (!translation) FailCamera(extri.path(), name, "T_" + name + " is missing");

  Eigen::Matrix3d rotation;
  if (matrix) {
    rotation = *matrix;
    CheckRotation(rotation, extri.path(), name, "Rot_" + name);
    if (rodrigues) {
      const Eigen::Vector3d axis_angle_rad = rodrigues->reshaped();
      const double disagreement =
          (AxisAngleToMatrix(axis_angle_rad) - rotation).cwiseAbs().maxCoeff();
      if (disagreement > kRotationTolerance) {
        FailCamera(extri.path(), name,
                   "R_" + name + " and Rot_" + name + " disagree by " +
                       std::to_string(disagreement));
      }
    }
  } else {
    rotation = AxisAngleToMatrix(Eigen::Vector3d(rodrigues->reshaped()));
  }
  SetPose(rotation, Eigen::Vector3d(translation->reshaped()), camera);
}

// ---------------------------------------------------------------------------------------------
// Qualisys (.qca.txt, XML)

using XmlDocument = std::unique_ptr<xmlDoc, decltype(&xmlFreeDoc)>;

// Parses the XML file; a syntax error is an InputError with the file, line and libxml2's text.
XmlDocument ParseXml(const fs::path& path) {
  if (!fs::is_regular_file(path)) throw InputError(path.string() + ": no such file");
  std::unique_ptr<xmlParserCtxt, decltype(&xmlFreeParserCtxt)> context(xmlNewParserCtxt(),
                                                                         &xmlFreeParserCtxt);
  if (!context) throw std::bad_alloc();
  XmlDocument document(
      xmlCtxtReadFile(context.get(), path.c_str(), nullptr,
                      XML_PARSE_NONET | XML_PARSE_NOERROR | XML_PARSE_NOWARNING),
      &xmlFreeDoc);
  if (!document) {
    std::string message = path.string();
    const xmlError* error = xmlCtxtGetLastError(context.get());
    if (error != nullptr) {
      message += ":" + std::to_string(error->line) + ": malformed XML: ";
      message += error->message != nullptr ? error->message : "unknown error";
      while (!message.empty() && std::isspace(static_cast<unsigned char>(message.back()))) {
        message.pop_back();
      }
    } else {
      message += ": malformed XML";
    }
    throw InputError(message);
  }
  return document;
}

// The children of `parent` named `name`.
std::vector<xmlNode*> Children(xmlNode* parent, const char* name) {
  std::vector<xmlNode*> children;
  for (xmlNode* child = parent->children; child != nullptr; child = child->next) {
    if (child->type == XML_ELEMENT_NODE &&
        xmlStrcmp(child->name, reinterpret_cast<const xmlChar*>(name)) == 0) {
      children.push_back(child);
    }
  }
  return children;
}

// The attribute `name` of an element, or nothing when it is absent.
std::optional<std::string> Attribute(xmlNode* element, const char* name) {
  xmlChar* value = xmlGetProp(element, reinterpret_cast<const xmlChar*>(name));
  if (value == nullptr) return std::nullopt;
  std::string text(reinterpret_cast<const char*>(value));
  xmlFree(value);
  return text;
}

// Reads the elements and numeric attributes of one <camera>, failing with its serial.
class QualisysCameraReader {
 public:
  QualisysCameraReader(xmlNode* camera, fs::path file, std::string serial)
      : camera_(camera), file_(std::move(file)), serial_(std::move(serial)) {}

  // The one child element `name`.
  xmlNode* Element(const char* name) const {
    const std::vector<xmlNode*> elements = Children(camera_, name);
    if (elements.size() != 1) {
      Fail("expected one <" + std::string(name) + ">, found " + std::to_string(elements.size()));
    }
    return elements.front();
  }

  // The finite number in attribute `name` of `element`.
  double Number(xmlNode* element, const char* name) const {
    const std::string where =
        "<" + std::string(reinterpret_cast<const char*>(element->name)) + "> " + name;
    const std::optional<std::string> text = Attribute(element, name);
    if (!text) Fail(where + " is missing");
    char* end = nullptr;
    const double value = std::strtod(text->c_str(), &end);
    if (text->empty() || *end != '\0') Fail(where + ": expected a number, got \"" + *text + "\"");
    if (!std::isfinite(value)) Fail(where + ": non-finite value \"" + *text + "\"");
    return value;
  }

  [[noreturn]] void Fail(const std::string& problem) const { FailCamera(file_, serial_, problem); }

 private:
  xmlNode* camera_;
  fs::path file_;
  std::string serial_;
};

// One Qualisys <camera> converted to ours (see the header for the conversion).
Camera ReadQualisysCamera(xmlNode* element, const fs::path& file, const std::string& serial,
                          const QualisysImportOptions& options) {
  const QualisysCameraReader reader(element, file, serial);
  Camera camera;
  camera.name = serial;

  const std::optional<std::string> view_rotation = Attribute(element, "viewrotation");
  if (view_rotation && *view_rotation != "0") {
    reader.Fail("viewrotation " + *view_rotation +
                " (rotated video) is not supported; only 0 is");
  }

  // The video image is the window fov_video of the sensor; bounds are inclusive pixels.
  xmlNode* fov = reader.Element("fov_video");
  const double left_px = reader.Number(fov, "left");
  const double top_px = reader.Number(fov, "top");
  const double width_px = reader.Number(fov, "right") - left_px + 1;
  const double height_px = reader.Number(fov, "bottom") - top_px + 1;
  if (width_px < 1 || height_px < 1 || width_px != std::floor(width_px) ||
      height_px != std::floor(height_px)) {
    reader.Fail("<fov_video>: expected whole-pixel bounds with right >= left, bottom >= top");
  }
  camera.intrinsics.width_px = static_cast<int>(width_px);
  camera.intrinsics.height_px = static_cast<int>(height_px);

  // Intrinsics in 1/64 px of the sensor; the principal point moves with the window.
  xmlNode* intrinsic = reader.Element("intrinsic");
  if (reader.Number(intrinsic, "skew") != 0) reader.Fail("<intrinsic> skew: only 0 is supported");
  camera.intrinsics.fx = reader.Number(intrinsic, "focalLengthU") / kQualisysSubPixelsPerPixel;
  camera.intrinsics.fy = reader.Number(intrinsic, "focalLengthV") / kQualisysSubPixelsPerPixel;
  camera.intrinsics.cx =
      reader.Number(intrinsic, "centerPointU") / kQualisysSubPixelsPerPixel - left_px;
  camera.intrinsics.cy =
      reader.Number(intrinsic, "centerPointV") / kQualisysSubPixelsPerPixel - top_px;
  const double distortion_scale =
      options.distortion_in_sub_pixel_units ? 1.0 / kQualisysSubPixelsPerPixel : 1.0;
  camera.intrinsics.k1 = reader.Number(intrinsic, "radialDistortion1") * distortion_scale;
  camera.intrinsics.k2 = reader.Number(intrinsic, "radialDistortion2") * distortion_scale;
  camera.intrinsics.k3 = reader.Number(intrinsic, "radialDistortion3") * distortion_scale;
  camera.intrinsics.p1 = reader.Number(intrinsic, "tangentalDistortion1") * distortion_scale;
  camera.intrinsics.p2 = reader.Number(intrinsic, "tangentalDistortion2") * distortion_scale;

  // Pose: rows of R are the Qualisys camera axes in the world (qcam_from_world); the position
  // is the camera centre in the world in mm. Qualisys' camera frame is OpenCV's turned by pi
  // about X (Y up, looking along -Z), so cam_from_world = diag(1, -1, -1) * qcam_from_world.
  xmlNode* transform = reader.Element("transform");
  Eigen::Matrix3d qcam_from_world;
  const char* const kEntries[3][3] = {
      {"r11", "r12", "r13"}, {"r21", "r22", "r23"}, {"r31", "r32", "r33"}};
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) qcam_from_world(r, c) = reader.Number(transform, kEntries[r][c]);
  }
  CheckRotation(qcam_from_world, file, serial, "<transform> r11..r33");
  const Eigen::Vector3d camera_in_world_m(reader.Number(transform, "x") / 1000.0,
                                          reader.Number(transform, "y") / 1000.0,
                                          reader.Number(transform, "z") / 1000.0);
  const Eigen::Matrix3d cam_from_qcam = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
  const Eigen::Matrix3d cam_from_world_rotation = cam_from_qcam * qcam_from_world;
  SetPose(cam_from_world_rotation, -(cam_from_world_rotation * camera_in_world_m), &camera);
  return camera;
}

// Natural order of names: digit runs compare as numbers ("cam2" < "cam10").
bool NaturalLess(const std::string& a, const std::string& b) {
  size_t i = 0;
  size_t j = 0;
  while (i < a.size() && j < b.size()) {
    const bool digit_a = std::isdigit(static_cast<unsigned char>(a[i])) != 0;
    const bool digit_b = std::isdigit(static_cast<unsigned char>(b[j])) != 0;
    if (digit_a && digit_b) {
      size_t end_a = i;
      size_t end_b = j;
      while (end_a < a.size() && std::isdigit(static_cast<unsigned char>(a[end_a]))) ++end_a;
      while (end_b < b.size() && std::isdigit(static_cast<unsigned char>(b[end_b]))) ++end_b;
      // Compare the digit runs as numbers of any length: without leading zeros, the shorter
      // is smaller, else the first differing digit decides.
      size_t start_a = i;
      size_t start_b = j;
      while (start_a + 1 < end_a && a[start_a] == '0') ++start_a;
      while (start_b + 1 < end_b && b[start_b] == '0') ++start_b;
      const std::string number_a = a.substr(start_a, end_a - start_a);
      const std::string number_b = b.substr(start_b, end_b - start_b);
      if (number_a.size() != number_b.size()) return number_a.size() < number_b.size();
      if (number_a != number_b) return number_a < number_b;
      i = end_a;
      j = end_b;
      continue;
    }
    const int lower_a = std::tolower(static_cast<unsigned char>(a[i]));
    const int lower_b = std::tolower(static_cast<unsigned char>(b[j]));
    if (lower_a != lower_b) return lower_a < lower_b;
    ++i;
    ++j;
  }
  return a.size() - i < b.size() - j;
}

bool EndsWith(const std::string& text, const std::string& suffix) {
  return text.size() >= suffix.size() &&
         text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

Calibration ImportEasyMocap(const fs::path& intri_path, const fs::path& extri_path,
                            const EasyMocapImportOptions& options) {
  const YamlFile intri(intri_path);
  const YamlFile extri(extri_path);
  Calibration calibration;
  for (const std::string& name : ReadNames(intri)) {
    if (calibration.Find(name) != nullptr) {
      throw InputError(intri_path.string() + ": names: camera '" + name + "' appears twice");
    }
    Camera camera;
    camera.name = name;
    camera.intrinsics = ReadEasyMocapIntrinsics(intri, name, options);
    ReadEasyMocapPose(extri, name, &camera);
    CheckCamera(camera, intri_path);
    calibration.cameras.push_back(std::move(camera));
  }
  return calibration;
}

Calibration ImportQualisys(const fs::path& path, const QualisysImportOptions& options) {
  const XmlDocument document = ParseXml(path);
  xmlNode* root = xmlDocGetRootElement(document.get());
  if (root == nullptr ||
      xmlStrcmp(root->name, reinterpret_cast<const xmlChar*>("calibration")) != 0) {
    throw InputError(path.string() + ": expected a <calibration> root element");
  }
  const std::vector<xmlNode*> camera_lists = Children(root, "cameras");
  if (camera_lists.size() != 1) {
    throw InputError(path.string() + ": expected one <cameras> element in <calibration>");
  }

  // Video cameras only, as Pose2Sim's read_qca; then natural order of serials.
  std::vector<Camera> cameras;
  for (xmlNode* element : Children(camera_lists.front(), "camera")) {
    const std::string serial = Attribute(element, "serial").value_or("");
    if (serial.empty()) {
      throw InputError(path.string() + ":" + std::to_string(xmlGetLineNo(element)) +
                       ": <camera> without a serial");
    }
    const std::string model = Attribute(element, "model").value_or("none");
    if (model != "none" && model != "Miqus Video" && model != "Miqus Video UnderWater") {
      spdlog::info("{}: camera '{}' (model '{}') is not a video camera; left out",
                     path.string(), serial, model);
      continue;
    }
    for (const Camera& other : cameras) {
      if (other.name == serial) FailCamera(path, serial, "the serial appears twice");
    }
    cameras.push_back(ReadQualisysCamera(element, path, serial, options));
    CheckCamera(cameras.back(), path);
  }
  if (cameras.empty()) throw InputError(path.string() + ": no video cameras in <cameras>");
  // Sorted through their indices: std::stable_sort's scratch buffer is not aligned for the
  // Eigen members of Camera (it crashed under -march=native).
  std::vector<int> order(cameras.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return NaturalLess(cameras[a].name, cameras[b].name); });
  Calibration calibration;
  for (int i : order) calibration.cameras.push_back(cameras[i]);
  return calibration;
}

Calibration ImportCalibration(const fs::path& path, const CalibrationImportOptions& options) {
  const std::string file_name = path.filename().string();
  if (fs::is_directory(path)) {
    return ImportEasyMocap(path / "intri.yml", path / "extri.yml", options.easymocap);
  }
  if (file_name == "intri.yml" || file_name == "extri.yml") {
    return ImportEasyMocap(path.parent_path() / "intri.yml", path.parent_path() / "extri.yml",
                           options.easymocap);
  }
  if (EndsWith(file_name, ".qca.txt") || EndsWith(file_name, ".qca")) {
    return ImportQualisys(path, options.qualisys);
  }
  if (EndsWith(file_name, ".toml")) return ReadCalibrationToml(path);
  if (!fs::exists(path)) throw InputError(path.string() + ": no such file or folder");
  throw InputError(path.string() +
                   ": unknown calibration format; expected a folder with intri.yml and "
                   "extri.yml (EasyMocap), a .qca.txt file (Qualisys) or a .toml file");
}

}  // namespace mocap
