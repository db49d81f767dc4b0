// Calibration boards and finding them in images: the board's geometry (a checkerboard of inner
// corners and square size, or a ChArUco board), its text form ("checkerboard:4x7:0.060",
// "charuco:5x7:0.04:0.03:DICT_4X4_50" or a board JSON file), and corner detection with sub-pixel
// refinement. ChArUco boards (OpenCV's aruco module) may be seen in part: their detections name
// the corners they hold (BoardDetection::corner_ids).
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
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/core.hpp>

namespace mocap {

enum class BoardType { kCheckerboard, kCharuco };

struct BoardDetection;

// The geometry of a planar checkerboard or ChArUco board.
struct BoardSpec {
  BoardType type = BoardType::kCheckerboard;
  // Inner corners along a row (x) and along a column (y) of the board frame.
  int inner_corners_x = 7;
  int inner_corners_y = 4;
  // Side of one square in metres.
  double square_size_m = 0.060;
  // ChArUco only: side of a marker in metres, and OpenCV's name of the marker dictionary.
  double marker_size_m = 0.0;
  std::string dictionary = "DICT_4X4_50";

  int NumCorners() const { return inner_corners_x * inner_corners_y; }
  // Positions (metres, z = 0) of the corners in the board frame, row by row.
  std::vector<Eigen::Vector3d> CornersInBoard() const;
  // Board-frame positions of the corners a detection holds, in its order.
  std::vector<Eigen::Vector3d> CornersInBoard(const BoardDetection& detection) const;
  // True when the corner numbering is the same in every view (ChArUco; odd x even squares).
  bool IsOriented() const;
  // The text form (see ParseBoardSpec).
  std::string ToString() const;
  // Logs each violated constraint (at least 2 x 2 corners, positive finite square) and returns
  // false if there was any.
  bool Check() const;
};

// Parses "checkerboard:<rows>x<columns>:<square_m>" (rows = inner corners along y, columns along
// x), "charuco:<rows>x<columns>:<square_m>:<marker_m>[:<dictionary>]" (rows and columns of
// squares, dictionary as OpenCV names it, default DICT_4X4_50), or reads a board JSON file
// {"type": "checkerboard", "inner_corners": [rows, columns], "square_size_m": 0.06} or {"type":
// "charuco", "squares": [rows, columns], "square_size_m": 0.04, "marker_size_m": 0.03,
// "dictionary": "DICT_4X4_50"}. Throws InputError naming the text or file and what was expected.
BoardSpec ParseBoardSpec(const std::string& text_or_file);

// The corners of one board seen in one image.
struct BoardDetection {
  // Pixel positions (OpenCV convention) of the corners found.
  std::vector<Eigen::Vector2d> corners_px;
  // Their indices into BoardSpec::CornersInBoard(); empty means all corners, in that order
  // (checkerboards are found whole).
  std::vector<int> corner_ids;
};

// Options of the detector.
struct BoardDetectionOptions {
  // Images wider or taller than this are searched at a reduced size first (pixels; 0 never);
  // corners are then refined at full resolution.
  int search_size_px = 1000;
  // Half side of the sub-pixel refinement window in pixels, at most; the window also stays
  // below 40 % of the smallest corner spacing.
  int refine_half_window_px = 11;
  // ChArUco: fewest corners a view must show to count as a detection.
  int min_charuco_corners = 6;
  bool Check() const;
};

// Finds the board's corners in an 8-bit grey or BGR image; std::nullopt when a checkerboard is
// not completely visible, or a ChArUco board shows fewer than min_charuco_corners corners.
std::optional<BoardDetection> DetectBoard(const cv::Mat& image, const BoardSpec& board,
                                          const BoardDetectionOptions& options = {});

// OpenCV's ChArUco board of a kCharuco spec (for detection and drawing). Throws
// std::invalid_argument for another board type or an unknown dictionary.
cv::Ptr<cv::aruco::CharucoBoard> MakeCharucoBoard(const BoardSpec& board);

}  // namespace mocap
