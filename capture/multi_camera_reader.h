// Reading several cameras at once: a thread per camera with a small queue, and the frames of
// all cameras grouped, by index for files and by capture time for live devices. A camera that
// falls behind drops frames; every drop and every missing frame is counted and reported, never
// filled in silently.
#pragma once

#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "capture/frame_source.h"

namespace mocap {

// The frames of all cameras that belong together.
struct FrameGroup {
  // Files: the frame index. Live: the number of groups formed before this one.
  int index = 0;
  // Files: index / fps. Live: the mean capture time of the frames present.
  double timestamp_s = 0;
  // One per camera, in the reader's camera order. A camera without a frame in this group has a
  // frame with status kCorrupt (undecodable or dropped) or kEnd (the camera stopped), and the
  // reason.
  std::vector<Frame> frames;
  // Number of cameras with status kOk.
  int Present() const;
};

// Per camera bookkeeping of a reading run.
struct CameraReadStats {
  std::string name;
  int frames_read = 0;     // frames delivered by the source (ok or corrupt)
  int frames_corrupt = 0;  // frames the source could not decode (gaps in files)
  int frames_dropped = 0;  // live: frames thrown away because the camera's queue was full (the consumer fell behind)
  int groups_missing = 0;  // groups this camera is absent from (corrupt, dropped or ended)
  std::string end_reason;  // why the camera stopped, when it did
};

// The grouping rule alone, without threads, so it can be tested with made-up timestamps.
// Frames are pushed per camera in the order the camera produced them.
class FrameGrouper {
 public:
  // `by_timestamp`: each group holds, of every camera, the next frame within `tolerance_s` of
  // the earliest waiting one (a camera without one is missing from the group); otherwise
  // frames are grouped by index.
  FrameGrouper(std::vector<std::string> camera_names, bool by_timestamp, double tolerance_s, double fps);

  void Push(int camera, Frame frame);
  // The next group when it can be decided from the frames pushed so far, else nullopt. A
  // group is decided once every camera that has not ended has a frame waiting.
  std::optional<FrameGroup> Pop();
  // Cameras that must deliver a frame before Pop can decide (empty once all ended).
  std::vector<int> Waiting() const;
  // True when every camera has ended and every frame has been grouped.
  bool Finished() const;
  const std::vector<CameraReadStats>& Stats() const { return stats_; }
  // Counts a frame dropped before it reached the grouper (a full live queue).
  void CountDropped(int camera) { ++stats_[camera].frames_dropped; }

 private:
  std::optional<FrameGroup> PopByIndex();
  std::optional<FrameGroup> PopByTimestamp();
  Frame Missing(int camera, const std::string& reason, int index, double timestamp_s);

  bool by_timestamp_;
  double tolerance_s_;
  double fps_;
  std::vector<std::deque<Frame>> waiting_;
  std::vector<bool> ended_;
  std::vector<CameraReadStats> stats_;
  int next_index_ = 0;
};

struct MultiCameraReaderOptions {
  // Frames each camera's thread may read ahead of the consumer.
  int queue_frames = 4;
  // Live cameras: the largest spread of capture times within a group, in seconds; 0 uses
  // half a frame interval of the slowest camera.
  double tolerance_s = 0;
  bool Check() const;  // logs each violated constraint and returns false
};

// Reads all sources on their own threads and hands out groups. Files are read in lock step
// (a full queue waits); live devices never wait (a full queue drops its oldest frame).
class MultiCameraReader {
 public:
  MultiCameraReader(std::vector<std::unique_ptr<FrameSource>> sources, const MultiCameraReaderOptions& options);
  ~MultiCameraReader();
  MultiCameraReader(const MultiCameraReader&) = delete;
  MultiCameraReader& operator=(const MultiCameraReader&) = delete;

  // The next group, or nullopt when every camera has ended.
  std::optional<FrameGroup> Next();
  // Stops the reading threads (also done by the destructor).
  void Stop();

  const std::vector<std::string>& CameraNames() const { return names_; }
  bool IsLive() const { return live_; }
  double Fps() const { return fps_; }
  // The frame count of the longest file source; -1 for live sources.
  int FrameCount() const { return frame_count_; }
  std::vector<CameraReadStats> Stats() const;

 private:
  void ReadLoop(int camera);

  std::vector<std::unique_ptr<FrameSource>> sources_;
  std::vector<std::string> names_;
  MultiCameraReaderOptions options_;
  bool live_ = false;
  double fps_ = 0;
  int frame_count_ = -1;

  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<std::deque<Frame>> queues_;
  std::vector<int> dropped_;
  bool stopping_ = false;
  std::unique_ptr<FrameGrouper> grouper_;
  std::vector<std::thread> threads_;
};

}  // namespace mocap
