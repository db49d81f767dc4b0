#include "model/bvh.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <map>
#include <stdexcept>
#include <string_view>
#include <system_error>

#include <Eigen/Geometry>

#include "core/error.h"
#include "core/file_util.h"

namespace mocap {
namespace {

constexpr double kDegreesPerRadian = 180.0 / M_PI;
constexpr double kRadiansPerDegree = M_PI / 180.0;

constexpr BvhChannel kAllChannels[] = {BvhChannel::kXposition, BvhChannel::kYposition,
                                       BvhChannel::kZposition, BvhChannel::kXrotation,
                                       BvhChannel::kYrotation, BvhChannel::kZrotation};

// ---------------------------------------------------------------------------------------------
// Text helpers.

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

bool EqualsIgnoringCase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    const auto lower = [](char c) { return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c; };
    if (lower(a[i]) != lower(b[i])) return false;
  }
  return true;
}

// A token for an error message: quoted, and shortened when it is long.
std::string Quote(std::string_view token) {
  constexpr size_t kMaxShown = 40;
  if (token.size() <= kMaxShown) return "'" + std::string(token) + "'";
  return "'" + std::string(token.substr(0, kMaxShown)) + "...'";
}

enum class NumberStatus { kOk, kNotNumber, kNotFinite };

// Parses a whole token as a double (decimal or scientific notation, optional leading '+').
NumberStatus ParseDouble(std::string_view token, double* value) {
  // from_chars takes no leading '+'; drop one, but "+-1" and "++1" stay no numbers.
  if (!token.empty() && token.front() == '+') {
    token.remove_prefix(1);
    if (!token.empty() && (token.front() == '+' || token.front() == '-')) return NumberStatus::kNotNumber;
  }
  if (token.empty()) return NumberStatus::kNotNumber;
  const char* end = token.data() + token.size();
  const std::from_chars_result result = std::from_chars(token.data(), end, *value);
  if (result.ptr != end) return NumberStatus::kNotNumber;
  if (result.ec == std::errc::result_out_of_range) {
    // Overflow or underflow: strtod gives +-inf or the nearest tiny value.
    *value = std::strtod(std::string(token).c_str(), nullptr);
  } else if (result.ec != std::errc()) {
    return NumberStatus::kNotNumber;
  }
  return std::isfinite(*value) ? NumberStatus::kOk : NumberStatus::kNotFinite;
}

// Parses a whole token as a non-negative int.
bool ParseCount(std::string_view token, int* value) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  const char* end = token.data() + token.size();
  const std::from_chars_result result = std::from_chars(token.data(), end, *value);
  return !token.empty() && result.ec == std::errc() && result.ptr == end && *value >= 0;
}

// Shortest text that reads back as exactly `value`.
void AppendNumber(double value, std::string* out) {
  char buffer[32];
  const std::to_chars_result result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  MOCAP_CHECK(result.ec == std::errc());
  out->append(buffer, result.ptr);
}

std::optional<BvhChannel> ChannelFromName(std::string_view name) {
  for (BvhChannel channel : kAllChannels) {
    if (EqualsIgnoringCase(name, BvhChannelName(channel))) return channel;
  }
  return std::nullopt;
}

// ---------------------------------------------------------------------------------------------
// Reading.

// The file split into lines (without line endings) and each line into whitespace-separated
// tokens, with a cursor that walks the tokens across lines.
class BvhTokens {
 public:
  explicit BvhTokens(std::string_view contents) {
    // A final line break ends the last line rather than starting an empty one.
    if (!contents.empty() && contents.back() == '\n') contents.remove_suffix(1);
    size_t start = 0;
    while (start <= contents.size()) {
      size_t end = contents.find('\n', start);
      if (end == std::string_view::npos) end = contents.size();
      lines_.push_back(Split(contents.substr(start, end - start)));
      start = end + 1;
    }
  }

  int NumLines() const { return static_cast<int>(lines_.size()); }
  const std::vector<std::string_view>& Line(int line_index) const { return lines_[line_index]; }

  // The next token, or nullopt at the end of the file; `line` is its 1-based line number.
  std::optional<std::string_view> Next(int* line) {
    while (line_index_ < NumLines() && token_index_ >= lines_[line_index_].size()) {
      ++line_index_;
      token_index_ = 0;
    }
    if (line_index_ >= NumLines()) {
      *line = NumLines();
      return std::nullopt;
    }
    *line = line_index_ + 1;
    return lines_[line_index_][token_index_++];
  }

  // The tokens left on the line of the token Next() returned last; the cursor moves past them.
  std::vector<std::string_view> RestOfLine() {
    if (line_index_ >= NumLines()) return {};
    const std::vector<std::string_view>& tokens = lines_[line_index_];
    std::vector<std::string_view> rest(tokens.begin() + static_cast<std::ptrdiff_t>(token_index_), tokens.end());
    token_index_ = tokens.size();
    return rest;
  }

  // 0-based index of the line after the one the cursor is on.
  int NextLineIndex() const { return line_index_ + 1; }

 private:
  static std::vector<std::string_view> Split(std::string_view line) {
    std::vector<std::string_view> tokens;
    size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && IsSpace(line[i])) ++i;
      const size_t begin = i;
      while (i < line.size() && !IsSpace(line[i])) ++i;
      if (i > begin) tokens.push_back(line.substr(begin, i - begin));
    }
    return tokens;
  }

  std::vector<std::vector<std::string_view>> lines_;
  int line_index_ = 0;
  size_t token_index_ = 0;
};

class BvhReader {
 public:
  BvhReader(std::string file, std::string_view contents) : file_(std::move(file)), tokens_(contents) {}

  BvhMotion Read() {
    ReadHierarchy();
    ReadMotion();
    return std::move(motion_);
  }

 private:
  // A joint whose '}' has not been read yet.
  struct OpenJoint {
    int joint = 0;
    int open_line = 0;
    bool has_offset = false;
    bool has_channels = false;
  };

  [[noreturn]] void Fail(int line, const std::string& what) const {
    throw InputError(file_ + ":" + std::to_string(line) + ": " + what);
  }

  std::string Found(const std::optional<std::string_view>& token) const {
    return token ? "found " + Quote(*token) : "found end of file";
  }

  // Reads the next token and fails unless it is `keyword` (case-insensitive); returns its line.
  int Expect(std::string_view keyword, const std::string& context) {
    int line = 0;
    const std::optional<std::string_view> token = tokens_.Next(&line);
    if (!token || !EqualsIgnoringCase(*token, keyword)) {
      Fail(line, "expected '" + std::string(keyword) + "' " + context + ", " + Found(token));
    }
    return line;
  }

  // Three numbers on the rest of the OFFSET line at `line`.
  Eigen::Vector3d ReadOffset(int line, const std::string& owner) {
    const std::vector<std::string_view> values = tokens_.RestOfLine();
    if (values.size() != 3) {
      Fail(line, "OFFSET of " + owner + " has " + std::to_string(values.size()) +
                     " values, expected 3 numbers");
    }
    Eigen::Vector3d offset;
    for (int axis = 0; axis < 3; ++axis) {
      const NumberStatus status = ParseDouble(values[axis], &offset[axis]);
      if (status == NumberStatus::kNotNumber) {
        Fail(line, "OFFSET of " + owner + ": " + Quote(values[axis]) + " is not a number");
      }
      if (status == NumberStatus::kNotFinite) {
        Fail(line, "OFFSET of " + owner + ": " + Quote(values[axis]) + " is not a finite number");
      }
    }
    return offset;
  }

  // The channel list on the rest of the CHANNELS line at `line`.
  std::vector<BvhChannel> ReadChannels(int line, const std::string& owner) {
    const std::vector<std::string_view> tokens = tokens_.RestOfLine();
    int count = 0;
    if (tokens.empty() || !ParseCount(tokens[0], &count)) {
      Fail(line, "CHANNELS of " + owner + ": expected a channel count (a whole number >= 0), " +
                     Found(tokens.empty() ? std::nullopt : std::optional<std::string_view>(tokens[0])));
    }
    const int num_names = static_cast<int>(tokens.size()) - 1;
    if (num_names != count) {
      Fail(line, "CHANNELS of " + owner + " says " + std::to_string(count) + " but names " +
                     std::to_string(num_names) + " channels");
    }
    std::vector<BvhChannel> channels;
    for (int i = 1; i <= count; ++i) {
      const std::optional<BvhChannel> channel = ChannelFromName(tokens[i]);
      if (!channel) {
        Fail(line, "unknown channel " + Quote(tokens[i]) + " in " + owner +
                       " (expected Xposition, Yposition, Zposition, Xrotation, Yrotation or Zrotation)");
      }
      if (std::find(channels.begin(), channels.end(), *channel) != channels.end()) {
        Fail(line, "channel " + Quote(tokens[i]) + " appears twice in " + owner);
      }
      channels.push_back(*channel);
    }
    return channels;
  }

  // The name after ROOT or JOINT (one token; a '{' on the same line opens the block).
  void StartJoint(int line, int parent, std::vector<OpenJoint>* open) {
    std::vector<std::string_view> rest = tokens_.RestOfLine();
    const bool brace_on_line = !rest.empty() && rest.back() == "{";
    if (brace_on_line) rest.pop_back();
    const char* keyword = parent < 0 ? "ROOT" : "JOINT";
    if (rest.size() != 1) {
      Fail(line, std::string("expected one joint name after ") + keyword + ", found " +
                     std::to_string(rest.size()) + " words");
    }
    const std::string name(rest[0]);
    if (name == "{" || name == "}") Fail(line, std::string("expected a joint name after ") + keyword);
    const auto [first, inserted] = name_lines_.emplace(name, line);
    if (!inserted) {
      Fail(line, "joint name " + Quote(name) + " used twice (first at line " +
                     std::to_string(first->second) + ")");
    }
    if (!brace_on_line) Expect("{", "after " + std::string(keyword) + " " + name);

    BvhJoint joint;
    joint.name = name;
    joint.parent = parent;
    motion_.joints.push_back(std::move(joint));
    open->push_back({static_cast<int>(motion_.joints.size()) - 1, line, false, false});
  }

  // "End Site { OFFSET x y z }" after the "End" token at `line`.
  void ReadEndSite(int line, BvhJoint* joint) {
    const std::string owner = "the End Site of joint '" + joint->name + "'";
    std::vector<std::string_view> rest = tokens_.RestOfLine();
    const bool brace_on_line = !rest.empty() && rest.back() == "{";
    if (brace_on_line) rest.pop_back();
    if (rest.size() != 1 || !EqualsIgnoringCase(rest[0], "Site")) {
      Fail(line, "expected 'End Site' in joint '" + joint->name + "'");
    }
    if (joint->has_end_site) Fail(line, "joint '" + joint->name + "' has a second End Site");
    if (!brace_on_line) Expect("{", "after End Site");
    const int offset_line = Expect("OFFSET", "in " + owner);
    joint->end_site_offset = ReadOffset(offset_line, owner);
    joint->has_end_site = true;
    Expect("}", "closing " + owner);
  }

  void ReadHierarchy() {
    int line = 0;
    std::optional<std::string_view> token = tokens_.Next(&line);
    if (!token || !EqualsIgnoringCase(*token, "HIERARCHY")) {
      Fail(line, "expected 'HIERARCHY' at the start of a BVH file, " + Found(token));
    }
    std::vector<OpenJoint> open;
    while (true) {
      token = tokens_.Next(&line);
      if (open.empty()) {
        // Between root blocks: another ROOT or the MOTION section.
        if (!token) Fail(line, "expected 'MOTION' after the hierarchy, found end of file");
        if (EqualsIgnoringCase(*token, "ROOT")) {
          StartJoint(line, -1, &open);
        } else if (EqualsIgnoringCase(*token, "MOTION")) {
          if (motion_.joints.empty()) Fail(line, "expected 'ROOT' before 'MOTION'");
          if (!tokens_.RestOfLine().empty()) Fail(line, "expected nothing after 'MOTION' on its line");
          return;
        } else if (*token == "}") {
          Fail(line, "unbalanced '}': no joint is open");
        } else {
          Fail(line, "expected 'ROOT' or 'MOTION', " + Found(token));
        }
        continue;
      }
      OpenJoint& current = open.back();
      BvhJoint& joint = motion_.joints[current.joint];
      const std::string owner = "joint '" + joint.name + "'";
      if (!token) {
        Fail(line, "unbalanced braces: end of file inside " + owner + " (opened at line " +
                       std::to_string(current.open_line) + "), expected '}'");
      }
      if (EqualsIgnoringCase(*token, "OFFSET")) {
        if (current.has_offset) Fail(line, owner + " has a second OFFSET");
        joint.offset = ReadOffset(line, owner);
        current.has_offset = true;
      } else if (EqualsIgnoringCase(*token, "CHANNELS")) {
        if (current.has_channels) Fail(line, owner + " has a second CHANNELS line");
        joint.channels = ReadChannels(line, owner);
        current.has_channels = true;
      } else if (EqualsIgnoringCase(*token, "JOINT")) {
        StartJoint(line, current.joint, &open);
      } else if (EqualsIgnoringCase(*token, "End")) {
        ReadEndSite(line, &joint);
      } else if (*token == "}") {
        if (!current.has_offset) Fail(line, owner + " has no OFFSET");
        open.pop_back();
      } else if (EqualsIgnoringCase(*token, "MOTION") || EqualsIgnoringCase(*token, "ROOT")) {
        Fail(line, "unbalanced braces: expected '}' closing " + owner + " (opened at line " +
                       std::to_string(current.open_line) + "), " + Found(token));
      } else {
        Fail(line, "expected OFFSET, CHANNELS, JOINT, End Site or '}' in " + owner + ", " + Found(token));
      }
    }
  }

  // Index of the next line (from `line_index`) that has tokens, or NumLines().
  int NextNonEmptyLine(int line_index) const {
    while (line_index < tokens_.NumLines() && tokens_.Line(line_index).empty()) ++line_index;
    return line_index;
  }

  void ReadMotion() {
    const int num_channels = motion_.NumChannels();
    // "Frames: N"
    int line_index = NextNonEmptyLine(tokens_.NextLineIndex());
    if (line_index >= tokens_.NumLines()) Fail(tokens_.NumLines(), "expected 'Frames: <count>', found end of file");
    const std::vector<std::string_view>* tokens = &tokens_.Line(line_index);
    const int frames_line = line_index + 1;
    int num_frames = 0;
    if (tokens->size() != 2 || !EqualsIgnoringCase((*tokens)[0], "Frames:") ||
        !ParseCount((*tokens)[1], &num_frames)) {
      Fail(frames_line, "expected 'Frames: <count>' (a whole number >= 0) after MOTION");
    }
    // "Frame Time: seconds"
    line_index = NextNonEmptyLine(line_index + 1);
    if (line_index >= tokens_.NumLines()) Fail(tokens_.NumLines(), "expected 'Frame Time: <seconds>', found end of file");
    tokens = &tokens_.Line(line_index);
    if (tokens->size() != 3 || !EqualsIgnoringCase((*tokens)[0], "Frame") ||
        !EqualsIgnoringCase((*tokens)[1], "Time:")) {
      Fail(line_index + 1, "expected 'Frame Time: <seconds>' after 'Frames:'");
    }
    if (ParseDouble((*tokens)[2], &motion_.frame_time_s) != NumberStatus::kOk || motion_.frame_time_s <= 0) {
      Fail(line_index + 1, "Frame Time must be a positive number of seconds, found " + Quote((*tokens)[2]));
    }

    // Frame lines: every following line with tokens is one frame. Count them before allocating
    // so that a wrong "Frames:" fails cleanly.
    std::vector<int> frame_lines;
    for (line_index = NextNonEmptyLine(line_index + 1); line_index < tokens_.NumLines();
         line_index = NextNonEmptyLine(line_index + 1)) {
      if (num_channels == 0) {
        Fail(line_index + 1, "expected no frame values: the hierarchy has no channels");
      }
      if (static_cast<int>(frame_lines.size()) == num_frames) {
        Fail(line_index + 1, "more frame lines than the " + std::to_string(num_frames) +
                                 " that 'Frames:' (line " + std::to_string(frames_line) + ") declares");
      }
      frame_lines.push_back(line_index);
    }
    if (num_channels > 0 && static_cast<int>(frame_lines.size()) < num_frames) {
      Fail(frames_line, "'Frames: " + std::to_string(num_frames) + "' but the file has only " +
                            std::to_string(frame_lines.size()) + " frame lines (ending at line " +
                            std::to_string(tokens_.NumLines()) + ")");
    }

    motion_.values.resize(num_frames, num_channels);
    for (int frame = 0; frame < static_cast<int>(frame_lines.size()); ++frame) {
      const std::vector<std::string_view>& values = tokens_.Line(frame_lines[frame]);
      const int line = frame_lines[frame] + 1;
      if (static_cast<int>(values.size()) != num_channels) {
        Fail(line, "frame " + std::to_string(frame) + " has " + std::to_string(values.size()) +
                       " values, expected " + std::to_string(num_channels) + " (the channels of the hierarchy)");
      }
      for (int channel = 0; channel < num_channels; ++channel) {
        const NumberStatus status = ParseDouble(values[channel], &motion_.values(frame, channel));
        if (status != NumberStatus::kOk) {
          Fail(line, "value " + std::to_string(channel + 1) + " of frame " + std::to_string(frame) +
                         " is " + Quote(values[channel]) +
                         (status == NumberStatus::kNotNumber ? ", expected a number" : ", expected a finite number"));
        }
      }
    }
  }

  std::string file_;
  BvhTokens tokens_;
  BvhMotion motion_;
  // Line of each joint name, for the message about a repeated one.
  std::map<std::string, int> name_lines_;
};

// ---------------------------------------------------------------------------------------------
// Rotations.

// Axes of the joint's rotation channels, in file order.
std::vector<int> RotationAxes(const BvhJoint& joint) {
  std::vector<int> axes;
  for (BvhChannel channel : joint.channels) {
    if (IsRotationChannel(channel)) axes.push_back(ChannelAxis(channel));
  }
  return axes;
}

Eigen::Matrix3d AxisRotation(int axis, double angle_rad) {
  return Eigen::AngleAxisd(angle_rad, Eigen::Vector3d::Unit(axis)).toRotationMatrix();
}

// Angles (radians) with R = R_i(a0) * R_j(a1) * R_k(a2) for the Tait-Bryan order (i, j, k).
// The middle angle comes from a well-conditioned atan2, the last from row i, and the first from
// what is left after removing the other two, so the angles reproduce R to rounding even at
// gimbal lock (where the split between the first and last angle is arbitrary).
Eigen::Vector3d TaitBryanAngles(const Eigen::Matrix3d& rotation, int i, int j, int k) {
  const double sign = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0;  // +1 for the cyclic orders XYZ, YZX, ZXY
  Eigen::Vector3d angles;
  angles[1] = std::atan2(sign * rotation(i, k), std::hypot(rotation(i, i), rotation(i, j)));
  angles[2] = std::atan2(-sign * rotation(i, j), rotation(i, i));
  const Eigen::Matrix3d first =
      rotation * AxisRotation(k, angles[2]).transpose() * AxisRotation(j, angles[1]).transpose();
  angles[0] = std::atan2(sign * first(k, j), first(j, j));
  return angles;
}

// `angle_deg` plus the multiple of 360 that brings it nearest to `reference_deg`.
double NearestEquivalent(double angle_deg, double reference_deg) {
  return reference_deg + std::remainder(angle_deg - reference_deg, 360.0);
}

void CheckFrameAndJoint(const BvhMotion& motion, int frame, int joint, const char* function) {
  if (joint < 0 || joint >= static_cast<int>(motion.joints.size())) {
    throw std::invalid_argument(std::string(function) + ": joint " + std::to_string(joint) +
                                " out of range (the motion has " + std::to_string(motion.joints.size()) + ")");
  }
  if (frame < 0 || frame >= motion.NumFrames()) {
    throw std::invalid_argument(std::string(function) + ": frame " + std::to_string(frame) +
                                " out of range (the motion has " + std::to_string(motion.NumFrames()) + ")");
  }
  if (motion.values.cols() != motion.NumChannels()) {
    throw std::invalid_argument(std::string(function) + ": values has " + std::to_string(motion.values.cols()) +
                                " columns, the joints have " + std::to_string(motion.NumChannels()) + " channels");
  }
}

// The structure the kinematics rely on (cheaper than CheckBvhMotion, which also scans values).
void CheckTree(const BvhMotion& motion, const char* function) {
  for (int joint = 0; joint < static_cast<int>(motion.joints.size()); ++joint) {
    const int parent = motion.joints[joint].parent;
    if (parent < -1 || parent >= joint) {
      throw std::invalid_argument(std::string(function) + ": joint " + std::to_string(joint) +
                                  " has parent " + std::to_string(parent) + ", expected -1 or an earlier joint");
    }
  }
}

// First channel column of every joint.
std::vector<int> ChannelOffsets(const BvhMotion& motion) {
  std::vector<int> offsets(motion.joints.size());
  int offset = 0;
  for (size_t joint = 0; joint < motion.joints.size(); ++joint) {
    offsets[joint] = offset;
    offset += static_cast<int>(motion.joints[joint].channels.size());
  }
  return offsets;
}

// ---------------------------------------------------------------------------------------------
// Writing.

void AppendIndent(int depth, std::string* out) { out->append(static_cast<size_t>(depth), '\t'); }

void AppendVector(const Eigen::Vector3d& vector, std::string* out) {
  for (int axis = 0; axis < 3; ++axis) {
    out->push_back(' ');
    AppendNumber(vector[axis], out);
  }
}

}  // namespace

const char* BvhChannelName(BvhChannel channel) {
  switch (channel) {
    case BvhChannel::kXposition: return "Xposition";
    case BvhChannel::kYposition: return "Yposition";
    case BvhChannel::kZposition: return "Zposition";
    case BvhChannel::kXrotation: return "Xrotation";
    case BvhChannel::kYrotation: return "Yrotation";
    case BvhChannel::kZrotation: return "Zrotation";
  }
  return "unknown";
}

bool IsRotationChannel(BvhChannel channel) {
  return channel == BvhChannel::kXrotation || channel == BvhChannel::kYrotation ||
         channel == BvhChannel::kZrotation;
}

int ChannelAxis(BvhChannel channel) {
  switch (channel) {
    case BvhChannel::kXposition:
    case BvhChannel::kXrotation: return 0;
    case BvhChannel::kYposition:
    case BvhChannel::kYrotation: return 1;
    case BvhChannel::kZposition:
    case BvhChannel::kZrotation: return 2;
  }
  return 0;
}

int BvhMotion::NumChannels() const {
  int count = 0;
  for (const BvhJoint& joint : joints) count += static_cast<int>(joint.channels.size());
  return count;
}

std::optional<int> BvhMotion::FindJoint(const std::string& name) const {
  for (size_t joint = 0; joint < joints.size(); ++joint) {
    if (joints[joint].name == name) return static_cast<int>(joint);
  }
  return std::nullopt;
}

int BvhMotion::ChannelOffset(int joint) const {
  if (joint < 0 || joint >= static_cast<int>(joints.size())) {
    throw std::invalid_argument("BvhMotion::ChannelOffset: joint " + std::to_string(joint) + " out of range");
  }
  int offset = 0;
  for (int before = 0; before < joint; ++before) offset += static_cast<int>(joints[before].channels.size());
  return offset;
}

void CheckBvhMotion(const BvhMotion& motion) {
  const auto fail = [](const std::string& what) { throw std::invalid_argument("BvhMotion: " + what); };
  if (!(std::isfinite(motion.frame_time_s) && motion.frame_time_s > 0)) {
    fail("frame_time_s must be positive and finite");
  }
  std::map<std::string, int> names;
  for (int index = 0; index < static_cast<int>(motion.joints.size()); ++index) {
    const BvhJoint& joint = motion.joints[index];
    const std::string where = "joint " + std::to_string(index) + " ('" + joint.name + "')";
    if (joint.name.empty() || joint.name == "{" || joint.name == "}" ||
        std::any_of(joint.name.begin(), joint.name.end(), [](char c) { return IsSpace(c) || c == '\n'; })) {
      fail(where + ": a name must be one word (no whitespace, not a brace)");
    }
    if (!names.emplace(joint.name, index).second) fail(where + ": name used twice");
    if (joint.parent < -1 || joint.parent >= index) fail(where + ": parent must be -1 or an earlier joint");
    if (!joint.offset.allFinite() || !joint.end_site_offset.allFinite()) fail(where + ": offsets must be finite");
    for (size_t a = 0; a < joint.channels.size(); ++a) {
      for (size_t b = a + 1; b < joint.channels.size(); ++b) {
        if (joint.channels[a] == joint.channels[b]) fail(where + ": channel repeated");
      }
    }
  }
  if (motion.values.cols() != motion.NumChannels()) {
    fail("values has " + std::to_string(motion.values.cols()) + " columns, the joints have " +
         std::to_string(motion.NumChannels()) + " channels");
  }
  if (!motion.values.allFinite()) fail("values must be finite");
}

BvhMotion ReadBvh(const std::filesystem::path& path) {
  const std::string contents = ReadFileToString(path);
  return BvhReader(path.string(), contents).Read();
}

std::string BvhToString(const BvhMotion& motion) {
  CheckBvhMotion(motion);
  const int num_joints = static_cast<int>(motion.joints.size());
  std::vector<std::vector<int>> children(num_joints);
  std::vector<int> roots;
  for (int joint = 0; joint < num_joints; ++joint) {
    const int parent = motion.joints[joint].parent;
    (parent < 0 ? roots : children[parent]).push_back(joint);
  }

  // Hierarchy, depth-first; `order` records the joints in the order they are written.
  std::string out = "HIERARCHY\n";
  std::vector<int> order;
  order.reserve(num_joints);
  // (joint, depth) pairs still to open; a negative joint closes the block of joint -1 - entry.
  std::vector<std::pair<int, int>> stack;
  for (auto root = roots.rbegin(); root != roots.rend(); ++root) stack.emplace_back(*root, 0);
  while (!stack.empty()) {
    const auto [entry, depth] = stack.back();
    stack.pop_back();
    if (entry < 0) {
      const BvhJoint& joint = motion.joints[-1 - entry];
      if (joint.has_end_site) {
        AppendIndent(depth + 1, &out);
        out += "End Site\n";
        AppendIndent(depth + 1, &out);
        out += "{\n";
        AppendIndent(depth + 2, &out);
        out += "OFFSET";
        AppendVector(joint.end_site_offset, &out);
        out += "\n";
        AppendIndent(depth + 1, &out);
        out += "}\n";
      }
      AppendIndent(depth, &out);
      out += "}\n";
      continue;
    }
    const BvhJoint& joint = motion.joints[entry];
    order.push_back(entry);
    AppendIndent(depth, &out);
    out += (joint.parent < 0 ? "ROOT " : "JOINT ") + joint.name + "\n";
    AppendIndent(depth, &out);
    out += "{\n";
    AppendIndent(depth + 1, &out);
    out += "OFFSET";
    AppendVector(joint.offset, &out);
    out += "\n";
    AppendIndent(depth + 1, &out);
    out += "CHANNELS " + std::to_string(joint.channels.size());
    for (BvhChannel channel : joint.channels) {
      out += " ";
      out += BvhChannelName(channel);
    }
    out += "\n";
    stack.emplace_back(-1 - entry, depth);
    const std::vector<int>& kids = children[entry];
    for (auto child = kids.rbegin(); child != kids.rend(); ++child) stack.emplace_back(*child, depth + 1);
  }

  // Motion, with the columns in the written joint order.
  out += "MOTION\nFrames: " + std::to_string(motion.NumFrames()) + "\nFrame Time: ";
  AppendNumber(motion.frame_time_s, &out);
  out += "\n";
  const std::vector<int> offsets = ChannelOffsets(motion);
  std::vector<int> columns;
  columns.reserve(motion.values.cols());
  for (int joint : order) {
    for (size_t channel = 0; channel < motion.joints[joint].channels.size(); ++channel) {
      columns.push_back(offsets[joint] + static_cast<int>(channel));
    }
  }
  for (int frame = 0; frame < motion.NumFrames(); ++frame) {
    for (size_t i = 0; i < columns.size(); ++i) {
      if (i > 0) out += ' ';
      AppendNumber(motion.values(frame, columns[i]), &out);
    }
    out += '\n';
  }
  return out;
}

void WriteBvh(const BvhMotion& motion, const std::filesystem::path& path) {
  WriteFileAtomically(path, BvhToString(motion));
}

Eigen::Matrix3d JointRotation(const BvhMotion& motion, int frame, int joint) {
  CheckFrameAndJoint(motion, frame, joint, "JointRotation");
  const BvhJoint& bvh_joint = motion.joints[joint];
  const int offset = motion.ChannelOffset(joint);
  Eigen::Matrix3d parent_from_joint = Eigen::Matrix3d::Identity();
  for (size_t channel = 0; channel < bvh_joint.channels.size(); ++channel) {
    if (!IsRotationChannel(bvh_joint.channels[channel])) continue;
    const double angle_deg = motion.values(frame, offset + static_cast<int>(channel));
    parent_from_joint = parent_from_joint *
                        AxisRotation(ChannelAxis(bvh_joint.channels[channel]), angle_deg * kRadiansPerDegree);
  }
  return parent_from_joint;
}

Eigen::Vector3d JointTranslation(const BvhMotion& motion, int frame, int joint) {
  CheckFrameAndJoint(motion, frame, joint, "JointTranslation");
  const BvhJoint& bvh_joint = motion.joints[joint];
  const int offset = motion.ChannelOffset(joint);
  Eigen::Vector3d translation = bvh_joint.offset;
  for (size_t channel = 0; channel < bvh_joint.channels.size(); ++channel) {
    if (IsRotationChannel(bvh_joint.channels[channel])) continue;
    translation[ChannelAxis(bvh_joint.channels[channel])] += motion.values(frame, offset + static_cast<int>(channel));
  }
  return translation;
}

void SetJointRotation(BvhMotion* motion, int frame, int joint, const Eigen::Matrix3d& parent_from_joint) {
  CheckFrameAndJoint(*motion, frame, joint, "SetJointRotation");
  const BvhJoint& bvh_joint = motion->joints[joint];
  const std::vector<int> axes = RotationAxes(bvh_joint);
  if (axes.empty()) return;
  // Columns of the rotation channels, in file order.
  std::vector<int> columns;
  const int offset = motion->ChannelOffset(joint);
  for (size_t channel = 0; channel < bvh_joint.channels.size(); ++channel) {
    if (IsRotationChannel(bvh_joint.channels[channel])) columns.push_back(offset + static_cast<int>(channel));
  }

  // Complete a partial order with the missing axes so that the decomposition is Tait-Bryan.
  std::vector<int> order = axes;
  for (int axis = 0; axis < 3; ++axis) {
    if (std::find(order.begin(), order.end(), axis) == order.end()) order.push_back(axis);
  }
  const Eigen::Vector3d angles_deg = TaitBryanAngles(parent_from_joint, order[0], order[1], order[2]) * kDegreesPerRadian;

  // The two branches (a, b, c) and (a + 180, 180 - b, c + 180); the second needs all three
  // channels. Each angle moves by whole turns to the nearest of the current values.
  std::vector<Eigen::Vector3d> candidates = {angles_deg};
  if (axes.size() == 3) {
    candidates.emplace_back(angles_deg[0] + 180.0, 180.0 - angles_deg[1], angles_deg[2] + 180.0);
  }
  const int num_angles = static_cast<int>(axes.size());
  Eigen::Vector3d best = Eigen::Vector3d::Zero();
  double best_distance = INFINITY;
  for (const Eigen::Vector3d& candidate : candidates) {
    Eigen::Vector3d unwrapped;
    double distance = 0;
    for (int i = 0; i < num_angles; ++i) {
      const double reference_deg = motion->values(frame, columns[i]);
      unwrapped[i] = NearestEquivalent(candidate[i], reference_deg);
      distance += (unwrapped[i] - reference_deg) * (unwrapped[i] - reference_deg);
    }
    if (distance < best_distance) {
      best_distance = distance;
      best = unwrapped;
    }
  }
  for (int i = 0; i < num_angles; ++i) motion->values(frame, columns[i]) = best[i];
}

std::vector<RigidTransformd> GlobalJointTransforms(const BvhMotion& motion, int frame) {
  CheckTree(motion, "GlobalJointTransforms");
  std::vector<RigidTransformd> world_from_joint(motion.joints.size());
  for (int joint = 0; joint < static_cast<int>(motion.joints.size()); ++joint) {
    const RigidTransformd parent_from_joint(Eigen::Quaterniond(JointRotation(motion, frame, joint)).normalized(),
                                            JointTranslation(motion, frame, joint));
    const int parent = motion.joints[joint].parent;
    world_from_joint[joint] = parent < 0 ? parent_from_joint : world_from_joint[parent] * parent_from_joint;
  }
  return world_from_joint;
}

std::vector<Eigen::Vector3d> GlobalJointPositions(const BvhMotion& motion, int frame) {
  CheckTree(motion, "GlobalJointPositions");
  const int num_joints = static_cast<int>(motion.joints.size());
  // world_from_joint as rotation matrix and translation, composed down the tree.
  std::vector<Eigen::Matrix3d> world_from_joint_rotation(num_joints);
  std::vector<Eigen::Vector3d> joint_in_world(num_joints);
  for (int joint = 0; joint < num_joints; ++joint) {
    const Eigen::Matrix3d rotation = JointRotation(motion, frame, joint);
    const Eigen::Vector3d translation = JointTranslation(motion, frame, joint);
    const int parent = motion.joints[joint].parent;
    if (parent < 0) {
      world_from_joint_rotation[joint] = rotation;
      joint_in_world[joint] = translation;
    } else {
      world_from_joint_rotation[joint] = world_from_joint_rotation[parent] * rotation;
      joint_in_world[joint] = joint_in_world[parent] + world_from_joint_rotation[parent] * translation;
    }
  }
  return joint_in_world;
}

double FrameRateHz(const BvhMotion& motion) {
  if (!(std::isfinite(motion.frame_time_s) && motion.frame_time_s > 0)) {
    throw std::invalid_argument("FrameRateHz: frame_time_s must be positive and finite");
  }
  const double rate_hz = 1.0 / motion.frame_time_s;
  const double whole_hz = std::round(rate_hz);
  if (whole_hz >= 1 && std::abs(rate_hz - whole_hz) <= 1e-4 * rate_hz) return whole_hz;
  return rate_hz;
}

BvhMotion ResampleBvh(const BvhMotion& motion, double target_fps) {
  if (!(std::isfinite(target_fps) && target_fps > 0)) {
    throw std::invalid_argument("ResampleBvh: target_fps must be positive and finite, got " +
                                std::to_string(target_fps));
  }
  CheckBvhMotion(motion);
  const double source_fps = FrameRateHz(motion);
  const int num_source_frames = motion.NumFrames();
  // Source frame positions are exact multiples where the rates divide; the tolerance only
  // absorbs the rounding of k * source_fps / target_fps.
  constexpr double kFrameTolerance = 1e-9;

  BvhMotion resampled;
  resampled.joints = motion.joints;
  resampled.frame_time_s = 1.0 / target_fps;
  const int num_target_frames =
      num_source_frames == 0
          ? 0
          : static_cast<int>(std::floor((num_source_frames - 1) * target_fps / source_fps + kFrameTolerance)) + 1;
  resampled.values.resize(num_target_frames, motion.values.cols());

  const std::vector<int> offsets = ChannelOffsets(motion);
  for (int frame = 0; frame < num_target_frames; ++frame) {
    // Position of the target frame on the source timeline, in source frames.
    const double source_position = frame * source_fps / target_fps;
    int before = static_cast<int>(std::floor(source_position + kFrameTolerance));
    double fraction = source_position - before;
    if (fraction < kFrameTolerance) fraction = 0;
    if (before >= num_source_frames - 1) {
      before = num_source_frames - 1;
      fraction = 0;
    }
    if (fraction == 0) {
      resampled.values.row(frame) = motion.values.row(before);
      continue;
    }
    // Positions linearly; rotation channels start as the earlier frame's angles, the reference
    // that SetJointRotation unwraps the slerped rotation towards.
    const int after = before + 1;
    resampled.values.row(frame) = (1 - fraction) * motion.values.row(before) + fraction * motion.values.row(after);
    for (int joint = 0; joint < static_cast<int>(motion.joints.size()); ++joint) {
      const std::vector<BvhChannel>& channels = motion.joints[joint].channels;
      bool has_rotation = false;
      for (size_t channel = 0; channel < channels.size(); ++channel) {
        if (!IsRotationChannel(channels[channel])) continue;
        has_rotation = true;
        const int column = offsets[joint] + static_cast<int>(channel);
        resampled.values(frame, column) = motion.values(before, column);
      }
      if (!has_rotation) continue;
      const Eigen::Quaterniond rotation_before(JointRotation(motion, before, joint));
      const Eigen::Quaterniond rotation_after(JointRotation(motion, after, joint));
      SetJointRotation(&resampled, frame, joint,
                       rotation_before.slerp(fraction, rotation_after).toRotationMatrix());
    }
  }
  return resampled;
}

}  // namespace mocap
