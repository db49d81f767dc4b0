#include "capture/calibration_check.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <set>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "capture/camera_rig.h"
#include "capture/sequence.h"
#include "core/error.h"

namespace mocap {

namespace fs = std::filesystem;

namespace {

std::string SizeText(const ImageSize& size) {
  return std::to_string(size.width_px) + "x" + std::to_string(size.height_px);
}

// The name used when exact names fail: lower case without '_', '-' and ' '.
std::string LooseName(const std::string& name) {
  std::string loose;
  for (const char character : name) {
    if (character == '_' || character == '-' || character == ' ') continue;
    loose += static_cast<char>(std::tolower(static_cast<unsigned char>(character)));
  }
  return loose;
}

// The videos and image folders of a sequence, by name, sorted by name.
std::map<std::string, fs::path> SequenceSources(const fs::path& sequence) {
  std::map<std::string, fs::path> sources;
  if (fs::is_directory(sequence / "videos")) {
    for (const fs::directory_entry& entry : fs::directory_iterator(sequence / "videos")) {
      if (entry.is_regular_file() && IsVideoExtension(entry.path().extension().string())) {
        const std::string name = entry.path().stem().string();
        if (!sources.emplace(name, entry.path()).second) {
          spdlog::warn("{}: two videos named {}; using {}", sequence.string(), name,
                       sources.at(name).string());
        }
      }
    }
  }
  if (fs::is_directory(sequence / "images")) {
    for (const fs::directory_entry& entry : fs::directory_iterator(sequence / "images")) {
      if (entry.is_directory()) sources.emplace(entry.path().filename().string(), entry.path());
    }
  }
  return sources;
}

}  // namespace

std::vector<ImageSizeMismatch> CheckImageSizes(
    const Calibration& calibration, const std::map<std::string, ImageSize>& actual_by_camera,
    const ImageSizeCheckOptions& options) {
  for (const auto& [name, size] : actual_by_camera) {
    if (calibration.Find(name) == nullptr) {
      throw std::invalid_argument("CheckImageSizes: no camera named '" + name + "'");
    }
  }
  std::vector<ImageSizeMismatch> mismatches;
  for (const Camera& camera : calibration.cameras) {
    const auto actual = actual_by_camera.find(camera.name);
    if (actual == actual_by_camera.end()) continue;
    ImageSizeMismatch mismatch;
    mismatch.camera = camera.name;
    mismatch.calibrated = {camera.intrinsics.width_px, camera.intrinsics.height_px};
    mismatch.actual = actual->second;
    if (mismatch.calibrated == mismatch.actual) continue;

    // A small difference in each direction, or one scale for both: the image resampled.
    const int width_difference = std::abs(mismatch.actual.width_px - mismatch.calibrated.width_px);
    const int height_difference =
        std::abs(mismatch.actual.height_px - mismatch.calibrated.height_px);
    const std::string sizes = camera.name + ": calibrated " + SizeText(mismatch.calibrated) +
                              ", video " + SizeText(mismatch.actual) + ": ";
    const bool positive = mismatch.actual.width_px > 0 && mismatch.actual.height_px > 0;
    const double x_scale = static_cast<double>(mismatch.actual.width_px) / mismatch.calibrated.width_px;
    const double y_scale = static_cast<double>(mismatch.actual.height_px) / mismatch.calibrated.height_px;
    const bool small = width_difference < options.max_alignment_px && height_difference < options.max_alignment_px;
    const bool uniform = std::abs(x_scale / y_scale - 1) <= options.max_aspect_change;
    if (positive && (small || uniform)) {
      mismatch.decision = ImageSizeDecision::kResampled;
      mismatch.explanation = sizes + "taken as the calibrated image resampled to the video's size (x " +
                             std::to_string(x_scale) + ", y " + std::to_string(y_scale) +
                             "); focal lengths and principal point scaled with it";
    } else {
      mismatch.decision = ImageSizeDecision::kUnresolved;
      mismatch.explanation =
          sizes + "unresolved (neither a small resampling nor a uniform scale: rotated, or another "
                  "camera?); camera left unchanged";
    }
    mismatches.push_back(mismatch);
  }
  return mismatches;
}

Calibration ApplyImageSizeDecisions(const Calibration& calibration,
                                    const std::vector<ImageSizeMismatch>& mismatches) {
  Calibration adjusted = calibration;
  for (const ImageSizeMismatch& mismatch : mismatches) {
    if (mismatch.decision != ImageSizeDecision::kResampled) continue;
    Camera* camera = adjusted.Find(mismatch.camera);
    if (camera == nullptr) {
      throw std::invalid_argument("ApplyImageSizeDecisions: no camera named '" +
                                  mismatch.camera + "'");
    }
    *camera = ResizeCameraImage(*camera, mismatch.actual.width_px, mismatch.actual.height_px);
  }
  return adjusted;
}

CameraSourceMatch MatchCamerasToVideos(const Calibration& calibration,
                                       const fs::path& sequence) {
  std::map<std::string, fs::path> sources = SequenceSources(sequence);
  CameraSourceMatch match;
  std::map<std::string, CameraSource> matched_by_camera;
  std::vector<std::string> cameras_left;

  // 1. Equal names.
  for (const Camera& camera : calibration.cameras) {
    const auto source = sources.find(camera.name);
    if (source == sources.end()) {
      cameras_left.push_back(camera.name);
      continue;
    }
    matched_by_camera[camera.name] = {camera.name, source->first, source->second};
    sources.erase(source);
  }

  // 2. Equal loose names, where exactly one source has the camera's loose name.
  std::vector<std::string> cameras_still_left;
  for (const std::string& camera : cameras_left) {
    std::vector<std::string> candidates;
    for (const auto& [name, path] : sources) {
      if (LooseName(name) == LooseName(camera)) candidates.push_back(name);
    }
    if (candidates.size() != 1) {
      cameras_still_left.push_back(camera);
      continue;
    }
    matched_by_camera[camera] = {camera, candidates.front(), sources.at(candidates.front())};
    sources.erase(candidates.front());
  }

  // 3. Sorted order, only when no name matched at all and the counts agree.
  if (matched_by_camera.empty() && !cameras_still_left.empty() &&
      cameras_still_left.size() == sources.size()) {
    std::vector<std::string> sorted_cameras = cameras_still_left;
    std::sort(sorted_cameras.begin(), sorted_cameras.end());
    auto source = sources.begin();
    for (const std::string& camera : sorted_cameras) {
      const std::string warning = sequence.string() + ": camera '" + camera +
                                  "' matches no video by name; taking '" + source->first +
                                  "' by sorted order";
      spdlog::warn("{}", warning);
      match.warnings.push_back(warning);
      matched_by_camera[camera] = {camera, source->first, source->second};
      ++source;
    }
    sources.clear();
    cameras_still_left.clear();
  }

  for (const Camera& camera : calibration.cameras) {
    const auto found = matched_by_camera.find(camera.name);
    if (found != matched_by_camera.end()) match.matched.push_back(found->second);
  }
  match.cameras_without_source = cameras_still_left;
  for (const auto& [name, path] : sources) match.sources_without_camera.push_back(name);
  return match;
}

ImageSize SourceImageSize(const fs::path& video_or_image_folder) {
  if (fs::is_directory(video_or_image_folder)) {
    std::set<fs::path> images;
    for (const fs::directory_entry& entry : fs::directory_iterator(video_or_image_folder)) {
      const std::string extension = entry.path().extension().string();
      if (extension == ".png" || extension == ".jpg") images.insert(entry.path());
    }
    if (images.empty()) {
      throw InputError(video_or_image_folder.string() + ": no .png or .jpg images");
    }
    const cv::Mat image = cv::imread(images.begin()->string(), cv::IMREAD_UNCHANGED);
    if (image.empty()) throw InputError(images.begin()->string() + ": cannot be read as an image");
    return {image.cols, image.rows};
  }
  cv::VideoCapture video;
  try {
    // FFmpeg only: with CAP_ANY a file FFmpeg cannot read is offered to camera backends
    // (FireWire, V4L), which probe USB devices and leak doing so.
    video.open(video_or_image_folder.string(), cv::CAP_FFMPEG);
  } catch (const cv::Exception& error) {
    throw InputError(video_or_image_folder.string() + ": cannot be opened as a video: " +
                     error.msg);
  }
  if (!video.isOpened()) {
    throw InputError(video_or_image_folder.string() + ": cannot be opened as a video");
  }
  const ImageSize size{static_cast<int>(video.get(cv::CAP_PROP_FRAME_WIDTH)),
                       static_cast<int>(video.get(cv::CAP_PROP_FRAME_HEIGHT))};
  if (size.width_px <= 0 || size.height_px <= 0) {
    throw InputError(video_or_image_folder.string() + ": the video reports no frame size");
  }
  return size;
}

SequenceCameras OpenSequenceCameras(const fs::path& sequence) {
  const fs::path calibration_path = sequence / "calibration.toml";
  if (!fs::exists(calibration_path)) throw InputError(calibration_path.string() + ": no calibration in the sequence");
  const Calibration calibration = ReadCalibrationToml(calibration_path);
  const CameraSourceMatch match = MatchCamerasToVideos(calibration, sequence);
  SequenceCameras cameras;
  cameras.warnings = match.warnings;
  for (const std::string& camera : match.cameras_without_source) {
    cameras.warnings.push_back(camera + ": in " + calibration_path.string() + " but has no video or image folder; left out");
  }
  for (const std::string& source : match.sources_without_camera) {
    cameras.warnings.push_back(source + ": frames without a camera in " + calibration_path.string() + "; left out");
  }
  std::map<std::string, ImageSize> sizes;
  for (const CameraSource& source : match.matched) sizes[source.camera] = SourceImageSize(source.path);
  const std::vector<ImageSizeMismatch> mismatches = CheckImageSizes(calibration, sizes);
  const Calibration resolved = ApplyImageSizeDecisions(calibration, mismatches);
  cameras.calibration = resolved;
  cameras.calibration.cameras.clear();
  for (const CameraSource& source : match.matched) {
    const auto mismatch = std::find_if(mismatches.begin(), mismatches.end(),
                                       [&](const ImageSizeMismatch& m) { return m.camera == source.camera; });
    if (mismatch != mismatches.end()) {
      cameras.warnings.push_back(mismatch->explanation);
      if (mismatch->decision == ImageSizeDecision::kUnresolved) continue;
    }
    cameras.calibration.cameras.push_back(*resolved.Find(source.camera));
    cameras.sources.push_back(source);
  }
  for (const std::string& warning : cameras.warnings) spdlog::warn("{}", warning);
  if (cameras.sources.empty()) {
    throw InputError(sequence.string() + ": no camera of " + calibration_path.string() +
                     " has usable frames (videos/<camera>.mp4|avi|mkv|mov or images/<camera>/)");
  }
  return cameras;
}

}  // namespace mocap
