#include "capture/contact_sheet.h"

#include <algorithm>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "capture/image_util.h"
#include "capture/sequence.h"
#include "core/error.h"

namespace mocap {

namespace fs = std::filesystem;

std::vector<cv::Mat> ReadColourFrames(const fs::path& sequence, const std::string& camera, const std::vector<int>& frames) {
  std::vector<cv::Mat> images;
  for (const char* extension : {".avi", ".mp4", ".mkv", ".mov"}) {
    const fs::path video = sequence / "videos" / (camera + extension);
    if (!fs::exists(video)) continue;
    cv::VideoCapture capture(video.string(), cv::CAP_FFMPEG);
    if (!capture.isOpened()) throw InputError(video.string() + ": cannot open the video");
    int position = 0;
    cv::Mat image;
    for (int frame : frames) {
      while (position <= frame) {
        if (!capture.read(image)) {
          throw InputError(video.string() + ": cannot decode frame " + std::to_string(position));
        }
        ++position;
      }
      images.push_back(image.clone());
    }
    return images;
  }
  for (int frame : frames) {
    fs::path path = sequence / "images" / camera / FrameFileName(frame, "png");
    if (!fs::exists(path)) path.replace_extension(".jpg");
    const cv::Mat image = cv::imread(path.string(), cv::IMREAD_COLOR);
    if (image.empty()) throw InputError(path.string() + ": missing or unreadable (and no video for " + camera + ")");
    images.push_back(image);
  }
  return images;
}

cv::Mat SequenceContactSheet(const fs::path& sequence, const std::vector<std::string>& cameras,
                             const std::vector<int>& frames, int tile_height_px) {
  std::vector<cv::Mat> tiles;
  std::vector<std::string> labels;
  cv::Size tile_size;
  for (const std::string& camera : cameras) {
    const std::vector<cv::Mat> images = ReadColourFrames(sequence, camera, frames);
    for (size_t i = 0; i < frames.size(); ++i) {
      cv::Mat tile = images[i].clone();
      const cv::Mat mask = cv::imread(MaskPath(sequence, camera, frames[i]).string(), cv::IMREAD_GRAYSCALE);
      if (!mask.empty() && mask.size() == tile.size()) {
        std::vector<std::vector<cv::Point>> contours;
        cv::findContours(mask > 127, contours, cv::RETR_LIST, cv::CHAIN_APPROX_SIMPLE);
        cv::drawContours(tile, contours, -1, cv::Scalar(40, 230, 40), std::max(1, tile.rows / 400), cv::LINE_AA);
      }
      const double scale = static_cast<double>(tile_height_px) / tile.rows;
      cv::resize(tile, tile, cv::Size(), scale, scale, cv::INTER_AREA);
      if (tile_size.area() == 0) tile_size = tile.size();
      if (tile.size() != tile_size) cv::resize(tile, tile, tile_size, 0, 0, cv::INTER_AREA);
      tiles.push_back(tile);
      labels.push_back(camera + " #" + std::to_string(frames[i]));
    }
  }
  return TileImages(tiles, static_cast<int>(frames.size()), labels);
}

}  // namespace mocap
