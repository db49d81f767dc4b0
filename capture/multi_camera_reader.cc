#include "capture/multi_camera_reader.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/log.h"

namespace mocap {

int FrameGroup::Present() const {
  return static_cast<int>(std::count_if(frames.begin(), frames.end(),
                                        [](const Frame& frame) { return frame.status == FrameStatus::kOk; }));
}

FrameGrouper::FrameGrouper(std::vector<std::string> camera_names, bool by_timestamp, double tolerance_s, double fps)
    : by_timestamp_(by_timestamp), tolerance_s_(tolerance_s), fps_(fps > 0 ? fps : 30) {
  waiting_.resize(camera_names.size());
  ended_.assign(camera_names.size(), false);
  for (std::string& name : camera_names) {
    CameraReadStats stats;
    stats.name = std::move(name);
    stats_.push_back(std::move(stats));
  }
}

void FrameGrouper::Push(int camera, Frame frame) {
  CameraReadStats& stats = stats_[camera];
  if (frame.status == FrameStatus::kEnd) {
    ended_[camera] = true;
    stats.end_reason = frame.reason;
    return;
  }
  ++stats.frames_read;
  if (frame.status == FrameStatus::kCorrupt) ++stats.frames_corrupt;
  waiting_[camera].push_back(std::move(frame));
}

std::vector<int> FrameGrouper::Waiting() const {
  std::vector<int> cameras;
  for (size_t camera = 0; camera < waiting_.size(); ++camera) {
    if (waiting_[camera].empty() && !ended_[camera]) cameras.push_back(static_cast<int>(camera));
  }
  return cameras;
}

bool FrameGrouper::Finished() const {
  for (size_t camera = 0; camera < waiting_.size(); ++camera) {
    if (!waiting_[camera].empty() || !ended_[camera]) return false;
  }
  return true;
}

std::optional<FrameGroup> FrameGrouper::Pop() {
  if (!Waiting().empty() || Finished()) return std::nullopt;
  return by_timestamp_ ? PopByTimestamp() : PopByIndex();
}

Frame FrameGrouper::Missing(int camera, const std::string& reason, int index, double timestamp_s) {
  ++stats_[camera].groups_missing;
  Frame frame;
  frame.status = ended_[camera] && waiting_[camera].empty() ? FrameStatus::kEnd : FrameStatus::kCorrupt;
  frame.index = index;
  frame.timestamp_s = timestamp_s;
  frame.reason = reason;
  return frame;
}

std::optional<FrameGroup> FrameGrouper::PopByIndex() {
  FrameGroup group;
  group.index = next_index_++;
  group.timestamp_s = group.index / fps_;
  for (size_t c = 0; c < waiting_.size(); ++c) {
    const int camera = static_cast<int>(c);
    std::deque<Frame>& frames = waiting_[c];
    // A frame older than the group can only come from a source that went backwards.
    while (!frames.empty() && frames.front().index < group.index) frames.pop_front();
    if (!frames.empty() && frames.front().index == group.index) {
      Frame frame = std::move(frames.front());
      frames.pop_front();
      if (frame.status != FrameStatus::kOk) ++stats_[c].groups_missing;
      group.frames.push_back(std::move(frame));
    } else if (frames.empty()) {
      group.frames.push_back(Missing(camera, stats_[c].name + " ended: " + stats_[c].end_reason, group.index,
                                     group.timestamp_s));
    } else {
      group.frames.push_back(Missing(camera, stats_[c].name + " has no frame " + std::to_string(group.index),
                                     group.index, group.timestamp_s));
    }
  }
  return group;
}

std::optional<FrameGroup> FrameGrouper::PopByTimestamp() {
  // The group forms around the earliest waiting frame: every camera whose next frame lies within
  // the tolerance of it joins; a camera whose next frame is later is missing from this group
  // (its frame waits for the next one), so one camera's gap never costs the others frames.
  double earliest_s = std::numeric_limits<double>::infinity();
  for (const std::deque<Frame>& frames : waiting_) {
    if (!frames.empty()) earliest_s = std::min(earliest_s, frames.front().timestamp_s);
  }
  FrameGroup group;
  group.index = next_index_++;
  double sum_s = 0;
  int count = 0;
  for (const std::deque<Frame>& frames : waiting_) {
    if (!frames.empty() && frames.front().timestamp_s <= earliest_s + tolerance_s_) {
      sum_s += frames.front().timestamp_s;
      ++count;
    }
  }
  group.timestamp_s = sum_s / count;
  for (size_t c = 0; c < waiting_.size(); ++c) {
    std::deque<Frame>& frames = waiting_[c];
    if (frames.empty()) {
      group.frames.push_back(Missing(static_cast<int>(c), stats_[c].name + " ended: " + stats_[c].end_reason,
                                     group.index, group.timestamp_s));
    } else if (frames.front().timestamp_s > earliest_s + tolerance_s_) {
      group.frames.push_back(Missing(static_cast<int>(c), stats_[c].name + " has no frame within the tolerance",
                                     group.index, group.timestamp_s));
    } else {
      Frame frame = std::move(frames.front());
      frames.pop_front();
      if (frame.status != FrameStatus::kOk) ++stats_[c].groups_missing;
      group.frames.push_back(std::move(frame));
    }
  }
  return group;
}

bool MultiCameraReaderOptions::Check() const {
  bool ok = true;
  if (queue_frames < 1) {
    spdlog::error("MultiCameraReaderOptions: queue_frames must be at least 1 (got {})", queue_frames);
    ok = false;
  }
  if (!(tolerance_s >= 0)) {
    spdlog::error("MultiCameraReaderOptions: tolerance_s must be zero or positive (got {})", tolerance_s);
    ok = false;
  }
  return ok;
}

MultiCameraReader::MultiCameraReader(std::vector<std::unique_ptr<FrameSource>> sources,
                                     const MultiCameraReaderOptions& options)
    : sources_(std::move(sources)), options_(options) {
  if (!options.Check()) throw std::invalid_argument("MultiCameraReader: bad options");
  if (sources_.empty()) throw std::invalid_argument("MultiCameraReader: no sources");
  live_ = sources_.front()->IsLive();
  double slowest_fps = std::numeric_limits<double>::infinity();
  for (const std::unique_ptr<FrameSource>& source : sources_) {
    if (source->IsLive() != live_) {
      throw InputError(source->Name() + ": live devices and recorded files cannot be read together");
    }
    names_.push_back(source->Name());
    if (source->Fps() > 0) slowest_fps = std::min(slowest_fps, source->Fps());
    frame_count_ = std::max(frame_count_, source->FrameCount());
  }
  fps_ = std::isfinite(slowest_fps) ? slowest_fps : 30;
  for (const std::unique_ptr<FrameSource>& source : sources_) {
    if (!live_ && source->Fps() > 0 && std::abs(source->Fps() - fps_) > 1e-3 * fps_) {
      spdlog::warn("{}: {} fps, other cameras {} fps; frames are aligned by index", source->Name(), source->Fps(), fps_);
    }
    if (!live_ && source->FrameCount() != frame_count_) {
      spdlog::warn("{}: {} frames where another camera has {}; the missing frames are reported", source->Name(),
                source->FrameCount(), frame_count_);
    }
  }
  if (live_) frame_count_ = -1;
  const double tolerance_s = options.tolerance_s > 0 ? options.tolerance_s : 0.5 / fps_;
  grouper_ = std::make_unique<FrameGrouper>(names_, live_, tolerance_s, fps_);
  queues_.resize(sources_.size());
  dropped_.assign(sources_.size(), 0);
  for (size_t camera = 0; camera < sources_.size(); ++camera) {
    threads_.emplace_back([this, camera] { ReadLoop(static_cast<int>(camera)); });
  }
}

MultiCameraReader::~MultiCameraReader() { Stop(); }

void MultiCameraReader::Stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  changed_.notify_all();
  for (std::thread& thread : threads_) {
    if (thread.joinable()) thread.join();
  }
}

void MultiCameraReader::ReadLoop(int camera) {
  FrameSource& source = *sources_[camera];
  for (;;) {
    Frame frame;
    try {
      frame = source.Read();
    } catch (const std::exception& error) {
      frame.status = FrameStatus::kEnd;
      frame.reason = source.Name() + ": " + error.what();
    }
    const bool end = frame.status == FrameStatus::kEnd;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      std::deque<Frame>& queue = queues_[camera];
      if (live_) {
        if (static_cast<int>(queue.size()) >= options_.queue_frames && !end) {
          queue.pop_front();
          ++dropped_[camera];
        }
      } else {
        changed_.wait(lock, [&] { return stopping_ || static_cast<int>(queue.size()) < options_.queue_frames; });
      }
      if (stopping_) return;
      queue.push_back(std::move(frame));
    }
    changed_.notify_all();
    if (end) return;
  }
}

std::optional<FrameGroup> MultiCameraReader::Next() {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    for (size_t camera = 0; camera < queues_.size(); ++camera) {
      for (; dropped_[camera] > 0; --dropped_[camera]) grouper_->CountDropped(static_cast<int>(camera));
    }
    // Hand the grouper a frame from each camera it waits for; queued frames of the others stay
    // in their bounded queues, so no camera reads far ahead.
    bool moved = false;
    for (int camera : grouper_->Waiting()) {
      if (!queues_[camera].empty()) {
        grouper_->Push(camera, std::move(queues_[camera].front()));
        queues_[camera].pop_front();
        moved = true;
      }
    }
    if (moved) {
      changed_.notify_all();
      continue;
    }
    if (std::optional<FrameGroup> group = grouper_->Pop()) return group;
    if (grouper_->Finished() || stopping_) return std::nullopt;
    changed_.wait(lock, [&] {
      if (stopping_) return true;
      for (int camera : grouper_->Waiting()) {
        if (!queues_[camera].empty()) return true;
      }
      return false;
    });
  }
}

std::vector<CameraReadStats> MultiCameraReader::Stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<CameraReadStats> stats = grouper_->Stats();
  for (size_t camera = 0; camera < stats.size(); ++camera) stats[camera].frames_dropped += dropped_[camera];
  return stats;
}

}  // namespace mocap
