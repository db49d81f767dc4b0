// BVH (Biovision hierarchy) motion files: reading, writing, local and world joint transforms,
// and resampling to another frame rate.
//
// Conventions, as in the files the CMU database and most tools write:
// - Lengths (OFFSET, position channels, GlobalJointPositions) stay in the file's units; the CMU
//   files use 1/0.45 inch (0.056444 m). Rotation channels are in degrees.
// - A joint's rotation channels compose in the order the file lists them, as intrinsic
//   rotations: "Zrotation Yrotation Xrotation" gives parent_from_joint rotation Rz * Ry * Rx.
// - A point in a joint's frame maps into its parent's frame as
//   p_in_parent = JointTranslation + JointRotation * p_in_joint,
//   where JointTranslation is the OFFSET plus the joint's position channels (zero if absent).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/rigid_transform.h"

namespace mocap {

// One animated degree of freedom of a joint, named as in the file.
enum class BvhChannel { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };

// The channel's name as a BVH file writes it ("Xposition", ..., "Zrotation").
const char* BvhChannelName(BvhChannel channel);

// True for Xrotation, Yrotation and Zrotation.
bool IsRotationChannel(BvhChannel channel);

// The axis (0 = x, 1 = y, 2 = z) a channel translates along or rotates about.
int ChannelAxis(BvhChannel channel);

// A joint of the hierarchy (ROOT or JOINT block).
struct BvhJoint {
  // The name after ROOT or JOINT; unique within a motion.
  std::string name;
  // Index of the parent joint in BvhMotion::joints, -1 for a root; always less than the
  // joint's own index.
  int parent = -1;
  // OFFSET: the joint's origin in its parent's frame (for a root, in the world), file units.
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  // CHANNELS in file order (any subset, any order, each channel at most once); may be empty.
  std::vector<BvhChannel> channels;
  // True when the joint has an "End Site" block (a leaf's tip).
  bool has_end_site = false;
  // The End Site's OFFSET in this joint's frame, file units; zero when has_end_site is false.
  Eigen::Vector3d end_site_offset = Eigen::Vector3d::Zero();
};

// A whole BVH file: the hierarchy and one row of channel values per frame.
struct BvhMotion {
  // Joints in file (depth-first) order; parents come before their children.
  std::vector<BvhJoint> joints;
  // Seconds between frames ("Frame Time:"), > 0.
  double frame_time_s = 1.0 / 120.0;
  // Frames x NumChannels(): every joint's channels in joint order, then file order within a
  // joint. Positions in file units, rotations in degrees.
  Eigen::MatrixXd values;

  // Number of frames (rows of values).
  int NumFrames() const { return static_cast<int>(values.rows()); }
  // Channels of all joints together (the columns values must have).
  int NumChannels() const;
  // Index of the joint with this name, or nullopt.
  std::optional<int> FindJoint(const std::string& name) const;
  // Column of values where `joint`'s first channel is (the channels of the joints before it).
  int ChannelOffset(int joint) const;
};

// Throws std::invalid_argument when the motion breaks the rules above: a parent index not
// before its joint, a repeated channel or joint name, values with the wrong number of columns
// or non-finite entries, a frame time that is not positive and finite.
void CheckBvhMotion(const BvhMotion& motion);

// Reads a BVH file: any channel order and subset per joint, End Site blocks, several roots,
// LF or CRLF line endings, tabs or spaces, scientific notation; keywords and channel names are
// matched case-insensitively. Throws InputError "<file>:<line>: <what was expected>" for a
// malformed file (missing HIERARCHY or MOTION, unbalanced braces, unknown channel, CHANNELS
// count that does not match the names, repeated joint name, frame lines with the wrong number
// of values or values that are not finite numbers, fewer or more frame lines than "Frames:",
// frame time <= 0).
BvhMotion ReadBvh(const std::filesystem::path& path);

// The motion as BVH text: tab indentation, numbers in shortest round-trip form (so reading the
// text back gives exactly the same values). Joints are written depth-first with children in
// index order; for a motion whose joints are already depth-first (as ReadBvh returns them)
// the joint order is kept. Throws std::invalid_argument when CheckBvhMotion fails.
std::string BvhToString(const BvhMotion& motion);

// Writes BvhToString(motion) atomically (temporary file, then rename). Throws InputError when
// the file cannot be written, std::invalid_argument when CheckBvhMotion fails.
void WriteBvh(const BvhMotion& motion, const std::filesystem::path& path);

// parent_from_joint rotation of `joint` at `frame`: its rotation channels composed in file
// order as intrinsic rotations (identity for a joint without rotation channels).
Eigen::Matrix3d JointRotation(const BvhMotion& motion, int frame, int joint);

// parent_from_joint translation of `joint` at `frame` in file units: its OFFSET plus its
// position channels (missing axes count as 0).
Eigen::Vector3d JointTranslation(const BvhMotion& motion, int frame, int joint);

// Writes the rotation channels of `joint` at `frame` so that JointRotation returns
// `parent_from_joint` (Euler decomposition in the joint's channel order, exact up to rounding
// for all six orders including gimbal lock). Of the equivalent angle triples (two branches,
// each angle modulo 360 degrees) it writes the one nearest to the angles the frame holds, so
// copying the previous frame first keeps the curves continuous. With fewer than three rotation
// channels the rotation components they cannot express are dropped. Position channels are left
// as they are.
void SetJointRotation(BvhMotion* motion, int frame, int joint, const Eigen::Matrix3d& parent_from_joint);

// world_from_joint of every joint at `frame` (translations in file units).
std::vector<RigidTransformd> GlobalJointTransforms(const BvhMotion& motion, int frame);

// World positions of every joint's origin at `frame`, in file units.
std::vector<Eigen::Vector3d> GlobalJointPositions(const BvhMotion& motion, int frame);

// Frames per second of the motion: 1 / frame_time_s, rounded to the nearest whole number when
// it is within 1e-4 relative of one (files write 1/120 s as ".0083333").
double FrameRateHz(const BvhMotion& motion);

// The motion at `target_fps` frames per second over the same duration: frame k is at time
// k / target_fps, from 0 up to the last source frame's time (the source timeline uses
// FrameRateHz). Position channels are interpolated linearly; each joint's rotation is
// interpolated by quaternion slerp and decomposed back into its channel order (nearest to the
// earlier source frame's angles, so no wrap artefacts). Where a target time falls on a source
// frame (120 to 30 or 60 fps) that frame is copied exactly. The result's frame_time_s is
// 1 / target_fps. Throws std::invalid_argument when target_fps is not positive and finite.
BvhMotion ResampleBvh(const BvhMotion& motion, double target_fps);

}  // namespace mocap
