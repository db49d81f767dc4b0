// Does a calibration fit the recording it is used with? Which camera is which video, and do the
// calibrated image sizes agree with the videos' frames?
//
// Matching cameras to videos (DESIGN.md): a camera's `name` equals the video's file stem (or
// image folder name); cameras left over then match sources whose names are equal after lower-
// casing and dropping '_', '-' and ' ' (so Pose2Sim's "cam_01" is the video cam01.mp4, as the
// laboratory's Calib_qualisys.toml needs); only when no name matches at all and the counts
// agree are they paired by sorted order, with a warning per pair. Cameras without a source and
// sources without a camera are reported by name.
//
// Image sizes, the decision (checked on the Pose2Sim recording, whose calibration says 1088x1920
// for all cameras while cam01/cam02 of the balancing trial decode as 1080x1920):
//   The 1080-wide videos are the calibrated 1088-wide image resampled horizontally, not cut.
//   Evidence: the calibration session's own 1088-wide stills (background/ plates) against the
//   median frame of cam01/cam02: the normalised correlation of horizontal image gradients is
//   0.553 / 0.701 for the still scaled by 1080/1088, against 0.466 / 0.455 for the best 1080-wide
//   window cut from it (3 / 2 px from the left) and 0.237 / 0.314 for the right side cut (window
//   at 0); tests/capture/calibration_check_test.cc checks it on the shipped data. (cam01's H.264
//   SPS codes 1088 columns and crops 8 at the right, as any 1080-wide H.264 stream does: it says
//   how the encoder padded the 1080-wide picture, not how that picture came from the camera's.)
//   Hence: a video whose size differs from the calibration's by less than `max_alignment_px` in
//   each direction, or by one common scale factor, is the calibrated image resampled: each axis's
//   focal length and principal point scale with it (pixel centres at integers), so a world point
//   lands on the resampled pixel. Any other disagreement (a rotated video, another camera) is left
//   unresolved: reported, not changed.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "core/calibration.h"

namespace mocap {

// Width and height of an image in pixels.
struct ImageSize {
  int width_px = 0;
  int height_px = 0;
  bool operator==(const ImageSize& other) const {
    return width_px == other.width_px && height_px == other.height_px;
  }
};

// What a disagreement between calibrated and actual image size was taken to be.
enum class ImageSizeDecision {
  // The calibrated image resampled to the video's size, each axis by its own factor.
  kResampled,
  // Anything else: the camera is left as it is and must be looked at.
  kUnresolved,
};

// One camera whose calibrated size differs from its video's.
struct ImageSizeMismatch {
  std::string camera;
  ImageSize calibrated;
  ImageSize actual;
  ImageSizeDecision decision = ImageSizeDecision::kUnresolved;
  // One line for the log: the sizes and what was decided, and why.
  std::string explanation;
};

// Options of CheckImageSizes.
struct ImageSizeCheckOptions {
  // Largest difference per direction taken as a resampling to an encoder-friendly size.
  int max_alignment_px = 16;
  // Largest relative difference of the two axes' scale factors for a uniform resampling.
  double max_aspect_change = 0.005;
};

// The cameras (keys: camera names) whose calibrated size differs from the actual size, in
// calibration order. Throws std::invalid_argument for a key that names no camera.
std::vector<ImageSizeMismatch> CheckImageSizes(
    const Calibration& calibration, const std::map<std::string, ImageSize>& actual_by_camera,
    const ImageSizeCheckOptions& options = {});

// The calibration with every kResampled mismatch applied (ResizeCameraImage to the actual size);
// unresolved cameras are left unchanged.
Calibration ApplyImageSizeDecisions(const Calibration& calibration,
                                    const std::vector<ImageSizeMismatch>& mismatches);

// A video file or image folder of a sequence, assigned to a camera.
struct CameraSource {
  // The camera's name in the calibration.
  std::string camera;
  // The source's own name: the video's file stem or the image folder's name.
  std::string source;
  // videos/<source>.<ext> or images/<source>.
  std::filesystem::path path;
};

// How a calibration's cameras map onto a sequence's videos / image folders.
struct CameraSourceMatch {
  // The matched pairs, in calibration order.
  std::vector<CameraSource> matched;
  // Calibration cameras without a video or image folder.
  std::vector<std::string> cameras_without_source;
  // Videos / image folders without a camera.
  std::vector<std::string> sources_without_camera;
  // One line per pairing that was not by equal names (also logged as warnings).
  std::vector<std::string> warnings;
};

// Matches the calibration's cameras to <sequence>/videos/<name>.<mp4|avi|mkv|mov> and
// <sequence>/images/<name>/ (a video wins over an image folder of the same name); see the file
// comment for the rules. A sequence without either folder gives no sources.
CameraSourceMatch MatchCamerasToVideos(const Calibration& calibration,
                                       const std::filesystem::path& sequence);

// A sequence folder's cameras, ready to read: its calibration.toml restricted to the cameras
// that have a video or image folder, with image sizes made to agree with the frames.
struct SequenceCameras {
  Calibration calibration;             // matched cameras, in calibration order, sizes resolved
  std::vector<CameraSource> sources;   // one per camera of `calibration`, same order
  std::vector<std::string> warnings;   // every camera or source left out, every size adjusted
};

// Reads <sequence>/calibration.toml, matches its cameras to the sequence's videos / image
// folders (MatchCamerasToVideos) and resolves image sizes (CheckImageSizes,
// ApplyImageSizeDecisions). Cameras without frames and frames without a camera are left out
// with a warning, as is a camera whose size disagreement is unresolved. Throws InputError naming
// the file when the calibration is missing or malformed, or no camera is left.
SequenceCameras OpenSequenceCameras(const std::filesystem::path& sequence);

// The frame size of a video (from its header) or of the first image of an image folder.
// Throws InputError naming the path when it cannot be read.
ImageSize SourceImageSize(const std::filesystem::path& video_or_image_folder);

}  // namespace mocap
