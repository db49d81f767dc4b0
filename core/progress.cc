#include "core/progress.h"

#include <unistd.h>

#include <cmath>

#include "core/log.h"

namespace mocap {
namespace {

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

std::string FormatDuration(double seconds) {
  char text[32];
  if (seconds < 60) {
    std::snprintf(text, sizeof(text), "%.0f s", seconds);
  } else if (seconds < 3600) {
    std::snprintf(text, sizeof(text), "%d min %02d s", static_cast<int>(seconds / 60),
                  static_cast<int>(std::fmod(seconds, 60.0)));
  } else {
    std::snprintf(text, sizeof(text), "%.1f h", seconds / 3600);
  }
  return text;
}

}  // namespace

Progress::Progress(std::string label, std::string unit, int64_t total, ProgressOptions options)
    : label_(std::move(label)),
      unit_(std::move(unit)),
      total_(total),
      options_(options),
      is_terminal_(options.terminal != nullptr && ::isatty(::fileno(options.terminal)) == 1),
      start_(std::chrono::steady_clock::now()),
      last_report_(start_) {}

Progress::~Progress() { Finish(); }

std::string Progress::StatusLine() const {
  const int64_t done = done_.load();
  const double elapsed_s = SecondsSince(start_);
  const double rate = elapsed_s > 0 ? done / elapsed_s : 0.0;
  std::string line = label_ + ": " + std::to_string(done);
  if (total_ > 0) line += "/" + std::to_string(total_);
  line += " " + unit_;
  char rate_text[48];
  std::snprintf(rate_text, sizeof(rate_text), ", %.1f/s", rate);
  line += rate_text;
  if (total_ > 0 && done > 0 && done < total_ && rate > 0) {
    line += ", " + FormatDuration((total_ - done) / rate) + " left";
  }
  return line;
}

void Progress::Advance(int64_t count) {
  done_ += count;
  const double interval_s = is_terminal_ ? options_.redraw_interval_s : options_.log_interval_s;
  if (SecondsSince(last_report_) < interval_s) return;
  std::unique_lock<std::mutex> lock(report_mutex_, std::try_to_lock);
  if (!lock.owns_lock() || finished_) return;
  if (SecondsSince(last_report_) < interval_s) return;
  Report(/*final=*/false);
}

void Progress::Finish() {
  std::lock_guard<std::mutex> lock(report_mutex_);
  if (finished_) return;
  finished_ = true;
  Report(/*final=*/true);
}

void Progress::Report(bool final) {
  last_report_ = std::chrono::steady_clock::now();
  std::string line = StatusLine();
  if (final) line += " in " + FormatDuration(SecondsSince(start_));
  if (is_terminal_) {
    std::fprintf(options_.terminal, "\r\033[K%s%s", line.c_str(), final ? "\n" : "");
    std::fflush(options_.terminal);
  } else {
    spdlog::info("{}", line);
  }
}

}  // namespace mocap
