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
// for all cameras while cam01/cam02 decode as 1080x1920):
//   H.264 codes whole 16x16 macroblocks, so a 1080-wide picture is coded 1088 wide and the SPS
//   carries a cropping window. cam01.mp4's SPS says coded 1088x1920, crop_left 0, crop_right 8
//   (read with libavcodec, apply_cropping = 0): the decoded 1080 columns are columns 0..1079 of
//   the 1088-wide image the camera was calibrated in. cam02 is VP9 at 1080 (re-encoded, no crop
//   record); its calibration says the same 1088 sensor image, and the same right-side cut is
//   assumed. Projecting the world floor grid with the calibration onto the first frames lands
//   it on the treadmill platform in all four views (no visible shift).
//   Hence: a video that is smaller or larger than the calibration by less than one macroblock
//   (16 px) in each direction is the calibrated image cut (or padded) at the right and bottom:
//   pixel (u, v) of the video is pixel (u, v) of the calibrated image, the intrinsics stay as
//   they are (crop offset 0), and only the size becomes the video's. Any other disagreement
//   (a scaled or rotated video, a different camera) is left unresolved: reported, not changed.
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
  // Cut or padded at the right and bottom (less than a macroblock): same pixels, new size.
  kCroppedOrPadded,
  // Anything else: the camera is left as it is and must be looked at.
  kUnresolved,
};

// One camera whose calibrated size differs from its video's.
struct ImageSizeMismatch {
  std::string camera;
  ImageSize calibrated;
  ImageSize actual;
  ImageSizeDecision decision = ImageSizeDecision::kUnresolved;
  // Position of the video's pixel (0, 0) in the calibrated image (pixels); always (0, 0) for
  // kCroppedOrPadded (cut at the right / bottom).
  int crop_left_px = 0;
  int crop_top_px = 0;
  // One line for the log: the sizes and what was decided, and why.
  std::string explanation;
};

// Options of CheckImageSizes.
struct ImageSizeCheckOptions {
  // Largest difference per direction taken as an encoder's alignment (H.264 macroblock: 16).
  int max_alignment_px = 16;
};

// The cameras (keys: camera names) whose calibrated size differs from the actual size, in
// calibration order. Throws std::invalid_argument for a key that names no camera.
std::vector<ImageSizeMismatch> CheckImageSizes(
    const Calibration& calibration, const std::map<std::string, ImageSize>& actual_by_camera,
    const ImageSizeCheckOptions& options = {});

// The calibration with every kCroppedOrPadded mismatch applied (size := actual, principal point
// moved by the crop offset); unresolved cameras are left unchanged.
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

// The frame size of a video (from its header) or of the first image of an image folder.
// Throws InputError naming the path when it cannot be read.
ImageSize SourceImageSize(const std::filesystem::path& video_or_image_folder);

}  // namespace mocap
