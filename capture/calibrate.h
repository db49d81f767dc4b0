// Camera calibration from board images: reading a camera's frames (an image folder or a video)
// and finding the board in each, choosing frames that cover the image, intrinsics by OpenCV's
// calibrateCamera (its distortion model, as core/camera.h projects it), and a board's pose in
// one view (solvePnP), the start of the extrinsic calibration (capture/bundle_adjustment.h).
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "capture/board_detection.h"
#include "core/camera.h"
#include "core/rigid_transform.h"

namespace mocap {

// The board found (or not) in each frame of one camera.
struct CameraBoardViews {
  // Camera name: the image folder's or video's name (without extension).
  std::string camera;
  // Image size in pixels, the same for every frame.
  int width_px = 0;
  int height_px = 0;
  // Per frame: its name (image file name, or "frame 000120" of a video) and the detection.
  std::vector<std::string> frame_names;
  std::vector<std::optional<BoardDetection>> detections;

  int NumDetected() const;
  // Names of the frames where the board was not found.
  std::vector<std::string> MissedFrames() const;
};

// Options of reading frames.
struct FrameReadOptions {
  // Of a video, every video_step-th frame is searched (1: all).
  int video_step = 10;
  bool Check() const;
};

// Reads every image of a folder (sorted by name; .png .jpg .jpeg .bmp .tif .tiff) or every
// video_step-th frame of a video file and detects the board in each. Throws InputError naming the
// file for an unreadable input, an empty folder and mixed image sizes.
CameraBoardViews DetectBoardInFrames(const std::filesystem::path& folder_or_video, const std::string& camera,
                                     const BoardSpec& board, const FrameReadOptions& read_options = {},
                                     const BoardDetectionOptions& detection_options = {});

// Options of the intrinsic calibration.
struct IntrinsicsOptions {
  // At most this many views are used, chosen to cover the image (all when there are fewer).
  int max_views = 30;
  // At least this many views with the board are needed.
  int min_views = 3;
  // Estimate k3 too (five coefficients); false keeps k3 = 0, which few views cannot pin down.
  bool estimate_k3 = false;
  // A view whose RMS reprojection error exceeds this (pixels) is named in the result's warnings.
  double max_view_rms_px = 1.0;
  bool Check() const;
};

// An intrinsic calibration and how well it fits.
struct IntrinsicsResult {
  // The camera's name (CameraBoardViews::camera).
  std::string camera;
  CameraIntrinsics intrinsics;
  // RMS reprojection error over all corners of the used views, pixels.
  double rms_px = 0.0;
  // Standard deviations (pixels) of fx, fy, cx, cy as OpenCV estimates them from the fit.
  std::array<double, 4> stddev_px = {0.0, 0.0, 0.0, 0.0};
  // Names and RMS errors (pixels) of the views used.
  std::vector<std::string> used_frames;
  std::vector<double> used_frame_rms_px;
  // Share of a 10 x 10 grid over the image holding at least one used corner.
  double coverage = 0.0;
  // Frames where the board was not found.
  std::vector<std::string> missed_frames;
  // Views above IntrinsicsOptions::max_view_rms_px, as "name (1.23 px)".
  std::vector<std::string> warnings;
};

// Indices of at most `max_views` detected frames that greedily cover most of a grid of cells
// over the image (ties broken by order).
std::vector<int> SelectCoveringViews(const CameraBoardViews& views, int max_views);

// Calibrates one camera's intrinsics. Throws InputError naming the camera when it has fewer than
// min_views views with the board.
IntrinsicsResult CalibrateIntrinsics(const BoardSpec& board, const CameraBoardViews& views,
                                     const IntrinsicsOptions& options = {});

// cam_from_board of one view from its corners and known intrinsics (iterative PnP); nullopt when
// PnP fails or the board would lie behind the camera.
std::optional<RigidTransformd> EstimateBoardPose(const CameraIntrinsics& intrinsics, const BoardSpec& board,
                                                 const BoardDetection& detection);

}  // namespace mocap
