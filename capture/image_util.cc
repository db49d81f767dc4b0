#include "capture/image_util.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/file_util.h"

namespace mocap {

void WritePng(const cv::Mat& image, const std::filesystem::path& path) {
  std::vector<uchar> bytes;
  try {
    if (!cv::imencode(".png", image, bytes)) throw InputError(path.string() + ": PNG encoding failed");
  } catch (const cv::Exception& error) {
    throw InputError(path.string() + ": PNG encoding failed (" + error.what() + ")");
  }
  WriteFileAtomically(path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

cv::Mat TileImages(const std::vector<cv::Mat>& tiles, int columns, const std::vector<std::string>& labels) {
  if (tiles.empty() || columns < 1) throw std::invalid_argument("TileImages: no tiles or no columns");
  const cv::Size size = tiles.front().size();
  const int rows = (static_cast<int>(tiles.size()) + columns - 1) / columns;
  cv::Mat sheet(rows * size.height, columns * size.width, CV_8UC3, cv::Scalar(40, 40, 40));
  for (size_t i = 0; i < tiles.size(); ++i) {
    if (tiles[i].type() != CV_8UC3) throw std::invalid_argument("TileImages: tiles must be CV_8UC3");
    const cv::Rect cell(static_cast<int>(i % columns) * size.width, static_cast<int>(i / columns) * size.height,
                        size.width, size.height);
    if (tiles[i].size() == size) {
      tiles[i].copyTo(sheet(cell));
    } else {
      cv::resize(tiles[i], sheet(cell), size, 0, 0, cv::INTER_AREA);
    }
    if (i < labels.size() && !labels[i].empty()) {
      cv::putText(sheet, labels[i], cell.tl() + cv::Point(6, 18), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                  cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    }
  }
  return sheet;
}

}  // namespace mocap
