// Calibration boards and finding them in images: the board's geometry (a checkerboard of inner
// corners and square size), its text form ("checkerboard:4x7:0.060" or a board JSON file), and
// corner detection with sub-pixel refinement.
//
// Board frame: origin at corner 0, x along a row of corners (inner_corners_x of them), y along a
// column, z = x cross y, which points into the board, away from its printed face. Corners are
// numbered row by row. A checkerboard with an odd by even number of squares (4 x 7 inner corners
// is 5 x 8 squares) is not symmetric under a half turn, so corner 0 is made the one whose outer
// square is dark: every camera then numbers the same physical corner the same way, which the
// extrinsic calibration needs. Boards with both counts odd or both even are ambiguous; the
// detector then keeps OpenCV's order and multi-camera use is refused (BoardSpec::IsOriented).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace mocap {

// The geometry of a planar checkerboard.
struct BoardSpec {
  // Inner corners along a row (x) and along a column (y) of the board frame.
  int inner_corners_x = 7;
  int inner_corners_y = 4;
  // Side of one square in metres.
  double square_size_m = 0.060;

  int NumCorners() const { return inner_corners_x * inner_corners_y; }
  // Positions (metres, z = 0) of the corners in the board frame, row by row.
  std::vector<Eigen::Vector3d> CornersInBoard() const;
  // True when the corner numbering can be made the same in every view (odd x even squares).
  bool IsOriented() const;
  // "checkerboard:4x7:0.06" form (rows x columns of inner corners, square in metres).
  std::string ToString() const;
  // Logs each violated constraint (at least 2 x 2 corners, positive finite square) and returns
  // false if there was any.
  bool Check() const;
};

// Parses "checkerboard:<rows>x<columns>:<square_m>" (rows = inner corners along y, columns along
// x), or reads a board JSON file {"type": "checkerboard", "inner_corners": [rows, columns],
// "square_size_m": 0.06}. Throws InputError naming the text or file and what was expected.
BoardSpec ParseBoardSpec(const std::string& text_or_file);

// The corners of one board seen in one image.
struct BoardDetection {
  // Pixel positions (OpenCV convention), in corner order of BoardSpec::CornersInBoard.
  std::vector<Eigen::Vector2d> corners_px;
};

// Options of the detector.
struct BoardDetectionOptions {
  // Images wider or taller than this are searched at a reduced size first (pixels; 0 never);
  // corners are then refined at full resolution.
  int search_size_px = 1000;
  // Half side of the sub-pixel refinement window in pixels, at most; the window also stays
  // below 40 % of the smallest corner spacing.
  int refine_half_window_px = 11;
  bool Check() const;
};

// Finds the board's corners in an 8-bit grey or BGR image; std::nullopt when the board is not
// (completely) visible.
std::optional<BoardDetection> DetectBoard(const cv::Mat& image, const BoardSpec& board,
                                          const BoardDetectionOptions& options = {});

}  // namespace mocap
