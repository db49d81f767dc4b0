#include "capture/contact_sheet.h"

#include <algorithm>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "capture/frame_source.h"
#include "capture/image_util.h"
#include "capture/sequence.h"
#include "core/error.h"

namespace mocap {

namespace fs = std::filesystem;

ColourFrameReader::ColourFrameReader(const fs::path& sequence, const std::string& camera)
    : camera_(camera), source_(std::move(OpenSequenceSources(sequence, {camera}, 30).front())) {
  frame_ = source_->Read();
}

ColourFrameReader::~ColourFrameReader() = default;

cv::Mat ColourFrameReader::Read(int frame) {
  if (frame < frame_.index) {
    throw std::invalid_argument("ColourFrameReader: frame " + std::to_string(frame) + " after frame " +
                                std::to_string(frame_.index));
  }
  while (frame_.status != FrameStatus::kEnd && frame_.index < frame) frame_ = source_->Read();
  if (frame_.status != FrameStatus::kOk || frame_.index != frame) {
    throw InputError(source_->Name() + ": camera " + camera_ + " has no decodable frame " + std::to_string(frame) +
                     (frame_.reason.empty() ? "" : " (" + frame_.reason + ")"));
  }
  return frame_.image.clone();
}

std::vector<cv::Mat> ReadColourFrames(const fs::path& sequence, const std::string& camera, const std::vector<int>& frames) {
  ColourFrameReader reader(sequence, camera);
  std::vector<cv::Mat> images;
  for (int frame : frames) images.push_back(reader.Read(frame));
  return images;
}

cv::Mat SequenceContactSheet(const fs::path& sequence, const std::vector<std::string>& cameras,
                             const std::vector<int>& frames, int tile_height_px, const fs::path& masks_dir) {
  const fs::path masks = masks_dir.empty() ? sequence / "masks" : masks_dir;
  std::vector<cv::Mat> tiles;
  std::vector<std::string> labels;
  cv::Size tile_size;
  for (const std::string& camera : cameras) {
    const std::vector<cv::Mat> images = ReadColourFrames(sequence, camera, frames);
    for (size_t i = 0; i < frames.size(); ++i) {
      cv::Mat tile = images[i].clone();
      const cv::Mat mask = cv::imread(MaskFile(masks, camera, frames[i]).string(), cv::IMREAD_GRAYSCALE);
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
