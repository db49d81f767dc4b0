#include "capture/board_detection.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "core/config.h"
#include "core/error.h"
#include "core/log.h"

namespace mocap {

namespace {

// OpenCV's predefined dictionary of this name, or -1.
int CharucoDictionaryId(const std::string& name) {
  static const std::pair<const char*, int> kDictionaries[] = {
      {"DICT_4X4_50", cv::aruco::DICT_4X4_50},     {"DICT_4X4_100", cv::aruco::DICT_4X4_100},
      {"DICT_4X4_250", cv::aruco::DICT_4X4_250},   {"DICT_4X4_1000", cv::aruco::DICT_4X4_1000},
      {"DICT_5X5_50", cv::aruco::DICT_5X5_50},     {"DICT_5X5_100", cv::aruco::DICT_5X5_100},
      {"DICT_5X5_250", cv::aruco::DICT_5X5_250},   {"DICT_5X5_1000", cv::aruco::DICT_5X5_1000},
      {"DICT_6X6_50", cv::aruco::DICT_6X6_50},     {"DICT_6X6_100", cv::aruco::DICT_6X6_100},
      {"DICT_6X6_250", cv::aruco::DICT_6X6_250},   {"DICT_6X6_1000", cv::aruco::DICT_6X6_1000},
      {"DICT_7X7_50", cv::aruco::DICT_7X7_50},     {"DICT_7X7_100", cv::aruco::DICT_7X7_100},
      {"DICT_7X7_250", cv::aruco::DICT_7X7_250},   {"DICT_7X7_1000", cv::aruco::DICT_7X7_1000},
      {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL}};
  for (const auto& [dictionary_name, id] : kDictionaries) {
    if (name == dictionary_name) return id;
  }
  return -1;
}

}  // namespace

cv::Ptr<cv::aruco::CharucoBoard> MakeCharucoBoard(const BoardSpec& board) {
  if (board.type != BoardType::kCharuco || CharucoDictionaryId(board.dictionary) < 0) {
    throw std::invalid_argument("MakeCharucoBoard: not a valid ChArUco board");
  }
  return cv::aruco::CharucoBoard::create(board.inner_corners_x + 1, board.inner_corners_y + 1,
                                         static_cast<float>(board.square_size_m), static_cast<float>(board.marker_size_m),
                                         cv::aruco::getPredefinedDictionary(CharucoDictionaryId(board.dictionary)));
}

std::vector<Eigen::Vector3d> BoardSpec::CornersInBoard() const {
  std::vector<Eigen::Vector3d> corners;
  corners.reserve(NumCorners());
  for (int row = 0; row < inner_corners_y; ++row) {
    for (int column = 0; column < inner_corners_x; ++column) {
      corners.emplace_back(column * square_size_m, row * square_size_m, 0.0);
    }
  }
  return corners;
}

std::vector<Eigen::Vector3d> BoardSpec::CornersInBoard(const BoardDetection& detection) const {
  std::vector<Eigen::Vector3d> all = CornersInBoard();
  if (detection.corner_ids.empty()) return all;
  std::vector<Eigen::Vector3d> corners;
  corners.reserve(detection.corner_ids.size());
  for (int id : detection.corner_ids) corners.push_back(all.at(id));
  return corners;
}

bool BoardSpec::IsOriented() const {
  return type == BoardType::kCharuco || (inner_corners_x + inner_corners_y) % 2 == 1;
}

std::string BoardSpec::ToString() const {
  char text[128];
  if (type == BoardType::kCharuco) {
    std::snprintf(text, sizeof(text), "charuco:%dx%d:%g:%g:%s", inner_corners_y + 1, inner_corners_x + 1, square_size_m,
                  marker_size_m, dictionary.c_str());
  } else {
    std::snprintf(text, sizeof(text), "checkerboard:%dx%d:%g", inner_corners_y, inner_corners_x, square_size_m);
  }
  return text;
}

bool BoardSpec::Check() const {
  bool ok = true;
  if (inner_corners_x < 2 || inner_corners_y < 2) {
    spdlog::error("board: at least 2 x 2 inner corners are needed, got {} x {}", inner_corners_y, inner_corners_x);
    ok = false;
  }
  if (!(std::isfinite(square_size_m) && square_size_m > 0.0)) {
    spdlog::error("board: the square size must be positive, got {} m", square_size_m);
    ok = false;
  }
  if (type == BoardType::kCharuco) {
    if (!(marker_size_m > 0.0 && marker_size_m < square_size_m)) {
      spdlog::error("board: the ChArUco marker size must be positive and below the square size, got {} m",
                    marker_size_m);
      ok = false;
    }
    if (CharucoDictionaryId(dictionary) < 0) {
      spdlog::error("board: unknown ArUco dictionary \"{}\" (expected e.g. DICT_4X4_50, DICT_5X5_100, DICT_6X6_250)",
                    dictionary);
      ok = false;
    }
  }
  return ok;
}

bool BoardDetectionOptions::Check() const {
  bool ok = true;
  if (search_size_px != 0 && search_size_px < 200) {
    spdlog::error("board detection: search_size_px must be 0 or at least 200, got {}", search_size_px);
    ok = false;
  }
  if (min_charuco_corners < 4) {
    spdlog::error("board detection: min_charuco_corners must be at least 4, got {}", min_charuco_corners);
    ok = false;
  }
  if (refine_half_window_px < 1) {
    spdlog::error("board detection: refine_half_window_px must be at least 1, got {}", refine_half_window_px);
    ok = false;
  }
  return ok;
}

namespace {

BoardSpec BoardFromJsonFile(const std::filesystem::path& path) {
  const nlohmann::json json = ReadJsonFile(path);
  JsonObjectReader reader(json, path.string());
  std::string type;
  reader.ReadRequired("type", &type);
  if (type != "checkerboard" && type != "charuco") {
    throw InputError(path.string() + ": type: unknown board \"" + type + "\", expected checkerboard or charuco");
  }
  const bool charuco = type == "charuco";
  const std::string counts_key = charuco ? "squares" : "inner_corners";
  std::vector<double> counts;
  reader.ReadRequired(counts_key, &counts);
  if (counts.size() != 2 || counts[0] != std::floor(counts[0]) || counts[1] != std::floor(counts[1])) {
    throw InputError(path.string() + ": " + counts_key + ": expected [rows, columns], two whole numbers");
  }
  BoardSpec board;
  board.type = charuco ? BoardType::kCharuco : BoardType::kCheckerboard;
  board.inner_corners_y = static_cast<int>(counts[0]) - (charuco ? 1 : 0);
  board.inner_corners_x = static_cast<int>(counts[1]) - (charuco ? 1 : 0);
  reader.ReadRequired("square_size_m", &board.square_size_m);
  if (charuco) {
    reader.ReadRequired("marker_size_m", &board.marker_size_m);
    reader.Read("dictionary", &board.dictionary);
  }
  reader.Finish();
  if (!board.Check()) throw InputError(path.string() + ": invalid board (see above)");
  return board;
}

// Renumbers detected corners so that the numbering is a rotation of the board's (never a
// mirror), with corner 0 at the dark outer square when the board has an orientation.
void OrientCorners(const cv::Mat& gray, const BoardSpec& board, std::vector<cv::Point2f>* corners) {
  const int columns = board.inner_corners_x;
  const int rows = board.inner_corners_y;
  auto at = [&](int row, int column) -> cv::Point2f& { return (*corners)[row * columns + column]; };
  // The printed face is seen from the front: x (along a row) then y (down a column) turn
  // clockwise in the image (whose y points down). A mirrored numbering is fixed by reversing rows.
  const cv::Point2f x_direction = at(0, columns - 1) - at(0, 0);
  const cv::Point2f y_direction = at(rows - 1, 0) - at(0, 0);
  if (x_direction.x * y_direction.y - x_direction.y * y_direction.x < 0) {
    for (int row = 0; row < rows; ++row) std::reverse(corners->begin() + row * columns, corners->begin() + (row + 1) * columns);
  }
  if (!board.IsOriented()) return;
  // The outer square diagonal to corner 0 must be darker than its neighbour along x.
  std::vector<cv::Point2f> grid;
  for (int row = 0; row < rows; ++row) {
    for (int column = 0; column < columns; ++column) grid.emplace_back(static_cast<float>(column), static_cast<float>(row));
  }
  const cv::Mat image_from_grid = cv::findHomography(grid, *corners);
  if (image_from_grid.empty()) return;
  auto mean_at = [&](float column, float row) {
    std::vector<cv::Point2f> patch_in_grid, patch_in_image;
    for (float du = -0.25f; du <= 0.25f; du += 0.125f) {
      for (float dv = -0.25f; dv <= 0.25f; dv += 0.125f) patch_in_grid.emplace_back(column + du, row + dv);
    }
    cv::perspectiveTransform(patch_in_grid, patch_in_image, image_from_grid);
    double sum = 0.0;
    int count = 0;
    for (const cv::Point2f& point : patch_in_image) {
      const int u = static_cast<int>(std::lround(point.x));
      const int v = static_cast<int>(std::lround(point.y));
      if (u < 0 || v < 0 || u >= gray.cols || v >= gray.rows) continue;
      sum += gray.at<uchar>(v, u);
      ++count;
    }
    return count > 0 ? sum / count : -1.0;
  };
  const double diagonal = mean_at(-0.5f, -0.5f);
  const double neighbour = mean_at(0.5f, -0.5f);
  if (diagonal >= 0.0 && neighbour >= 0.0 && diagonal > neighbour) std::reverse(corners->begin(), corners->end());
}

// ChArUco: markers first, then the chessboard corners between them (refined to sub-pixel
// inside interpolateCornersCharuco); the ids fix the numbering.
std::optional<BoardDetection> DetectCharuco(const cv::Mat& gray, const BoardSpec& board,
                                            const BoardDetectionOptions& options) {
  const cv::Ptr<cv::aruco::CharucoBoard> charuco = MakeCharucoBoard(board);
  std::vector<int> marker_ids;
  std::vector<std::vector<cv::Point2f>> marker_corners;
  std::vector<cv::Point2f> corners;
  std::vector<int> corner_ids;
  try {
    cv::aruco::detectMarkers(gray, charuco->dictionary, marker_corners, marker_ids);
    if (marker_ids.empty()) return std::nullopt;
    cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, gray, charuco, corners, corner_ids);
  } catch (const cv::Exception& error) {
    spdlog::debug("board detection: OpenCV aruco failed: {}", error.what());
    return std::nullopt;
  }
  if (static_cast<int>(corner_ids.size()) < options.min_charuco_corners) return std::nullopt;
  // Corners on one line of the board fix no pose (PnP and calibrateCamera fail on them).
  std::set<int> rows, columns;
  for (int id : corner_ids) {
    rows.insert(id / board.inner_corners_x);
    columns.insert(id % board.inner_corners_x);
  }
  if (rows.size() < 2 || columns.size() < 2) return std::nullopt;
  // OpenCV 4.6 returns the refined corners half a pixel off (its cornerSubPix call shifts them;
  // opencv/opencv#28380): refine again in absolute coordinates, with a window that stays off the
  // markers' edges (the white rim between a marker and its square's corner).
  double marker_side_px = 1e9;
  for (const std::vector<cv::Point2f>& marker : marker_corners) {
    for (int i = 0; i < 4; ++i) marker_side_px = std::min(marker_side_px, cv::norm(marker[i] - marker[(i + 1) % 4]));
  }
  const double rim_px = 0.5 * marker_side_px * (board.square_size_m - board.marker_size_m) / board.marker_size_m;
  const int half_window = std::clamp(static_cast<int>(0.8 * rim_px), 2, options.refine_half_window_px);
  cv::cornerSubPix(gray, corners, cv::Size(half_window, half_window), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 0.001));
  BoardDetection detection;
  for (size_t k = 0; k < corners.size(); ++k) {
    detection.corners_px.emplace_back(corners[k].x, corners[k].y);
    detection.corner_ids.push_back(corner_ids[k]);
  }
  return detection;
}

}  // namespace

BoardSpec ParseBoardSpec(const std::string& text_or_file) {
  const std::string charuco_prefix = "charuco:";
  if (text_or_file.rfind(charuco_prefix, 0) == 0) {
    int rows = 0;
    int columns = 0;
    double square_m = 0.0;
    double marker_m = 0.0;
    char dictionary[64] = "DICT_4X4_50";
    const int fields = std::sscanf(text_or_file.c_str() + charuco_prefix.size(), "%dx%d:%lf:%lf:%63s", &rows, &columns,
                                   &square_m, &marker_m, dictionary);
    if (fields != 4 && fields != 5) {
      throw InputError("board \"" + text_or_file +
                       "\": expected charuco:<rows>x<columns>:<square_m>:<marker_m>[:<dictionary>] (squares, e.g. "
                       "charuco:5x7:0.04:0.03:DICT_4X4_50)");
    }
    BoardSpec board;
    board.type = BoardType::kCharuco;
    board.inner_corners_y = rows - 1;
    board.inner_corners_x = columns - 1;
    board.square_size_m = square_m;
    board.marker_size_m = marker_m;
    board.dictionary = dictionary;
    if (!board.Check()) throw InputError("board \"" + text_or_file + "\": invalid (see above)");
    return board;
  }
  const std::string prefix = "checkerboard:";
  if (text_or_file.rfind(prefix, 0) != 0) {
    if (std::filesystem::is_regular_file(text_or_file)) return BoardFromJsonFile(text_or_file);
    throw InputError("board \"" + text_or_file +
                     "\": expected checkerboard:<rows>x<columns>:<square_m> (e.g. checkerboard:4x7:0.060), "
                     "charuco:<rows>x<columns>:<square_m>:<marker_m>[:<dictionary>] or a board JSON file");
  }
  int rows = 0;
  int columns = 0;
  double square_m = 0.0;
  char tail = 0;
  if (std::sscanf(text_or_file.c_str() + prefix.size(), "%dx%d:%lf%c", &rows, &columns, &square_m, &tail) != 3) {
    throw InputError("board \"" + text_or_file +
                     "\": expected checkerboard:<rows>x<columns>:<square_m>, e.g. checkerboard:4x7:0.060");
  }
  BoardSpec board;
  board.inner_corners_y = rows;
  board.inner_corners_x = columns;
  board.square_size_m = square_m;
  if (!board.Check()) throw InputError("board \"" + text_or_file + "\": invalid (see above)");
  return board;
}

std::optional<BoardDetection> DetectBoard(const cv::Mat& image, const BoardSpec& board,
                                          const BoardDetectionOptions& options) {
  if (image.empty() || image.depth() != CV_8U) throw std::invalid_argument("DetectBoard: expected an 8-bit image");
  cv::Mat gray;
  if (image.channels() == 1) {
    gray = image;
  } else {
    cv::cvtColor(image, gray, image.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  }
  if (board.type == BoardType::kCharuco) return DetectCharuco(gray, board, options);
  const cv::Size pattern(board.inner_corners_x, board.inner_corners_y);

  // Search at a reduced size (fast, and the detector's thresholds suit it), then scale back.
  const int longest = std::max(gray.cols, gray.rows);
  const double scale = options.search_size_px > 0 && longest > options.search_size_px
                           ? static_cast<double>(options.search_size_px) / longest
                           : 1.0;
  cv::Mat search = gray;
  if (scale < 1.0) cv::resize(gray, search, cv::Size(), scale, scale, cv::INTER_AREA);
  std::vector<cv::Point2f> corners;
  bool found = false;
  try {
    found = cv::findChessboardCorners(
        search, pattern, corners, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK);
    if (!found) found = cv::findChessboardCornersSB(search, pattern, corners, cv::CALIB_CB_NORMALIZE_IMAGE);
  } catch (const cv::Exception& error) {
    spdlog::debug("board detection: OpenCV failed: {}", error.what());
    return std::nullopt;
  }
  if (!found || static_cast<int>(corners.size()) != board.NumCorners()) return std::nullopt;
  for (cv::Point2f& corner : corners) {
    // Pixel centres sit at integer coordinates at both sizes.
    corner.x = static_cast<float>((corner.x + 0.5) / scale - 0.5);
    corner.y = static_cast<float>((corner.y + 0.5) / scale - 0.5);
  }

  // Sub-pixel refinement at full resolution, with a window inside one square.
  double spacing_px = 1e9;
  for (int row = 0; row < board.inner_corners_y; ++row) {
    for (int column = 0; column < board.inner_corners_x; ++column) {
      const cv::Point2f& corner = corners[row * board.inner_corners_x + column];
      if (column + 1 < board.inner_corners_x) spacing_px = std::min(spacing_px, cv::norm(corners[row * board.inner_corners_x + column + 1] - corner));
      if (row + 1 < board.inner_corners_y) spacing_px = std::min(spacing_px, cv::norm(corners[(row + 1) * board.inner_corners_x + column] - corner));
    }
  }
  const int half_window = std::max(1, std::min(options.refine_half_window_px, static_cast<int>(0.4 * spacing_px)));
  cv::cornerSubPix(gray, corners, cv::Size(half_window, half_window), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 0.001));
  OrientCorners(gray, board, &corners);

  BoardDetection detection;
  detection.corners_px.reserve(corners.size());
  for (const cv::Point2f& corner : corners) detection.corners_px.emplace_back(corner.x, corner.y);
  return detection;
}

}  // namespace mocap
