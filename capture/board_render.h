// Synthetic views of a calibration board: the checkerboard (with a one-square white margin)
// drawn into a camera's image at a known pose, for tests and trials of the calibration.
#pragma once

#include <opencv2/core.hpp>

#include "capture/board_detection.h"
#include "core/camera.h"

namespace mocap {

// A CV_8UC1 image of intrinsics' size showing `board` at cam_from_board on a grey background,
// anti-aliased by `supersampling` x `supersampling` samples per pixel. The outer square diagonal
// to corner 0 is dark (the orientation capture/board_detection.h expects); ChArUco boards are
// drawn by OpenCV. Lens distortion is honoured (slower: one undistortion per sample).
cv::Mat RenderBoardView(const CameraIntrinsics& intrinsics, const BoardSpec& board, const RigidTransformd& cam_from_board,
                        int supersampling = 2);

}  // namespace mocap
