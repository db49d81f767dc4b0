#include "capture/frame_source.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <map>

#include <opencv2/imgcodecs.hpp>

#include "capture/sequence.h"
#include "core/error.h"
#include "core/log.h"

namespace mocap {

namespace fs = std::filesystem;

Clock SteadyClock() {
  return [] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  };
}

namespace {

Frame EndFrame(int index, const std::string& reason) {
  Frame frame;
  frame.status = FrameStatus::kEnd;
  frame.index = index;
  frame.reason = reason;
  return frame;
}

Frame CorruptFrame(int index, double timestamp_s, const std::string& reason) {
  Frame frame;
  frame.status = FrameStatus::kCorrupt;
  frame.index = index;
  frame.timestamp_s = timestamp_s;
  frame.reason = reason;
  return frame;
}

// Frames of a video file in order. FFmpeg skips a frame it cannot decode, so the position of
// each decoded frame comes from its presentation time, and a jump in it is reported as the
// corrupt frames it skipped.
class VideoFileSource : public FrameSource {
 public:
  // Reads tried in a row before the rest of the file is given up as undecodable.
  static constexpr int kMaxDecodeAttempts = 8;

  VideoFileSource(const fs::path& path, double fps_if_unknown) : path_(path), name_(path.stem().string()) {
    if (!fs::exists(path)) throw InputError(path.string() + ": no such video file");
    try {
      capture_.open(path.string(), cv::CAP_FFMPEG);
    } catch (const cv::Exception& error) {
      throw InputError(path.string() + ": cannot open the video (" + error.what() + ")");
    }
    if (!capture_.isOpened()) throw InputError(path.string() + ": cannot open the video (not a readable video file)");
    fps_ = capture_.get(cv::CAP_PROP_FPS);
    if (!(fps_ > 0) || !std::isfinite(fps_)) fps_ = fps_if_unknown;
    frame_count_ = static_cast<int>(capture_.get(cv::CAP_PROP_FRAME_COUNT));
    if (frame_count_ <= 0) frame_count_ = -1;
    size_ = cv::Size(static_cast<int>(capture_.get(cv::CAP_PROP_FRAME_WIDTH)),
                     static_cast<int>(capture_.get(cv::CAP_PROP_FRAME_HEIGHT)));
    if (size_.area() <= 0) throw InputError(path.string() + ": the video reports no frame size");
  }

  const std::string& Name() const override { return name_; }
  int FrameCount() const override { return frame_count_; }
  double Fps() const override { return fps_; }
  cv::Size FrameSize() const override { return size_; }
  bool IsLive() const override { return false; }

  Frame Read() override {
    if (!pending_.empty()) {
      Frame frame = std::move(pending_.front());
      pending_.pop_front();
      return frame;
    }
    if (ended_) return EndFrame(next_index_, "end of " + path_.string());
    // A packet that fails to decode makes read() fail once; the next call goes on with the
    // next frame, so a few attempts get past a corrupt frame (its gap shows in the times).
    cv::Mat image;
    bool decoded = false;
    for (int attempt = 0; attempt < kMaxDecodeAttempts && !decoded; ++attempt) {
      try {
        decoded = capture_.read(image) && !image.empty();
      } catch (const cv::Exception& error) {
        spdlog::warn("{}: decoding failed after frame {}: {}", path_.string(), next_index_ - 1, error.what());
      }
      if (frame_count_ > 0 && next_index_ + attempt + 1 >= frame_count_) break;
    }
    if (!decoded) {
      ended_ = true;
      // Frames the container promised but the decoder could not give are reported, not hidden.
      for (int index = next_index_; index < frame_count_; ++index) {
        pending_.push_back(CorruptFrame(index, index / fps_, path_.string() + ": frame " + std::to_string(index) +
                                                                 " could not be decoded (file ends early)"));
      }
      return Read();
    }
    // The decoded frame's position from its presentation time (ms).
    const double position_ms = capture_.get(cv::CAP_PROP_POS_MSEC);
    int index = next_index_;
    if (std::isfinite(position_ms) && position_ms >= 0) {
      index = std::max(next_index_, static_cast<int>(std::lround(position_ms * fps_ / 1000.0)));
    }
    for (int skipped = next_index_; skipped < index; ++skipped) {
      pending_.push_back(CorruptFrame(skipped, skipped / fps_,
                                      path_.string() + ": frame " + std::to_string(skipped) + " could not be decoded"));
    }
    Frame frame;
    frame.status = FrameStatus::kOk;
    frame.index = index;
    frame.timestamp_s = index / fps_;
    frame.image = std::move(image);
    next_index_ = index + 1;
    if (pending_.empty()) return frame;
    pending_.push_back(std::move(frame));
    return Read();
  }

 private:
  fs::path path_;
  std::string name_;
  cv::VideoCapture capture_;
  double fps_ = 30;
  int frame_count_ = -1;
  cv::Size size_;
  int next_index_ = 0;
  bool ended_ = false;
  std::deque<Frame> pending_;
};

// <frame:06d>.png|jpg files of one folder; the numbers in the names are the indices.
class ImageFolderSource : public FrameSource {
 public:
  ImageFolderSource(const fs::path& folder, double fps) : folder_(folder), name_(folder.filename().string()), fps_(fps) {
    if (!fs::is_directory(folder)) throw InputError(folder.string() + ": no such image folder");
    for (const fs::directory_entry& entry : fs::directory_iterator(folder)) {
      const std::string extension = entry.path().extension().string();
      if (extension != ".png" && extension != ".jpg" && extension != ".jpeg") continue;
      const std::string stem = entry.path().stem().string();
      if (stem.empty() || !std::all_of(stem.begin(), stem.end(), [](char c) { return c >= '0' && c <= '9'; })) continue;
      files_[std::stoi(stem)] = entry.path();
    }
    if (files_.empty()) throw InputError(folder.string() + ": no frame images (<frame:06d>.png or .jpg)");
    last_index_ = files_.rbegin()->first;
    const cv::Mat first = cv::imread(files_.begin()->second.string(), cv::IMREAD_COLOR);
    if (first.empty()) throw InputError(files_.begin()->second.string() + ": unreadable image");
    size_ = first.size();
  }

  const std::string& Name() const override { return name_; }
  int FrameCount() const override { return last_index_ + 1; }
  double Fps() const override { return fps_; }
  cv::Size FrameSize() const override { return size_; }
  bool IsLive() const override { return false; }

  Frame Read() override {
    if (next_index_ > last_index_) return EndFrame(next_index_, "end of " + folder_.string());
    const int index = next_index_++;
    const double timestamp_s = index / fps_;
    const auto file = files_.find(index);
    if (file == files_.end()) {
      return CorruptFrame(index, timestamp_s, folder_.string() + ": frame " + std::to_string(index) + " is missing");
    }
    Frame frame;
    frame.image = cv::imread(file->second.string(), cv::IMREAD_COLOR);
    if (frame.image.empty()) return CorruptFrame(index, timestamp_s, file->second.string() + ": unreadable image");
    if (frame.image.size() != size_) {
      return CorruptFrame(index, timestamp_s, file->second.string() + ": size differs from the folder's first image");
    }
    frame.status = FrameStatus::kOk;
    frame.index = index;
    frame.timestamp_s = timestamp_s;
    return frame;
  }

 private:
  fs::path folder_;
  std::string name_;
  double fps_;
  std::map<int, fs::path> files_;
  int last_index_ = -1;
  int next_index_ = 0;
  cv::Size size_;
};

class V4L2Source : public FrameSource {
 public:
  V4L2Source(const std::string& device, const V4L2Options& options, Clock clock)
      : device_(device), options_(options), clock_(std::move(clock)) {
    if (!options.Check()) throw InputError(device + ": bad capture options");
    if (!fs::exists(device)) throw InputError(device + ": no such video device");
    try {
      capture_.open(device, cv::CAP_V4L2);
      if (capture_.isOpened()) {
        if (options.mjpg) capture_.set(cv::CAP_PROP_FOURCC, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'));
        capture_.set(cv::CAP_PROP_FRAME_WIDTH, options.width);
        capture_.set(cv::CAP_PROP_FRAME_HEIGHT, options.height);
        capture_.set(cv::CAP_PROP_FPS, options.fps);
        capture_.set(cv::CAP_PROP_BUFFERSIZE, options.buffers);
      }
    } catch (const cv::Exception& error) {
      throw InputError(device + ": cannot open the device (" + error.what() + ")");
    }
    if (!capture_.isOpened()) throw InputError(device + ": cannot open the device with V4L2");
    size_ = cv::Size(static_cast<int>(capture_.get(cv::CAP_PROP_FRAME_WIDTH)),
                     static_cast<int>(capture_.get(cv::CAP_PROP_FRAME_HEIGHT)));
    fps_ = capture_.get(cv::CAP_PROP_FPS);
    if (!(fps_ > 0)) fps_ = options.fps;
    if (size_ != cv::Size(options.width, options.height)) {
      spdlog::warn("{}: asked for {}x{}, the device gives {}x{}", device, options.width, options.height, size_.width,
                size_.height);
    }
  }

  const std::string& Name() const override { return device_; }
  int FrameCount() const override { return -1; }
  double Fps() const override { return fps_; }
  cv::Size FrameSize() const override { return size_; }
  bool IsLive() const override { return true; }

  Frame Read() override {
    if (ended_) return EndFrame(next_index_, end_reason_);
    Frame frame;
    bool grabbed = false;
    try {
      grabbed = capture_.grab();
      frame.timestamp_s = clock_();
      grabbed = grabbed && capture_.retrieve(frame.image) && !frame.image.empty();
    } catch (const cv::Exception& error) {
      grabbed = false;
      end_reason_ = device_ + ": " + error.what();
    }
    if (!grabbed) {
      // A device that stops delivering (unplugged, driver error) ends this camera; the reader
      // records it and goes on with the others.
      ended_ = true;
      if (end_reason_.empty()) end_reason_ = device_ + ": the device stopped delivering frames";
      if (!fs::exists(device_)) end_reason_ = device_ + ": the device disappeared";
      return EndFrame(next_index_, end_reason_);
    }
    frame.status = FrameStatus::kOk;
    frame.index = next_index_++;
    return frame;
  }

 private:
  std::string device_;
  V4L2Options options_;
  Clock clock_;
  cv::VideoCapture capture_;
  cv::Size size_;
  double fps_ = 30;
  int next_index_ = 0;
  bool ended_ = false;
  std::string end_reason_;
};

}  // namespace

bool V4L2Options::Check() const {
  bool ok = true;
  if (width <= 0 || height <= 0) {
    spdlog::error("V4L2Options: width and height must be positive (got {}x{})", width, height);
    ok = false;
  }
  if (!(fps > 0)) {
    spdlog::error("V4L2Options: fps must be positive (got {})", fps);
    ok = false;
  }
  if (buffers < 1) {
    spdlog::error("V4L2Options: buffers must be at least 1 (got {})", buffers);
    ok = false;
  }
  return ok;
}

std::unique_ptr<FrameSource> OpenVideoFile(const fs::path& path, double fps_if_unknown) {
  return std::make_unique<VideoFileSource>(path, fps_if_unknown);
}

std::unique_ptr<FrameSource> OpenImageFolder(const fs::path& folder, double fps) {
  return std::make_unique<ImageFolderSource>(folder, fps);
}

std::unique_ptr<FrameSource> OpenV4L2Device(const std::string& device, const V4L2Options& options, Clock clock) {
  return std::make_unique<V4L2Source>(device, options, std::move(clock));
}

std::unique_ptr<FrameSource> OpenFrameSource(const fs::path& path, double fps) {
  return fs::is_directory(path) ? OpenImageFolder(path, fps) : OpenVideoFile(path, fps);
}

std::vector<std::unique_ptr<FrameSource>> OpenSequenceSources(const fs::path& sequence,
                                                              const std::vector<std::string>& cameras, double fps) {
  std::vector<std::unique_ptr<FrameSource>> sources;
  for (const std::string& camera : cameras) {
    const std::optional<fs::path> video = FindVideo(sequence, camera);
    if (video) {
      sources.push_back(OpenVideoFile(*video, fps));
    } else if (fs::is_directory(sequence / "images" / camera)) {
      sources.push_back(OpenImageFolder(sequence / "images" / camera, fps));
    } else {
      throw InputError(sequence.string() + ": camera " + camera + " has no video (videos/" + camera +
                       ".mp4|avi|mkv|mov) and no image folder (images/" + camera + "/)");
    }
  }
  return sources;
}

}  // namespace mocap
