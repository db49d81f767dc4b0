// Contact sheets of a sequence folder: a few frames of every camera with the silhouette's
// outline drawn over the colour image, for users (and reviewers) to look at.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace mocap {

// Reads the colour frames `frames` of `camera` from videos/<camera>.* or images/<camera>/.
// Throws InputError naming the file when neither exists or a frame cannot be decoded.
std::vector<cv::Mat> ReadColourFrames(const std::filesystem::path& sequence, const std::string& camera,
                                      const std::vector<int>& frames);

// A grid (a row per camera, a column per frame) of colour frames scaled to `tile_height_px`,
// each with the outline of <masks_dir>/<camera>/<frame>.png in green when it exists
// (`masks_dir` empty: the sequence's masks/).
cv::Mat SequenceContactSheet(const std::filesystem::path& sequence, const std::vector<std::string>& cameras,
                             const std::vector<int>& frames, int tile_height_px,
                             const std::filesystem::path& masks_dir = {});

}  // namespace mocap
