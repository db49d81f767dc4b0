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

struct ColourFrameReader::Video {
  cv::VideoCapture capture;
  int position = 0;  // the next frame read() gives
  cv::Mat image;
};

ColourFrameReader::ColourFrameReader(const fs::path& sequence, const std::string& camera)
    : sequence_(sequence), camera_(camera) {
  for (const char* extension : {".avi", ".mp4", ".mkv", ".mov"}) {
    const fs::path video = sequence / "videos" / (camera + extension);
    if (!fs::exists(video)) continue;
    video_ = video;
    video_state_ = std::make_unique<Video>();
    video_state_->capture.open(video.string(), cv::CAP_FFMPEG);
    if (!video_state_->capture.isOpened()) throw InputError(video.string() + ": cannot open the video");
    return;
  }
}

ColourFrameReader::~ColourFrameReader() = default;

cv::Mat ColourFrameReader::Read(int frame) {
  if (video_state_) {
    if (frame < video_state_->position - 1) {
      throw std::invalid_argument("ColourFrameReader: frame " + std::to_string(frame) + " after frame " +
                                  std::to_string(video_state_->position - 1));
    }
    while (video_state_->position <= frame) {
      if (!video_state_->capture.read(video_state_->image)) {
        throw InputError(video_.string() + ": cannot decode frame " + std::to_string(video_state_->position));
      }
      ++video_state_->position;
    }
    return video_state_->image.clone();
  }
  fs::path path = sequence_ / "images" / camera_ / FrameFileName(frame, "png");
  if (!fs::exists(path)) path.replace_extension(".jpg");
  const cv::Mat image = cv::imread(path.string(), cv::IMREAD_COLOR);
  if (image.empty()) throw InputError(path.string() + ": missing or unreadable (and no video for " + camera_ + ")");
  return image;
}

std::vector<cv::Mat> ReadColourFrames(const fs::path& sequence, const std::string& camera, const std::vector<int>& frames) {
  ColourFrameReader reader(sequence, camera);
  std::vector<cv::Mat> images;
  for (int frame : frames) images.push_back(reader.Read(frame));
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
