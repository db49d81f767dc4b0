#include "capture/world_frame.h"

#include <cmath>
#include <cstdio>

#include <Eigen/Dense>

#include "capture/camera_rig.h"
#include "core/config.h"
#include "core/error.h"
#include "core/log.h"

namespace mocap {

RigidTransformd WorldFromFloorBoard(const RigidTransformd& rig_from_board) {
  // Half a turn about the board's x axis: board z (into the board, down) becomes world -Z.
  const RigidTransformd world_from_board(Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX())),
                                         Eigen::Vector3d::Zero());
  return world_from_board * rig_from_board.Inverse();
}

std::vector<WorldPoint> ReadWorldPoints(const std::filesystem::path& path) {
  const nlohmann::json json = ReadJsonFile(path);
  JsonObjectReader reader(json, path.string());
  std::string units = "m";
  reader.Read("units", &units);
  if (units != "m") throw InputError(path.string() + ": units: expected \"m\", got \"" + units + "\"");
  const nlohmann::json& points_json = reader.Raw("points");
  reader.Finish();
  if (!points_json.is_array()) throw InputError(path.string() + ": points: expected an array");
  std::vector<WorldPoint> points;
  for (size_t i = 0; i < points_json.size(); ++i) {
    const std::string where = path.string() + ": points[" + std::to_string(i) + "]";
    JsonObjectReader point_reader(points_json[i], where);
    WorldPoint point;
    point.name = "point " + std::to_string(i);
    point_reader.Read("name", &point.name);
    point.point_in_world = ReadJsonPoint(point_reader.Raw("world"), where + ": world");
    const nlohmann::json& image = point_reader.Raw("image");
    point_reader.Finish();
    if (!image.is_object()) throw InputError(where + ": image: expected {\"camera\": [u, v], ...}");
    for (const auto& [camera, uv] : image.items()) {
      if (!uv.is_array() || uv.size() != 2 || !uv[0].is_number() || !uv[1].is_number()) {
        throw InputError(where + ": image: " + camera + ": expected [u, v] in pixels");
      }
      point.point_in_image[camera] = Eigen::Vector2d(uv[0].get<double>(), uv[1].get<double>());
    }
    points.push_back(point);
  }
  if (points.empty()) throw InputError(path.string() + ": points: no points");
  return points;
}

std::optional<WorldAlignment> AlignToWorldPoints(const std::vector<Camera>& cameras_in_rig,
                                                 const std::vector<WorldPoint>& points) {
  // Triangulate in the rig frame: the point closest to the viewing rays.
  std::vector<Eigen::Vector3d> in_rig, in_world;
  for (const WorldPoint& point : points) {
    std::vector<Eigen::Vector3d> origins, directions;
    for (const Camera& camera : cameras_in_rig) {
      const auto found = point.point_in_image.find(camera.name);
      if (found == point.point_in_image.end()) continue;
      origins.push_back(CameraCenterInWorld(camera));
      directions.push_back(BackProjectRayInWorld(camera, found->second));
    }
    if (origins.size() < 2) {
      spdlog::warn("world points: {} is seen by {} calibrated camera(s), at least 2 are needed; left out", point.name,
                   origins.size());
      continue;
    }
    in_rig.push_back(ClosestPointToLines(origins, directions));
    in_world.push_back(point.point_in_world);
  }
  if (in_rig.size() < 3) return std::nullopt;

  // Kabsch, keeping track of whether the best fit is a reflection.
  Eigen::Vector3d mean_rig = Eigen::Vector3d::Zero(), mean_world = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < in_rig.size(); ++i) {
    mean_rig += in_rig[i];
    mean_world += in_world[i];
  }
  mean_rig /= static_cast<double>(in_rig.size());
  mean_world /= static_cast<double>(in_rig.size());
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < in_rig.size(); ++i) covariance += (in_rig[i] - mean_rig) * (in_world[i] - mean_world).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance, Eigen::ComputeFullU | Eigen::ComputeFullV);
  if (svd.singularValues()(1) < 1e-9 * std::max(1.0, svd.singularValues()(0))) return std::nullopt;
  const Eigen::Matrix3d u = svd.matrixU();
  const Eigen::Matrix3d v = svd.matrixV();
  auto rms_mm = [&](const Eigen::Matrix3d& rotation) {
    double sum = 0.0;
    for (size_t i = 0; i < in_rig.size(); ++i) {
      sum += (rotation * (in_rig[i] - mean_rig) - (in_world[i] - mean_world)).squaredNorm();
    }
    return 1000.0 * std::sqrt(sum / in_rig.size());
  };
  const Eigen::Matrix3d unconstrained = v * u.transpose();
  Eigen::Matrix3d proper = unconstrained;
  WorldAlignment alignment;
  if (unconstrained.determinant() < 0) {
    proper = v * Eigen::Vector3d(1, 1, -1).asDiagonal() * u.transpose();
    // Coplanar points fit a reflection and a rotation equally well: only a clearly better
    // reflection is a mirror.
    alignment.mirrored = rms_mm(proper) > 2.0 * rms_mm(unconstrained) + 5.0;
  }
  alignment.world_from_rig = RigidTransformd::FromMatrix(proper, mean_world - proper * mean_rig);
  alignment.rms_mm = rms_mm(proper);
  alignment.points_used = static_cast<int>(in_rig.size());
  return alignment;
}

bool RigCheckOptions::Check() const {
  if (max_camera_rms_px > 0.0 && max_frame_rms_px > 0.0) return true;
  spdlog::error("rig checks: the thresholds must be positive, got {} and {} px", max_camera_rms_px, max_frame_rms_px);
  return false;
}

RigCheckResult CheckRig(const Calibration& calibration, const BoardSpec& board, const RigBoardObservations& observations,
                        const RigSolution& solution, bool world_has_floor, const std::optional<WorldAlignment>& alignment,
                        const RigCheckOptions& options) {
  if (!options.Check()) throw std::invalid_argument("CheckRig: invalid options");
  RigCheckResult result;
  char text[512];
  const int num_cameras = static_cast<int>(observations.cameras.size());
  const int num_frames = static_cast<int>(observations.frames.size());

  // Every camera overlaps at least one other (else it has no pose).
  for (int c = 0; c < num_cameras; ++c) {
    if (!solution.cam_from_rig[c]) {
      result.problems.push_back("camera " + observations.cameras[c] +
                                " sees the board in no frame together with a calibrated camera; it has no pose");
    }
  }

  // Handedness: no mirrored world, and every observed board in front of its camera.
  if (alignment && alignment->mirrored) {
    result.problems.push_back(
        "the world points are a mirror image of the reconstruction (the best fit is a reflection): check the sign of "
        "one axis in the world-points file");
  }
  const std::vector<Eigen::Vector3d> corners_in_board = board.CornersInBoard();
  for (int c = 0; c < num_cameras; ++c) {
    if (!solution.cam_from_rig[c]) continue;
    for (int f = 0; f < num_frames; ++f) {
      if (!solution.rig_from_board[f] || !observations.detections[c][f]) continue;
      const RigidTransformd cam_from_board = *solution.cam_from_rig[c] * *solution.rig_from_board[f];
      bool in_front = true;
      for (const Eigen::Vector3d& corner : corners_in_board) in_front = in_front && IsInFront(Eigen::Vector3d(cam_from_board * corner));
      // The printed face must face the camera: the board's z points away from it.
      const bool facing = (cam_from_board.rotation * Eigen::Vector3d::UnitZ()).dot(cam_from_board.translation) > 0.0;
      if (!in_front || !facing) {
        result.problems.push_back("camera " + observations.cameras[c] + ", frame " + observations.frames[f] +
                                  ": the solved board lies behind the camera or faces away from it (a mirrored solution)");
      }
    }
  }

  // Cameras above the floor.
  if (world_has_floor) {
    for (const Camera& camera : calibration.cameras) {
      const Eigen::Vector3d centre = CameraCenterInWorld(camera);
      if (centre.z() <= 0.0) {
        std::snprintf(text, sizeof(text),
                      "camera %s is %.3f m below the floor plane (z = 0): the world is upside down (Z points down)",
                      camera.name.c_str(), -centre.z());
        result.problems.push_back(text);
      }
    }
  } else {
    result.notes.push_back("no floor given (--floor-frame or --world-points): the world is the reference camera's frame, "
                           "world_up is unknown and the cameras-above-floor check is not decidable");
  }

  // Reprojection errors, naming the frames that caused them.
  for (int c = 0; c < num_cameras; ++c) {
    if (!solution.cam_from_rig[c] || solution.camera_rms_px[c] <= options.max_camera_rms_px) continue;
    std::string frames;
    for (int f = 0; f < num_frames; ++f) {
      if (solution.frame_rms_px[c][f] > options.max_frame_rms_px) {
        std::snprintf(text, sizeof(text), "%s%s (%.2f px)", frames.empty() ? "" : ", ", observations.frames[f].c_str(),
                      solution.frame_rms_px[c][f]);
        frames += text;
      }
    }
    std::snprintf(text, sizeof(text), "camera %s: RMS reprojection error %.2f px exceeds %.2f px; worst frames: %s",
                  observations.cameras[c].c_str(), solution.camera_rms_px[c], options.max_camera_rms_px,
                  frames.empty() ? solution.camera_worst_frame[c].c_str() : frames.c_str());
    result.problems.push_back(text);
  }
  return result;
}

}  // namespace mocap
