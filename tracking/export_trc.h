// TRC marker files (OpenSim, Pose2Sim): the joint centres as markers, one row per frame.
//
// Layout (tab separated): a "PathFileType 4 (X/Y/Z) <name>" line, the header names and values
// (DataRate, CameraRate, NumFrames, NumMarkers, Units, OrigDataRate, OrigDataStartFrame,
// OrigNumFrames), the marker names (each over three columns), the X1 Y1 Z1 ... row, a blank
// line, then "Frame# Time x y z ..." rows. Frame# counts from 1 as OpenSim expects; the time is
// the source frame number / fps. Axes are OpenSim's Y-up: (x, z, −y) of the project's Z-up world
// (YUpFromWorld()); units are metres. A frame without a pose leaves its cells empty (OpenSim
// reads them as missing markers).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "tracking/export_track.h"

namespace mocap {

// The series as TRC text; `file_name` goes into the first line.
std::string TrcOfJointSeries(const JointSeries& series, const std::string& file_name);

// A TRC file read back: marker names, times, and per frame 3 x markers positions in the file's
// axes and units (NaN for empty cells).
struct TrcData {
  double data_rate_hz = 0;
  std::string units;
  std::vector<std::string> marker_names;
  std::vector<int> frame_numbers;
  std::vector<double> times_s;
  std::vector<Eigen::Matrix3Xd> markers;
};

// Reads a TRC file. Throws InputError "<file>:<line>: <what>" for a malformed header, a row
// with the wrong number of cells, a cell that is not a number, or fewer rows than NumFrames.
TrcData ReadTrc(const std::filesystem::path& path);

}  // namespace mocap
