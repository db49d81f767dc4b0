// Progress of long work: on a terminal one line rewritten in place (done/total, rate, time
// left); otherwise a log line every few seconds. Advance() may be called from several threads.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <mutex>
#include <string>

namespace mocap {

// Milliseconds of the steady clock since `start`: the stage timings commands print.
inline double MillisecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

struct ProgressOptions {
  // Seconds between log lines when the output is not a terminal.
  double log_interval_s = 5.0;
  // Seconds between redraws of the terminal line.
  double redraw_interval_s = 0.1;
  // Where the terminal line goes; nullptr disables it (log lines only).
  std::FILE* terminal = stderr;
};

class Progress {
 public:
  // `label` names the work ("tracking"), `unit` the items ("frames"); `total` may be 0 when
  // unknown (then no time left is shown).
  Progress(std::string label, std::string unit, int64_t total, ProgressOptions options = {});
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  // Counts `count` more items done.
  void Advance(int64_t count = 1);
  // Prints the final line (with the total time); called by the destructor if not before.
  void Finish();

  int64_t Done() const { return done_.load(); }
  // The line as it would be shown now, e.g. "learning: 120/520 scans, 31.2/s, 13 s left".
  std::string StatusLine() const;

 private:
  void Report(bool final);

  std::string label_;
  std::string unit_;
  int64_t total_;
  ProgressOptions options_;
  bool is_terminal_;
  std::atomic<int64_t> done_{0};
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_report_;
  std::mutex report_mutex_;
  bool finished_ = false;
};

}  // namespace mocap
