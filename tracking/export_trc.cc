#include "tracking/export_trc.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "core/error.h"
#include "core/file_util.h"
#include "tracking/export_bvh.h"

namespace mocap {

namespace {

std::vector<std::string> SplitTabs(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream stream(line);
  while (std::getline(stream, cell, '\t')) cells.push_back(cell);
  if (!line.empty() && line.back() == '\t') cells.emplace_back();
  return cells;
}

std::string Number(double value) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.6f", value);
  return text;
}

}  // namespace

std::string TrcOfJointSeries(const JointSeries& series, const std::string& file_name) {
  const int num_markers = static_cast<int>(series.joint_names.size());
  const int num_frames = static_cast<int>(series.frames.size());
  const std::string rate = Number(series.fps);
  std::string text = "PathFileType\t4\t(X/Y/Z)\t" + file_name + "\n";
  text += "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n";
  text += rate + "\t" + rate + "\t" + std::to_string(num_frames) + "\t" + std::to_string(num_markers) + "\tm\t" + rate +
          "\t" + std::to_string(num_frames > 0 ? series.frames.front() + 1 : 1) + "\t" + std::to_string(num_frames) + "\n";
  text += "Frame#\tTime";
  for (const std::string& name : series.joint_names) text += "\t" + name + "\t\t";
  text += "\n\t";
  for (int m = 1; m <= num_markers; ++m) {
    const std::string index = std::to_string(m);
    text += "\tX" + index + "\tY" + index + "\tZ" + index;
  }
  text += "\n\n";
  const Eigen::Matrix3d file_from_world = YUpFromWorld();
  for (int f = 0; f < num_frames; ++f) {
    text += std::to_string(f + 1) + "\t" + Number(series.frames[f] / series.fps);
    for (int m = 0; m < num_markers; ++m) {
      const Eigen::Vector3d joint_in_world = series.joints_m[f].col(m);
      if (!joint_in_world.allFinite()) {
        text += "\t\t\t";
        continue;
      }
      const Eigen::Vector3d joint_in_file = file_from_world * joint_in_world;
      for (int axis = 0; axis < 3; ++axis) text += "\t" + Number(joint_in_file[axis]);
    }
    text += "\n";
  }
  return text;
}

TrcData ReadTrc(const std::filesystem::path& path) {
  std::istringstream stream(ReadFileToString(path));
  std::vector<std::string> lines;
  for (std::string line; std::getline(stream, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(line);
  }
  auto fail = [&](size_t line, const std::string& what) {
    throw InputError(path.string() + ":" + std::to_string(line + 1) + ": " + what);
  };
  auto parse = [&](const std::string& cell, size_t line) {
    try {
      size_t used = 0;
      const double value = std::stod(cell, &used);
      if (used != cell.size() || !std::isfinite(value)) fail(line, "\"" + cell + "\" is not a finite number");
      return value;
    } catch (const std::logic_error&) {
      fail(line, "\"" + cell + "\" is not a number");
    }
    return 0.0;
  };
  if (lines.size() < 5 || lines[0].rfind("PathFileType", 0) != 0) fail(0, "expected a PathFileType line (TRC header)");
  const std::vector<std::string> keys = SplitTabs(lines[1]);
  const std::vector<std::string> values = SplitTabs(lines[2]);
  if (keys.size() < 5 || values.size() < keys.size()) fail(2, "expected the header values under the header names");
  TrcData data;
  int num_frames = -1, num_markers = -1;
  for (size_t k = 0; k < keys.size(); ++k) {
    if (keys[k] == "DataRate") data.data_rate_hz = parse(values[k], 2);
    if (keys[k] == "NumFrames") num_frames = static_cast<int>(parse(values[k], 2));
    if (keys[k] == "NumMarkers") num_markers = static_cast<int>(parse(values[k], 2));
    if (keys[k] == "Units") data.units = values[k];
  }
  if (num_frames < 0 || num_markers < 0) fail(1, "NumFrames and NumMarkers are required");
  const std::vector<std::string> names = SplitTabs(lines[3]);
  for (size_t c = 2; c < names.size(); c += 3) {
    if (!names[c].empty()) data.marker_names.push_back(names[c]);
  }
  if (static_cast<int>(data.marker_names.size()) != num_markers) {
    fail(3, std::to_string(data.marker_names.size()) + " marker names, NumMarkers says " + std::to_string(num_markers));
  }
  size_t line = 5;
  while (line < lines.size() && lines[line].find_first_not_of(" \t") == std::string::npos) ++line;
  for (; line < lines.size() && static_cast<int>(data.times_s.size()) < num_frames; ++line) {
    if (lines[line].find_first_not_of(" \t") == std::string::npos) continue;
    std::vector<std::string> cells = SplitTabs(lines[line]);
    cells.resize(std::max(cells.size(), static_cast<size_t>(2 + 3 * num_markers)));
    if (cells.size() != static_cast<size_t>(2 + 3 * num_markers)) {
      fail(line, std::to_string(cells.size()) + " cells, expected " + std::to_string(2 + 3 * num_markers));
    }
    data.frame_numbers.push_back(static_cast<int>(parse(cells[0], line)));
    data.times_s.push_back(parse(cells[1], line));
    Eigen::Matrix3Xd markers(3, num_markers);
    for (int m = 0; m < num_markers; ++m) {
      for (int axis = 0; axis < 3; ++axis) {
        const std::string& cell = cells[2 + 3 * m + axis];
        markers(axis, m) = cell.empty() ? std::numeric_limits<double>::quiet_NaN() : parse(cell, line);
      }
    }
    data.markers.push_back(markers);
  }
  if (static_cast<int>(data.times_s.size()) != num_frames) {
    fail(line, std::to_string(data.times_s.size()) + " frame rows, NumFrames says " + std::to_string(num_frames));
  }
  return data;
}

}  // namespace mocap
