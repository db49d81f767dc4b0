// Image helpers for what users look at: atomic PNG writing and labelled grids of images.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace mocap {

// Encodes `image` as PNG and writes it atomically; throws InputError on failure.
void WritePng(const cv::Mat& image, const std::filesystem::path& path);

// Tiles CV_8UC3 images in rows of `columns` (each scaled to the first one's size), each with its label drawn at the
// top-left (labels may be empty or shorter than the images).
cv::Mat TileImages(const std::vector<cv::Mat>& tiles, int columns, const std::vector<std::string>& labels);

}  // namespace mocap
