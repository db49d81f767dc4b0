#include "capture/calibrate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "core/error.h"
#include "core/log.h"

namespace mocap {

namespace fs = std::filesystem;

int CameraBoardViews::NumDetected() const {
  return static_cast<int>(std::count_if(detections.begin(), detections.end(),
                                        [](const std::optional<BoardDetection>& d) { return d.has_value(); }));
}

std::vector<std::string> CameraBoardViews::MissedFrames() const {
  std::vector<std::string> missed;
  for (size_t i = 0; i < detections.size(); ++i) {
    if (!detections[i]) missed.push_back(frame_names[i]);
  }
  return missed;
}

bool FrameReadOptions::Check() const {
  if (video_step >= 1) return true;
  spdlog::error("frame reading: video_step must be at least 1, got {}", video_step);
  return false;
}

bool IntrinsicsOptions::Check() const {
  bool ok = true;
  if (min_views < 1 || max_views < min_views) {
    spdlog::error("intrinsics: need 1 <= min_views <= max_views, got {} and {}", min_views, max_views);
    ok = false;
  }
  if (!(max_view_rms_px > 0.0)) {
    spdlog::error("intrinsics: max_view_rms_px must be positive, got {}", max_view_rms_px);
    ok = false;
  }
  return ok;
}

namespace {

bool IsImageFile(const fs::path& path) {
  static const std::set<std::string> extensions = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff"};
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(), [](unsigned char c) { return std::tolower(c); });
  return extensions.count(extension) > 0;
}

// Detects the board in one frame and records it, enforcing one image size per camera.
void AddFrame(const cv::Mat& image, const std::string& name, const std::string& source, const BoardSpec& board,
              const BoardDetectionOptions& options, CameraBoardViews* views) {
  if (views->frame_names.empty()) {
    views->width_px = image.cols;
    views->height_px = image.rows;
  } else if (image.cols != views->width_px || image.rows != views->height_px) {
    throw InputError(source + ": image size " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                     " differs from the camera's first frame (" + std::to_string(views->width_px) + "x" +
                     std::to_string(views->height_px) + "); a camera's frames must all have one size");
  }
  views->frame_names.push_back(name);
  views->detections.push_back(DetectBoard(image, board, options));
  if (!views->detections.back()) spdlog::info("{}: board not found, skipped", source);
}

// Corners of a view as OpenCV points.
std::vector<cv::Point2f> ImagePoints(const BoardDetection& detection) {
  std::vector<cv::Point2f> points;
  for (const Eigen::Vector2d& corner : detection.corners_px) points.emplace_back(corner.x(), corner.y());
  return points;
}

// Board-frame positions of a view's corners as OpenCV points.
std::vector<cv::Point3f> ObjectPoints(const BoardSpec& board, const BoardDetection& detection) {
  std::vector<cv::Point3f> points;
  for (const Eigen::Vector3d& corner : board.CornersInBoard(detection)) points.emplace_back(corner.x(), corner.y(), corner.z());
  return points;
}

constexpr int kCoverageCells = 10;

std::set<int> CoveredCells(const BoardDetection& detection, int width_px, int height_px) {
  std::set<int> cells;
  for (const Eigen::Vector2d& corner : detection.corners_px) {
    const int u = std::clamp(static_cast<int>(corner.x() / width_px * kCoverageCells), 0, kCoverageCells - 1);
    const int v = std::clamp(static_cast<int>(corner.y() / height_px * kCoverageCells), 0, kCoverageCells - 1);
    cells.insert(v * kCoverageCells + u);
  }
  return cells;
}

}  // namespace

CameraBoardViews DetectBoardInFrames(const fs::path& folder_or_video, const std::string& camera, const BoardSpec& board,
                                     const FrameReadOptions& read_options,
                                     const BoardDetectionOptions& detection_options) {
  if (!read_options.Check() || !detection_options.Check()) throw std::invalid_argument("DetectBoardInFrames: invalid options");
  CameraBoardViews views;
  views.camera = camera;
  if (fs::is_directory(folder_or_video)) {
    std::vector<fs::path> files;
    for (const fs::directory_entry& entry : fs::directory_iterator(folder_or_video)) {
      if (entry.is_regular_file() && IsImageFile(entry.path())) files.push_back(entry.path());
    }
    std::sort(files.begin(), files.end());
    if (files.empty()) throw InputError(folder_or_video.string() + ": no images (.png, .jpg, .bmp, .tif) in the folder");
    for (const fs::path& file : files) {
      cv::Mat image;
      try {
        image = cv::imread(file.string(), cv::IMREAD_GRAYSCALE);
      } catch (const cv::Exception& error) {
        throw InputError(file.string() + ": cannot read the image (" + error.what() + ")");
      }
      if (image.empty()) throw InputError(file.string() + ": cannot read the image");
      AddFrame(image, file.filename().string(), file.string(), board, detection_options, &views);
    }
  } else {
    cv::VideoCapture video;
    try {
      video.open(folder_or_video.string());
    } catch (const cv::Exception& error) {
      throw InputError(folder_or_video.string() + ": cannot open the video (" + error.what() + ")");
    }
    if (!video.isOpened()) throw InputError(folder_or_video.string() + ": neither an image folder nor a readable video");
    cv::Mat frame;
    for (int index = 0; video.read(frame); ++index) {
      if (index % read_options.video_step != 0) continue;
      char name[32];
      std::snprintf(name, sizeof(name), "frame %06d", index);
      AddFrame(frame, name, folder_or_video.string() + " " + name, board, detection_options, &views);
    }
    if (views.frame_names.empty()) throw InputError(folder_or_video.string() + ": the video has no frames");
  }
  return views;
}

std::vector<int> SelectCoveringViews(const CameraBoardViews& views, int max_views) {
  std::vector<int> candidates;
  std::vector<std::set<int>> cells;
  for (size_t i = 0; i < views.detections.size(); ++i) {
    if (!views.detections[i]) continue;
    candidates.push_back(static_cast<int>(i));
    cells.push_back(CoveredCells(*views.detections[i], views.width_px, views.height_px));
  }
  std::vector<int> selected;
  std::vector<bool> taken(candidates.size(), false);
  std::set<int> covered;
  while (static_cast<int>(selected.size()) < std::min<int>(max_views, static_cast<int>(candidates.size()))) {
    // The view adding most new cells; once all is covered, the rest in order (more views of the
    // same area still average the noise down).
    int best = -1;
    int best_gain = -1;
    for (size_t c = 0; c < candidates.size(); ++c) {
      if (taken[c]) continue;
      int gain = 0;
      for (int cell : cells[c]) gain += covered.count(cell) == 0 ? 1 : 0;
      if (gain > best_gain) {
        best_gain = gain;
        best = static_cast<int>(c);
      }
    }
    taken[best] = true;
    covered.insert(cells[best].begin(), cells[best].end());
    selected.push_back(candidates[best]);
  }
  std::sort(selected.begin(), selected.end());
  return selected;
}

IntrinsicsResult CalibrateIntrinsics(const BoardSpec& board, const CameraBoardViews& views,
                                     const IntrinsicsOptions& options) {
  if (!options.Check() || !board.Check()) throw std::invalid_argument("CalibrateIntrinsics: invalid options");
  IntrinsicsResult result;
  result.camera = views.camera;
  result.missed_frames = views.MissedFrames();
  if (views.NumDetected() < options.min_views) {
    throw InputError("camera " + views.camera + ": the board was found in " + std::to_string(views.NumDetected()) +
                     " of " + std::to_string(views.frame_names.size()) + " frames, at least " +
                     std::to_string(options.min_views) + " are needed for its intrinsics");
  }
  const std::vector<int> selected = SelectCoveringViews(views, options.max_views);
  std::vector<std::vector<cv::Point3f>> object_points;
  std::vector<std::vector<cv::Point2f>> image_points;
  std::set<int> covered;
  for (int index : selected) {
    object_points.push_back(ObjectPoints(board, *views.detections[index]));
    image_points.push_back(ImagePoints(*views.detections[index]));
    const std::set<int> cells = CoveredCells(*views.detections[index], views.width_px, views.height_px);
    covered.insert(cells.begin(), cells.end());
  }
  result.coverage = static_cast<double>(covered.size()) / (kCoverageCells * kCoverageCells);

  cv::Mat camera_matrix, distortion, per_view_errors, std_intrinsics, std_extrinsics;
  std::vector<cv::Mat> rotations, translations;
  const int flags = options.estimate_k3 ? 0 : cv::CALIB_FIX_K3;
  try {
    result.rms_px = cv::calibrateCamera(object_points, image_points, cv::Size(views.width_px, views.height_px),
                                        camera_matrix, distortion, rotations, translations, std_intrinsics,
                                        std_extrinsics, per_view_errors, flags,
                                        cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-12));
  } catch (const cv::Exception& error) {
    throw InputError("camera " + views.camera + ": OpenCV calibrateCamera failed (" + error.what() + ")");
  }
  camera_matrix.convertTo(camera_matrix, CV_64F);
  distortion.convertTo(distortion, CV_64F);
  CameraIntrinsics& intrinsics = result.intrinsics;
  intrinsics.fx = camera_matrix.at<double>(0, 0);
  intrinsics.fy = camera_matrix.at<double>(1, 1);
  intrinsics.cx = camera_matrix.at<double>(0, 2);
  intrinsics.cy = camera_matrix.at<double>(1, 2);
  const double* coefficients = distortion.ptr<double>();
  intrinsics.k1 = coefficients[0];
  intrinsics.k2 = coefficients[1];
  intrinsics.p1 = coefficients[2];
  intrinsics.p2 = coefficients[3];
  intrinsics.k3 = distortion.total() > 4 ? coefficients[4] : 0.0;
  std_intrinsics.convertTo(std_intrinsics, CV_64F);
  for (int i = 0; i < 4 && i < static_cast<int>(std_intrinsics.total()); ++i) result.stddev_px[i] = std_intrinsics.at<double>(i);
  intrinsics.width_px = views.width_px;
  intrinsics.height_px = views.height_px;
  for (size_t v = 0; v < selected.size(); ++v) {
    const std::string& name = views.frame_names[selected[v]];
    const double rms = per_view_errors.at<double>(static_cast<int>(v));
    result.used_frames.push_back(name);
    result.used_frame_rms_px.push_back(rms);
    if (rms > options.max_view_rms_px) {
      char text[160];
      std::snprintf(text, sizeof(text), "%s (%.2f px)", name.c_str(), rms);
      result.warnings.push_back(text);
    }
  }
  return result;
}

std::optional<RigidTransformd> EstimateBoardPose(const CameraIntrinsics& intrinsics, const BoardSpec& board,
                                                 const BoardDetection& detection) {
  const cv::Matx33d camera_matrix(intrinsics.fx, 0, intrinsics.cx, 0, intrinsics.fy, intrinsics.cy, 0, 0, 1);
  const std::vector<double> distortion = {intrinsics.k1, intrinsics.k2, intrinsics.p1, intrinsics.p2, intrinsics.k3};
  cv::Vec3d rotation, translation;
  bool ok = false;
  try {
    ok = cv::solvePnP(ObjectPoints(board, detection), ImagePoints(detection), camera_matrix, distortion, rotation, translation,
                      false, cv::SOLVEPNP_IPPE);
    if (ok) {
      ok = cv::solvePnP(ObjectPoints(board, detection), ImagePoints(detection), camera_matrix, distortion, rotation, translation,
                        true, cv::SOLVEPNP_ITERATIVE);
    }
  } catch (const cv::Exception& error) {
    spdlog::debug("board pose: OpenCV solvePnP failed: {}", error.what());
    return std::nullopt;
  }
  if (!ok || translation[2] <= 0.0) return std::nullopt;
  return RigidTransformd::FromAxisAngle(Eigen::Vector3d(rotation[0], rotation[1], rotation[2]),
                                        Eigen::Vector3d(translation[0], translation[1], translation[2]));
}

}  // namespace mocap
