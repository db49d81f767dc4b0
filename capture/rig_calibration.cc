#include "capture/rig_calibration.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/log.h"

namespace mocap {

namespace fs = std::filesystem;

bool RigCalibrationOptions::Check() const {
  bool ok = board.Check() && read.Check() && detection.Check() && intrinsics.Check() && extrinsics.Check() &&
            checks.Check();
  if (intrinsics_dir.empty() && initial_calibration.empty()) {
    spdlog::error("calibrate: give the intrinsics images (--intrinsics) or a calibration to take them from (--initial)");
    ok = false;
  }
  if (!floor_frame.empty() && !world_points.empty()) {
    spdlog::error("calibrate: the world comes from a floor board or from world points, not both");
    ok = false;
  }
  if ((!floor_frame.empty() || !world_points.empty()) && extrinsics_dir.empty()) {
    spdlog::error("calibrate: a world frame (floor board or world points) needs the extrinsic views (--extrinsics)");
    ok = false;
  }
  if (!(max_intrinsics_rms_px > 0.0)) {
    spdlog::error("calibrate: the intrinsic error threshold must be positive, got {} px", max_intrinsics_rms_px);
    ok = false;
  }
  return ok;
}

namespace {

struct CameraInput {
  std::string camera;
  fs::path path;
};

// One image folder or video per camera, in name order.
std::vector<CameraInput> ListCameraInputs(const fs::path& dir, const std::string& what) {
  if (!fs::is_directory(dir)) throw InputError(dir.string() + ": " + what + " folder not found");
  static const std::set<std::string> video_extensions = {".mp4", ".avi", ".mkv", ".mov"};
  std::vector<CameraInput> inputs;
  for (const fs::directory_entry& entry : fs::directory_iterator(dir)) {
    if (entry.is_directory()) {
      inputs.push_back({entry.path().filename().string(), entry.path()});
    } else if (entry.is_regular_file() && video_extensions.count(entry.path().extension().string()) > 0) {
      inputs.push_back({entry.path().stem().string(), entry.path()});
    }
  }
  std::sort(inputs.begin(), inputs.end(), [](const CameraInput& a, const CameraInput& b) { return a.camera < b.camera; });
  if (inputs.empty()) throw InputError(dir.string() + ": no camera folders or videos for the " + what);
  return inputs;
}

CameraBoardViews DetectCamera(const CameraInput& input, const RigCalibrationOptions& options, const std::string& what) {
  CameraBoardViews views = DetectBoardInFrames(input.path, input.camera, options.board, options.read, options.detection);
  const std::vector<std::string> missed = views.MissedFrames();
  std::string missed_list;
  for (const std::string& name : missed) missed_list += (missed_list.empty() ? "" : ", ") + name;
  spdlog::info("{} {}: board found in {} of {} frames{}{}", what, input.camera, views.NumDetected(),
               views.frame_names.size(), missed.empty() ? "" : "; skipped: ", missed_list);
  return views;
}

int FindFrame(const std::vector<std::string>& frames, const std::string& name_or_index) {
  for (size_t f = 0; f < frames.size(); ++f) {
    if (frames[f] == name_or_index) return static_cast<int>(f);
  }
  char* end = nullptr;
  const long index = std::strtol(name_or_index.c_str(), &end, 10);
  if (end != name_or_index.c_str() && *end == '\0' && index >= 0 && index < static_cast<long>(frames.size())) {
    return static_cast<int>(index);
  }
  throw InputError("--floor-frame " + name_or_index + ": no such extrinsic frame (give a frame name as reported, or an "
                   "index from 0 to " + std::to_string(frames.size() - 1) + ")");
}

}  // namespace

RigCalibrationResult CalibrateRig(const RigCalibrationOptions& options) {
  if (!options.Check()) throw InputError("calibrate: invalid options (see above)");
  RigCalibrationResult result;
  result.board = options.board;
  char text[512];

  // 1. Intrinsics, per camera.
  std::map<std::string, CameraIntrinsics> intrinsics_by_camera;
  std::vector<std::string> camera_order;
  if (!options.intrinsics_dir.empty()) {
    for (const CameraInput& input : ListCameraInputs(options.intrinsics_dir, "intrinsics")) {
      const CameraBoardViews views = DetectCamera(input, options, "intrinsics");
      IntrinsicsResult intrinsics = CalibrateIntrinsics(options.board, views, options.intrinsics);
      spdlog::info("intrinsics {}: {} views, RMS {:.3f} px, fx {:.1f} fy {:.1f} cx {:.1f} cy {:.1f}", input.camera,
                   intrinsics.used_frames.size(), intrinsics.rms_px, intrinsics.intrinsics.fx, intrinsics.intrinsics.fy,
                   intrinsics.intrinsics.cx, intrinsics.intrinsics.cy);
      if (intrinsics.rms_px > options.max_intrinsics_rms_px) {
        std::string frames;
        for (const std::string& warning : intrinsics.warnings) frames += (frames.empty() ? "" : ", ") + warning;
        std::snprintf(text, sizeof(text), "camera %s: intrinsic RMS error %.2f px exceeds %.2f px; worst views: %s",
                      input.camera.c_str(), intrinsics.rms_px, options.max_intrinsics_rms_px, frames.c_str());
        result.checks.problems.push_back(text);
      }
      intrinsics_by_camera[input.camera] = intrinsics.intrinsics;
      camera_order.push_back(input.camera);
      result.intrinsics.push_back(std::move(intrinsics));
    }
  } else {
    const Calibration initial = ReadCalibrationToml(options.initial_calibration);
    for (const Camera& camera : initial.cameras) {
      intrinsics_by_camera[camera.name] = camera.intrinsics;
      camera_order.push_back(camera.name);
    }
  }

  // Intrinsics only: identity poses, and the report says so.
  if (options.extrinsics_dir.empty()) {
    double sum_squared = 0.0;
    for (const std::string& name : camera_order) {
      Camera camera;
      camera.name = name;
      camera.intrinsics = intrinsics_by_camera[name];
      result.calibration.cameras.push_back(camera);
    }
    for (const IntrinsicsResult& intrinsics : result.intrinsics) sum_squared += intrinsics.rms_px * intrinsics.rms_px;
    result.calibration.error = result.intrinsics.empty() ? 0.0 : std::sqrt(sum_squared / result.intrinsics.size());
    result.world_source = "none (intrinsics only)";
    result.checks.notes.push_back("extrinsics not calibrated (no --extrinsics): the written camera poses are identities");
    return result;
  }

  // 2. Extrinsic views: every camera needs intrinsics, one image size and the same frames, and
  // the board must number its corners the same way in every view.
  if (!options.board.IsOriented()) {
    throw InputError("board " + options.board.ToString() +
                     ": a checkerboard with both square counts odd or both even looks the same after a half turn, "
                     "so cameras can disagree on its corner numbering; the extrinsics need an odd x even board "
                     "(e.g. 4x7 inner corners)");
  }
  const std::vector<CameraInput> inputs = ListCameraInputs(options.extrinsics_dir, "extrinsics");
  if (inputs.size() < 2) {
    throw InputError(options.extrinsics_dir.string() + ": " + std::to_string(inputs.size()) +
                     " camera(s); the extrinsics need at least 2");
  }
  RigBoardObservations& observations = result.observations;
  for (const CameraInput& input : inputs) {
    const auto found = intrinsics_by_camera.find(input.camera);
    if (found == intrinsics_by_camera.end()) {
      throw InputError(input.path.string() + ": camera " + input.camera + " has no intrinsics (not in " +
                       (options.intrinsics_dir.empty() ? options.initial_calibration : options.intrinsics_dir).string() +
                       ")");
    }
    const CameraBoardViews views = DetectCamera(input, options, "extrinsics");
    if (views.width_px != found->second.width_px || views.height_px != found->second.height_px) {
      throw InputError(input.path.string() + ": images are " + std::to_string(views.width_px) + "x" +
                       std::to_string(views.height_px) + " but the camera's intrinsics are for " +
                       std::to_string(found->second.width_px) + "x" + std::to_string(found->second.height_px));
    }
    if (!observations.cameras.empty() && views.frame_names.size() != observations.frames.size()) {
      throw InputError(input.path.string() + ": " + std::to_string(views.frame_names.size()) + " frames, but " +
                       observations.cameras.front() + " has " + std::to_string(observations.frames.size()) +
                       "; synchronised views need the same number per camera");
    }
    if (observations.cameras.empty()) observations.frames = views.frame_names;
    observations.cameras.push_back(input.camera);
    observations.intrinsics.push_back(found->second);
    observations.detections.push_back(views.detections);
  }
  int shared_frames = 0;
  for (size_t f = 0; f < observations.frames.size(); ++f) {
    int seen = 0;
    for (const auto& per_camera : observations.detections) seen += per_camera[f] ? 1 : 0;
    shared_frames += seen >= 2 ? 1 : 0;
  }
  if (shared_frames == 0) {
    throw InputError(options.extrinsics_dir.string() + ": in no frame do two cameras see the board together");
  }

  // 3. Initial poses and the bundle adjustment.
  result.initial = InitialRigPoses(options.board, observations, options.extrinsics);
  result.adjusted = AdjustRig(options.board, observations, *result.initial, options.extrinsics);
  const RigSolution& adjusted = *result.adjusted;
  spdlog::info("bundle adjustment: RMS {:.3f} px (initial {:.3f} px); {}", adjusted.rms_px, result.initial->rms_px,
               adjusted.solver_report);

  // 4. The world frame.
  RigidTransformd world_from_rig = RigidTransformd::Identity();
  bool world_has_floor = false;
  if (!options.floor_frame.empty()) {
    const int frame = FindFrame(observations.frames, options.floor_frame);
    if (!adjusted.rig_from_board[frame]) {
      throw InputError("--floor-frame " + options.floor_frame + ": no calibrated camera sees the board in that frame");
    }
    world_from_rig = WorldFromFloorBoard(*adjusted.rig_from_board[frame]);
    result.world_source = "floor board in frame " + observations.frames[frame];
    world_has_floor = true;
  } else if (!options.world_points.empty()) {
    std::vector<Camera> cameras_in_rig;
    for (size_t c = 0; c < observations.cameras.size(); ++c) {
      if (!adjusted.cam_from_rig[c]) continue;
      Camera camera;
      camera.name = observations.cameras[c];
      camera.intrinsics = observations.intrinsics[c];
      camera.cam_from_world = *adjusted.cam_from_rig[c];
      cameras_in_rig.push_back(camera);
    }
    result.alignment = AlignToWorldPoints(cameras_in_rig, ReadWorldPoints(options.world_points));
    if (!result.alignment) {
      throw InputError(options.world_points.string() +
                       ": fewer than 3 non-collinear points are seen by 2 or more calibrated cameras");
    }
    world_from_rig = result.alignment->world_from_rig;
    std::snprintf(text, sizeof(text), "surveyed points (%s): %d points, RMS %.1f mm",
                  options.world_points.string().c_str(), result.alignment->points_used, result.alignment->rms_mm);
    result.world_source = text;
    world_has_floor = true;
  } else {
    result.world_source = "reference camera " + observations.cameras[options.extrinsics.reference_camera];
  }
  if (world_has_floor) result.world_up = Eigen::Vector3d::UnitZ();

  // 5. The calibration in the world, and the checks.
  const RigidTransformd rig_from_world = world_from_rig.Inverse();
  for (size_t c = 0; c < observations.cameras.size(); ++c) {
    if (!adjusted.cam_from_rig[c]) continue;
    Camera camera;
    camera.name = observations.cameras[c];
    camera.intrinsics = observations.intrinsics[c];
    camera.cam_from_world = *adjusted.cam_from_rig[c] * rig_from_world;
    result.calibration.cameras.push_back(camera);
  }
  result.calibration.adjusted = true;
  result.calibration.error = adjusted.rms_px;
  const RigCheckResult checks =
      CheckRig(result.calibration, options.board, observations, adjusted, world_has_floor, result.alignment, options.checks);
  result.checks.problems.insert(result.checks.problems.end(), checks.problems.begin(), checks.problems.end());
  result.checks.notes.insert(result.checks.notes.end(), checks.notes.begin(), checks.notes.end());
  if (!adjusted.converged) result.checks.notes.push_back("the bundle adjustment stopped before converging: " + adjusted.solver_report);
  return result;
}

namespace {

std::string TomlString(const std::string& text) {
  std::string quoted = "\"";
  for (char character : text) {
    if (character == '"' || character == '\\') quoted += '\\';
    quoted += character;
  }
  return quoted + "\"";
}

}  // namespace

std::string RigCalibrationToml(const RigCalibrationResult& result, bool forced) {
  // The core writer ends with the [metadata] section, so keys appended here land in it.
  std::string text = CalibrationToTomlString(result.calibration);
  text += "world_source = " + TomlString(result.world_source) + "\n";
  if (result.world_up) {
    char up[96];
    std::snprintf(up, sizeof(up), "world_up = [ %g, %g, %g]\n", result.world_up->x(), result.world_up->y(),
                  result.world_up->z());
    text += up;
  }
  text += std::string("checks_passed = ") + (result.checks.Passed() ? "true" : "false") + "\n";
  if (forced && !result.checks.Passed()) {
    text += "forced = true\nfailed_checks = [";
    for (size_t i = 0; i < result.checks.problems.size(); ++i) {
      text += (i == 0 ? " " : ", ") + TomlString(result.checks.problems[i]);
    }
    text += "]\n";
  }
  return text;
}

namespace {

nlohmann::json IntrinsicsJson(const CameraIntrinsics& intrinsics) {
  return {{"size", {intrinsics.width_px, intrinsics.height_px}},
          {"fx", intrinsics.fx},
          {"fy", intrinsics.fy},
          {"cx", intrinsics.cx},
          {"cy", intrinsics.cy},
          {"distortions", {intrinsics.k1, intrinsics.k2, intrinsics.p1, intrinsics.p2, intrinsics.k3}}};
}

}  // namespace

nlohmann::json RigCalibrationReportJson(const RigCalibrationOptions& options, const RigCalibrationResult& result,
                                        bool forced) {
  nlohmann::json report;
  report["board"] = options.board.ToString();
  report["inputs"] = {{"intrinsics", options.intrinsics_dir.string()},
                      {"initial_calibration", options.initial_calibration.string()},
                      {"extrinsics", options.extrinsics_dir.string()},
                      {"floor_frame", options.floor_frame},
                      {"world_points", options.world_points.string()}};
  report["thresholds"] = {{"max_intrinsics_rms_px", options.max_intrinsics_rms_px},
                          {"max_camera_rms_px", options.checks.max_camera_rms_px},
                          {"max_frame_rms_px", options.checks.max_frame_rms_px}};
  // The rest of the effective configuration, so that a result can be reproduced.
  report["options"] = {{"video_step", options.read.video_step},
                       {"search_size_px", options.detection.search_size_px},
                       {"refine_half_window_px", options.detection.refine_half_window_px},
                       {"max_views", options.intrinsics.max_views},
                       {"min_views", options.intrinsics.min_views},
                       {"estimate_k3", options.intrinsics.estimate_k3},
                       {"reference_camera", options.extrinsics.reference_camera},
                       {"loss_scale_px", options.extrinsics.loss_scale_px},
                       {"max_iterations", options.extrinsics.max_iterations}};
  nlohmann::json intrinsics = nlohmann::json::array();
  for (size_t c = 0; c < result.intrinsics.size(); ++c) {
    const IntrinsicsResult& camera = result.intrinsics[c];
    nlohmann::json used = nlohmann::json::array();
    for (size_t v = 0; v < camera.used_frames.size(); ++v) {
      used.push_back({{"frame", camera.used_frames[v]}, {"rms_px", camera.used_frame_rms_px[v]}});
    }
    nlohmann::json entry = IntrinsicsJson(camera.intrinsics);
    entry["camera"] = camera.camera;
    entry["rms_px"] = camera.rms_px;
    entry["stddev_fx_fy_cx_cy_px"] = camera.stddev_px;
    entry["coverage"] = camera.coverage;
    entry["used_frames"] = used;
    entry["missed_frames"] = camera.missed_frames;
    intrinsics.push_back(entry);
  }
  report["intrinsics"] = intrinsics;
  if (result.adjusted) {
    const RigSolution& adjusted = *result.adjusted;
    nlohmann::json cameras = nlohmann::json::array();
    for (size_t c = 0; c < result.observations.cameras.size(); ++c) {
      nlohmann::json camera = {{"camera", result.observations.cameras[c]},
                               {"posed", adjusted.cam_from_rig[c].has_value()},
                               {"rms_px", adjusted.camera_rms_px[c]},
                               {"rms_mm", adjusted.camera_rms_mm[c]},
                               {"initial_rms_px", result.initial->camera_rms_px[c]},
                               {"corners", adjusted.camera_corners[c]},
                               {"worst_frame", adjusted.camera_worst_frame[c]}};
      const Camera* calibrated = result.calibration.Find(result.observations.cameras[c]);
      if (calibrated != nullptr) {
        const Eigen::Vector3d centre = CameraCenterInWorld(*calibrated);
        camera["centre_in_world_m"] = {centre.x(), centre.y(), centre.z()};
      }
      cameras.push_back(camera);
    }
    int posed_frames = 0;
    for (const auto& pose : adjusted.rig_from_board) posed_frames += pose ? 1 : 0;
    report["extrinsics"] = {{"cameras", cameras},
                            {"frames", result.observations.frames.size()},
                            {"posed_frames", posed_frames},
                            {"rms_px", adjusted.rms_px},
                            {"initial_rms_px", result.initial->rms_px},
                            {"converged", adjusted.converged},
                            {"solver", adjusted.solver_report}};
  } else {
    report["extrinsics"] = nullptr;
  }
  report["world"] = {{"source", result.world_source}};
  if (result.world_up) {
    report["world"]["world_up"] = {result.world_up->x(), result.world_up->y(), result.world_up->z()};
  } else {
    report["world"]["world_up"] = nullptr;
  }
  if (result.alignment) {
    report["world"]["points_rms_mm"] = result.alignment->rms_mm;
    report["world"]["mirrored"] = result.alignment->mirrored;
  }
  report["checks"] = {{"passed", result.checks.Passed()}, {"problems", result.checks.problems}, {"notes", result.checks.notes}};
  report["forced"] = forced && !result.checks.Passed();
  return report;
}

cv::Mat DrawRigTopView(const RigCalibrationResult& result, int size_px) {
  cv::Mat image(size_px, size_px, CV_8UC3, cv::Scalar(255, 255, 255));
  if (!result.adjusted) {
    // Intrinsics only: no rig to draw; list the per-camera errors.
    cv::putText(image, "intrinsics only (no --extrinsics): no rig to draw", cv::Point(10, 25), cv::FONT_HERSHEY_SIMPLEX,
                0.55, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    for (size_t c = 0; c < result.intrinsics.size(); ++c) {
      char text[160];
      std::snprintf(text, sizeof(text), "%s: RMS %.3f px from %zu views", result.intrinsics[c].camera.c_str(),
                    result.intrinsics[c].rms_px, result.intrinsics[c].used_frames.size());
      cv::putText(image, text, cv::Point(10, 60 + 25 * static_cast<int>(c)), cv::FONT_HERSHEY_SIMPLEX, 0.5,
                  cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    }
    return image;
  }
  // Plane coordinates: world X, Y with a known up; else the reference camera's X and Z (a level
  // camera's view from above).
  const bool up_known = result.world_up.has_value();
  const RigidTransformd world_from_rig = [&]() {
    if (!result.adjusted || result.calibration.cameras.empty()) return RigidTransformd::Identity();
    const size_t c = static_cast<size_t>(std::find(result.observations.cameras.begin(), result.observations.cameras.end(),
                                                   result.calibration.cameras.front().name) -
                                         result.observations.cameras.begin());
    return (result.calibration.cameras.front().cam_from_world.Inverse() * *result.adjusted->cam_from_rig[c]);
  }();
  auto plane = [&](const Eigen::Vector3d& point_in_world) {
    return up_known ? Eigen::Vector2d(point_in_world.x(), point_in_world.y())
                    : Eigen::Vector2d(point_in_world.x(), point_in_world.z());
  };
  std::vector<std::vector<Eigen::Vector2d>> boards;
  if (result.adjusted) {
    for (const auto& rig_from_board : result.adjusted->rig_from_board) {
      if (!rig_from_board) continue;
      std::vector<Eigen::Vector2d> outline;
      const std::vector<Eigen::Vector3d> corners = result.board.CornersInBoard();
      const int columns = result.board.inner_corners_x;
      const int last = result.board.NumCorners() - 1;
      for (int k : {0, columns - 1, last, last - columns + 1}) {
        outline.push_back(plane(world_from_rig * (*rig_from_board * corners[k])));
      }
      boards.push_back(outline);
    }
  }
  Eigen::Vector2d low(1e9, 1e9), high(-1e9, -1e9);
  auto extend = [&](const Eigen::Vector2d& point) {
    low = low.cwiseMin(point);
    high = high.cwiseMax(point);
  };
  for (const Camera& camera : result.calibration.cameras) extend(plane(CameraCenterInWorld(camera)));
  for (const auto& outline : boards) for (const Eigen::Vector2d& point : outline) extend(point);
  extend(Eigen::Vector2d::Zero());
  const double span = std::max(0.5, (high - low).maxCoeff()) * 1.3;
  const Eigen::Vector2d middle = 0.5 * (low + high);
  auto pixel = [&](const Eigen::Vector2d& point) {
    // Up in the picture is +Y (or the camera's +Z).
    return cv::Point(static_cast<int>(size_px / 2 + (point.x() - middle.x()) / span * size_px),
                     static_cast<int>(size_px / 2 - (point.y() - middle.y()) / span * size_px));
  };
  // Metre grid and the world axes.
  for (double x = std::floor(middle.x() - span); x <= middle.x() + span; x += 1.0) {
    cv::line(image, pixel({x, middle.y() - span}), pixel({x, middle.y() + span}), cv::Scalar(230, 230, 230));
  }
  for (double y = std::floor(middle.y() - span); y <= middle.y() + span; y += 1.0) {
    cv::line(image, pixel({middle.x() - span, y}), pixel({middle.x() + span, y}), cv::Scalar(230, 230, 230));
  }
  cv::arrowedLine(image, pixel({0, 0}), pixel({0.5, 0}), cv::Scalar(0, 0, 220), 2);
  cv::arrowedLine(image, pixel({0, 0}), pixel({0, 0.5}), cv::Scalar(0, 160, 0), 2);
  for (const auto& outline : boards) {
    std::vector<cv::Point> polygon;
    for (const Eigen::Vector2d& point : outline) polygon.push_back(pixel(point));
    cv::polylines(image, polygon, true, cv::Scalar(200, 140, 60), 1, cv::LINE_AA);
  }
  for (const Camera& camera : result.calibration.cameras) {
    const Eigen::Vector3d centre = CameraCenterInWorld(camera);
    const Eigen::Vector3d axis = camera.cam_from_world.rotation.conjugate() * Eigen::Vector3d::UnitZ();
    cv::circle(image, pixel(plane(centre)), 7, cv::Scalar(40, 40, 40), cv::FILLED, cv::LINE_AA);
    cv::arrowedLine(image, pixel(plane(centre)), pixel(plane(centre + 0.5 * axis)), cv::Scalar(40, 40, 40), 2, cv::LINE_AA);
    std::string label = camera.name;
    if (result.adjusted) {
      for (size_t c = 0; c < result.observations.cameras.size(); ++c) {
        if (result.observations.cameras[c] != camera.name) continue;
        char text[128];
        std::snprintf(text, sizeof(text), " %.2f px / %.1f mm", result.adjusted->camera_rms_px[c],
                      result.adjusted->camera_rms_mm[c]);
        label += text;
      }
    }
    // Labels right of the camera, or left of it near the right edge.
    int baseline = 0;
    const cv::Size text_size = cv::getTextSize(label, cv::FONT_HERSHEY_SIMPLEX, 0.5, 1, &baseline);
    cv::Point origin = pixel(plane(centre)) + cv::Point(10, -10);
    if (origin.x + text_size.width > size_px - 5) origin.x = pixel(plane(centre)).x - 10 - text_size.width;
    cv::putText(image, label, origin, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  const std::string title = std::string(up_known ? "seen from above (world X right, Y up; 1 m grid)"
                                                 : "seen from above the reference camera (its X right, Z up; 1 m grid)") +
                            (result.checks.Passed() ? "" : "  CHECKS FAILED");
  cv::putText(image, title, cv::Point(10, 25), cv::FONT_HERSHEY_SIMPLEX, 0.55,
              result.checks.Passed() ? cv::Scalar(0, 0, 0) : cv::Scalar(0, 0, 220), 1, cv::LINE_AA);
  return image;
}

}  // namespace mocap
