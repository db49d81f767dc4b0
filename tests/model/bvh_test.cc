#include "model/bvh.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>
#include <set>
#include <stdexcept>

#include "core/error.h"
#include "core/file_util.h"
#include "model/joint_names.h"
#include "tests/model/test_models.h"
#include "tests/scratch_folder.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

const fs::path kCmuDir = fs::path(MOCAP_SOURCE_DIR "/data/motion/cmu");
const fs::path kWalk = kCmuDir / "12_03_walk.bvh";
const fs::path kStartWalkStop = kCmuDir / "131_01_start_walk_stop.bvh";
const fs::path kStartHopStop = kCmuDir / "131_03_start_hop_stop.bvh";

constexpr double kRadiansPerDegree = M_PI / 180.0;

// `text` written to a file `name` and read back.
BvhMotion ReadText(const std::string& name, const std::string& text) {
  const testing::ScratchFolder folder("text");
  const fs::path path = folder / name;
  WriteFileAtomically(path, text);
  return ReadBvh(path);
}

Eigen::Matrix3d Rotation(int axis, double angle_deg) {
  return Eigen::AngleAxisd(angle_deg * kRadiansPerDegree, Eigen::Vector3d::Unit(axis)).toRotationMatrix();
}

// A motion of one root joint with the given rotation channels and one frame of zeros.
BvhMotion OneJoint(const std::vector<BvhChannel>& channels) {
  BvhMotion motion;
  BvhJoint joint;
  joint.name = "Root";
  joint.channels = channels;
  motion.joints.push_back(joint);
  motion.values = Eigen::MatrixXd::Zero(1, static_cast<int>(channels.size()));
  return motion;
}

// Largest |a - b| / max(1, |a|) over the entries.
double MaxRelativeDifference(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return ((a - b).array().abs() / a.array().abs().max(1.0)).maxCoeff();
}

void ExpectSameHierarchy(const BvhMotion& a, const BvhMotion& b) {
  ASSERT_EQ(a.joints.size(), b.joints.size());
  for (size_t joint = 0; joint < a.joints.size(); ++joint) {
    SCOPED_TRACE(a.joints[joint].name);
    EXPECT_EQ(a.joints[joint].name, b.joints[joint].name);
    EXPECT_EQ(a.joints[joint].parent, b.joints[joint].parent);
    EXPECT_EQ(a.joints[joint].offset, b.joints[joint].offset);
    EXPECT_EQ(a.joints[joint].channels, b.joints[joint].channels);
    EXPECT_EQ(a.joints[joint].has_end_site, b.joints[joint].has_end_site);
    EXPECT_EQ(a.joints[joint].end_site_offset, b.joints[joint].end_site_offset);
  }
}

// Name of each joint's parent ("" for the root), by joint name.
std::map<std::string, std::string> ParentNames(const BvhMotion& motion) {
  std::map<std::string, std::string> parents;
  for (const BvhJoint& joint : motion.joints) {
    parents[joint.name] = joint.parent < 0 ? "" : motion.joints[joint.parent].name;
  }
  return parents;
}

const std::vector<std::vector<BvhChannel>>& AllRotationOrders() {
  using C = BvhChannel;
  static const std::vector<std::vector<BvhChannel>> orders = {
      {C::kXrotation, C::kYrotation, C::kZrotation}, {C::kXrotation, C::kZrotation, C::kYrotation},
      {C::kYrotation, C::kXrotation, C::kZrotation}, {C::kYrotation, C::kZrotation, C::kXrotation},
      {C::kZrotation, C::kXrotation, C::kYrotation}, {C::kZrotation, C::kYrotation, C::kXrotation}};
  return orders;
}

// ---------------------------------------------------------------------------------------------
// The CMU files.

TEST(BvhTest, ReadsCmuMotionBuilderFile) {
  const BvhMotion motion = ReadBvh(kWalk);
  EXPECT_EQ(motion.NumFrames(), 566);
  EXPECT_NEAR(motion.frame_time_s, 1.0 / 120.0, 1e-6);
  EXPECT_EQ(FrameRateHz(motion), 120.0);
  ASSERT_EQ(motion.joints.size(), 31u);
  EXPECT_EQ(motion.NumChannels(), 6 + 30 * 3);
  EXPECT_EQ(motion.values.cols(), 96);
  EXPECT_EQ(motion.joints[0].name, "Hips");
  EXPECT_EQ(motion.joints[0].parent, -1);
  const std::vector<BvhChannel> root_channels = {BvhChannel::kXposition, BvhChannel::kYposition,
                                                 BvhChannel::kZposition, BvhChannel::kZrotation,
                                                 BvhChannel::kYrotation, BvhChannel::kXrotation};
  EXPECT_EQ(motion.joints[0].channels, root_channels);
  const int left_up_leg = motion.FindJoint("LeftUpLeg").value();
  EXPECT_EQ(motion.joints[left_up_leg].parent, motion.FindJoint("LHipJoint").value());
  EXPECT_NEAR(motion.joints[left_up_leg].offset.x(), 2.10660, 1e-12);
  EXPECT_NEAR(motion.joints[left_up_leg].offset.y(), -1.59283, 1e-12);
  EXPECT_EQ(motion.ChannelOffset(left_up_leg), 6 + 3);
  EXPECT_FALSE(motion.FindJoint("LeftHip").has_value());
  int num_end_sites = 0;
  for (const BvhJoint& joint : motion.joints) num_end_sites += joint.has_end_site;
  EXPECT_EQ(num_end_sites, 7);  // toes, head, finger tips and thumbs
  EXPECT_TRUE(motion.joints[motion.FindJoint("LeftHandIndex1").value()].has_end_site);
  EXPECT_TRUE(motion.values.allFinite());
}

TEST(BvhTest, ReadsCmu3dsMaxFilesWithMixedLineEndingsAndChannelOrders) {
  const BvhMotion walk = ReadBvh(kStartWalkStop);
  const BvhMotion hop = ReadBvh(kStartHopStop);
  EXPECT_EQ(walk.NumFrames(), 994);
  EXPECT_EQ(hop.NumFrames(), 1102);
  EXPECT_NEAR(walk.frame_time_s, 1.0 / 120.0, 1e-6);
  EXPECT_NEAR(hop.frame_time_s, 1.0 / 120.0, 1e-6);
  ASSERT_EQ(walk.joints.size(), 31u);
  ExpectSameHierarchy(walk, hop);
  // The arm joints of these files rotate in Z X Y order, the rest in Z Y X.
  const std::vector<BvhChannel> zxy = {BvhChannel::kZrotation, BvhChannel::kXrotation, BvhChannel::kYrotation};
  const std::vector<BvhChannel> zyx = {BvhChannel::kZrotation, BvhChannel::kYrotation, BvhChannel::kXrotation};
  EXPECT_EQ(walk.joints[walk.FindJoint("LeftElbow").value()].channels, zxy);
  EXPECT_EQ(walk.joints[walk.FindJoint("LeftCollar").value()].channels, zyx);
  // The first value of the first frame line ("5.2300 16.9002 -33.8986 ...").
  EXPECT_EQ(walk.values(0, 0), 5.23);
  EXPECT_EQ(walk.values(0, 2), -33.8986);
}

TEST(BvhTest, WriteThenReadGivesTheSameMotion) {
  const testing::ScratchFolder folder;
  for (const fs::path& path : {kWalk, kStartWalkStop, kStartHopStop}) {
    SCOPED_TRACE(path.filename().string());
    const BvhMotion motion = ReadBvh(path);
    const fs::path copy = folder / ("copy_" + path.filename().string());
    WriteBvh(motion, copy);
    const BvhMotion read_back = ReadBvh(copy);
    ExpectSameHierarchy(motion, read_back);
    EXPECT_EQ(read_back.frame_time_s, motion.frame_time_s);
    ASSERT_EQ(read_back.values.rows(), motion.values.rows());
    ASSERT_EQ(read_back.values.cols(), motion.values.cols());
    EXPECT_LE(MaxRelativeDifference(motion.values, read_back.values), 1e-9);
    // Shortest round-trip numbers make the copy exact, and writing it again gives the same text.
    EXPECT_EQ(read_back.values, motion.values);
    EXPECT_EQ(BvhToString(read_back), ReadFileToString(copy));
  }
  // The written text uses tab indentation like the standard files.
  const std::string text = BvhToString(ReadBvh(kWalk));
  EXPECT_THAT(text, HasSubstr("HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n"
                              "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
                              "\tJOINT LHipJoint\n\t{\n"));
  EXPECT_THAT(text, HasSubstr("\t\t\t\t\t\tEnd Site\n\t\t\t\t\t\t{\n\t\t\t\t\t\t\tOFFSET "));
  EXPECT_THAT(text, HasSubstr("MOTION\nFrames: 566\nFrame Time: 0.0083333\n"));
}

TEST(BvhTest, WriterReordersJointsDepthFirst) {
  // Breadth-first joint order: Root, A, B, A's child. The file is depth-first: Root, A, A1, B.
  BvhMotion motion;
  motion.joints.resize(4);
  const char* names[] = {"Root", "A", "B", "A1"};
  const int parents[] = {-1, 0, 0, 1};
  for (int joint = 0; joint < 4; ++joint) {
    motion.joints[joint].name = names[joint];
    motion.joints[joint].parent = parents[joint];
    motion.joints[joint].offset = Eigen::Vector3d(joint, 0, 0);
    motion.joints[joint].channels = {BvhChannel::kZrotation};
  }
  motion.values = Eigen::MatrixXd(1, 4);
  motion.values << 10, 11, 12, 13;
  const BvhMotion read_back = ReadText("reordered.bvh", BvhToString(motion));
  ASSERT_EQ(read_back.joints.size(), 4u);
  EXPECT_EQ(read_back.joints[2].name, "A1");
  EXPECT_EQ(read_back.joints[2].parent, 1);
  EXPECT_EQ(read_back.joints[3].name, "B");
  EXPECT_EQ(read_back.joints[3].parent, 0);
  EXPECT_EQ(read_back.values(0, 2), 13);
  EXPECT_EQ(read_back.values(0, 3), 12);
  EXPECT_EQ(read_back.joints[2].offset.x(), 3);
}

TEST(BvhTest, GlobalPositionsKeepBoneLengths) {
  const BvhMotion motion = ReadBvh(kStartWalkStop);
  double worst_m = 0;
  for (int frame = 0; frame < motion.NumFrames(); frame += 7) {
    const std::vector<Eigen::Vector3d> positions = GlobalJointPositions(motion, frame);
    const std::vector<RigidTransformd> world_from_joint = GlobalJointTransforms(motion, frame);
    ASSERT_EQ(positions.size(), motion.joints.size());
    // The root sits at its position channels (the CMU roots have OFFSET 0 0 0).
    EXPECT_LT((positions[0] - motion.values.row(frame).head<3>().transpose()).norm(), 1e-12);
    for (size_t joint = 1; joint < motion.joints.size(); ++joint) {
      const int parent = motion.joints[joint].parent;
      worst_m = std::max(worst_m, std::abs((positions[joint] - positions[parent]).norm() -
                                           motion.joints[joint].offset.norm()));
      EXPECT_LT((world_from_joint[joint].translation - positions[joint]).norm(), 1e-9);
    }
  }
  EXPECT_LT(worst_m, 1e-9);
}

// ---------------------------------------------------------------------------------------------
// Channel orders and rotations.

// A small file in unusual but valid form: CRLF line endings, spaces and tabs, channel orders
// other than Z Y X, a root with rotation before position channels, a joint with position
// channels, a joint without channels, End Sites, scientific notation.
constexpr char kOrdersBvh[] =
    "HIERARCHY\r\n"
    "ROOT Root\r\n"
    "{\r\n"
    "  OFFSET 1 2 3\r\n"
    "  CHANNELS 6 Xrotation Yrotation Zrotation Zposition Xposition Yposition\r\n"
    "\tJOINT Child\r\n"
    "\t{\r\n"
    "\t\tOFFSET 0 10 0\r\n"
    "\t\tCHANNELS 4 Yrotation Xposition Xrotation Zrotation\r\n"
    "\t\tJOINT Fixed\r\n"
    "\t\t{\r\n"
    "\t\t\tOFFSET 0 0 5\r\n"
    "\t\t\tCHANNELS 0\r\n"
    "\t\t\tEnd Site\r\n"
    "\t\t\t{\r\n"
    "\t\t\t\tOFFSET 0 0 1.5e0\r\n"
    "\t\t\t}\r\n"
    "\t\t}\r\n"
    "\t}\r\n"
    "}\r\n"
    "MOTION\r\n"
    "Frames:   2\r\n"
    "Frame Time:\t0.04\r\n"
    "30 -45 60 7 8 9   20 0.5 -30 1.5E+2\r\n"
    "  -1e1 2.5e-1 +3 0 0 0 0 0 0 0   \r\n";

TEST(BvhTest, RotationsComposeInFileOrder) {
  const BvhMotion motion = ReadText("orders.bvh", kOrdersBvh);
  ASSERT_EQ(motion.joints.size(), 3u);
  EXPECT_EQ(motion.NumFrames(), 2);
  EXPECT_EQ(motion.frame_time_s, 0.04);
  EXPECT_EQ(FrameRateHz(motion), 25.0);
  EXPECT_EQ(motion.joints[2].channels.size(), 0u);
  EXPECT_EQ(motion.ChannelOffset(2), 10);
  EXPECT_EQ(motion.joints[2].end_site_offset, Eigen::Vector3d(0, 0, 1.5));
  EXPECT_EQ(motion.values(0, 9), 150);
  EXPECT_EQ(motion.values(1, 0), -10);
  EXPECT_EQ(motion.values(1, 2), 3);

  // Root: Xrotation Yrotation Zrotation -> Rx * Ry * Rz; position channels in Z X Y order.
  const Eigen::Matrix3d root_expected = Rotation(0, 30) * Rotation(1, -45) * Rotation(2, 60);
  EXPECT_LT((JointRotation(motion, 0, 0) - root_expected).norm(), 1e-14);
  EXPECT_LT((JointTranslation(motion, 0, 0) - Eigen::Vector3d(1 + 8, 2 + 9, 3 + 7)).norm(), 1e-14);
  // Child: Yrotation (Xposition) Xrotation Zrotation -> Ry * Rx * Rz, and the offset moves by x.
  const Eigen::Matrix3d child_expected = Rotation(1, 20) * Rotation(0, -30) * Rotation(2, 150);
  EXPECT_LT((JointRotation(motion, 0, 1) - child_expected).norm(), 1e-14);
  EXPECT_LT((JointTranslation(motion, 0, 1) - Eigen::Vector3d(0.5, 10, 0)).norm(), 1e-14);
  // Fixed: no channels, identity rotation and its offset.
  EXPECT_EQ(JointRotation(motion, 0, 2), Eigen::Matrix3d::Identity());
  EXPECT_EQ(JointTranslation(motion, 0, 2), Eigen::Vector3d(0, 0, 5));
  // The product is not the reversed (extrinsic) one.
  EXPECT_GT((JointRotation(motion, 0, 0) - Rotation(2, 60) * Rotation(1, -45) * Rotation(0, 30)).norm(), 0.1);

  // World positions: p_parent = translation + R * p_child down the chain.
  const std::vector<Eigen::Vector3d> positions = GlobalJointPositions(motion, 0);
  const Eigen::Vector3d root_in_world(9, 11, 10);
  const Eigen::Vector3d child_in_world = root_in_world + root_expected * Eigen::Vector3d(0.5, 10, 0);
  const Eigen::Vector3d fixed_in_world = child_in_world + root_expected * child_expected * Eigen::Vector3d(0, 0, 5);
  EXPECT_LT((positions[0] - root_in_world).norm(), 1e-13);
  EXPECT_LT((positions[1] - child_in_world).norm(), 1e-13);
  EXPECT_LT((positions[2] - fixed_in_world).norm(), 1e-13);

  // The channel orders survive writing.
  const BvhMotion read_back = ReadText("orders_copy.bvh", BvhToString(motion));
  ExpectSameHierarchy(motion, read_back);
  EXPECT_EQ(read_back.values, motion.values);
}

TEST(BvhTest, SetJointRotationInvertsJointRotationForAllOrders) {
  std::mt19937 random(7);
  std::uniform_real_distribution<double> outer_deg(-180, 180);
  std::uniform_real_distribution<double> middle_deg(-89, 89);
  std::uniform_real_distribution<double> sign(-1, 1);
  for (const std::vector<BvhChannel>& order : AllRotationOrders()) {
    SCOPED_TRACE(std::string(BvhChannelName(order[0])) + " " + BvhChannelName(order[1]) + " " +
                 BvhChannelName(order[2]));
    BvhMotion motion = OneJoint(order);
    for (int trial = 0; trial < 300; ++trial) {
      Eigen::Vector3d angles_deg(outer_deg(random), middle_deg(random), outer_deg(random));
      // Every third trial at or within 1e-7 degrees of gimbal lock (middle angle +-90).
      if (trial % 3 == 0) angles_deg[1] = (sign(random) < 0 ? -90 : 90) - (trial % 2) * 1e-7 * sign(random);
      motion.values.row(0) = angles_deg.transpose();
      const Eigen::Matrix3d rotation = JointRotation(motion, 0, 0);

      // From a frame of zeros: any equivalent angles, the same rotation to rounding.
      motion.values.setZero();
      SetJointRotation(&motion, 0, 0, rotation);
      EXPECT_LT((JointRotation(motion, 0, 0) - rotation).norm(), 1e-13);
      EXPECT_LE(motion.values.cwiseAbs().maxCoeff(), 180.0 + 1e-9);

      // Away from gimbal lock the angles nearest to a reference near the originals are the
      // originals, whole turns included.
      if (trial % 3 != 0) {
        const Eigen::Vector3d turns_deg(360, -720, 0);
        motion.values.row(0) = (angles_deg + turns_deg + Eigen::Vector3d(5, -5, 5)).transpose();
        SetJointRotation(&motion, 0, 0, rotation);
        EXPECT_LT((motion.values.row(0).transpose() - (angles_deg + turns_deg)).norm(), 1e-8);
      }
    }
  }
}

TEST(BvhTest, SetJointRotationWithFewerChannels) {
  // One channel: the angle of a rotation about that axis.
  BvhMotion one = OneJoint({BvhChannel::kYrotation});
  SetJointRotation(&one, 0, 0, Rotation(1, -123));
  EXPECT_NEAR(one.values(0, 0), -123, 1e-12);
  // Two channels: exact for rotations the two can express.
  BvhMotion two = OneJoint({BvhChannel::kZrotation, BvhChannel::kXrotation});
  SetJointRotation(&two, 0, 0, Rotation(2, 40) * Rotation(0, -70));
  EXPECT_NEAR(two.values(0, 0), 40, 1e-12);
  EXPECT_NEAR(two.values(0, 1), -70, 1e-12);
  // Position channels stay as they are.
  BvhMotion mixed = OneJoint({BvhChannel::kXposition, BvhChannel::kXrotation});
  mixed.values(0, 0) = 4;
  SetJointRotation(&mixed, 0, 0, Rotation(0, 15));
  EXPECT_EQ(mixed.values(0, 0), 4);
  EXPECT_NEAR(mixed.values(0, 1), 15, 1e-12);
  EXPECT_THROW(SetJointRotation(&mixed, 1, 0, Rotation(0, 15)), std::invalid_argument);
  EXPECT_THROW(JointRotation(mixed, 0, 1), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// Resampling.

TEST(BvhTest, ResamplingToADivisorOfTheRatePicksFrames) {
  const BvhMotion motion = ReadBvh(kWalk);
  for (const int step : {4, 2}) {
    SCOPED_TRACE(step);
    const double target_fps = 120.0 / step;
    const BvhMotion resampled = ResampleBvh(motion, target_fps);
    // 566 frames span 565 / 120 s; 30 fps gives frames 0..141 (t = 4.7 s), 60 fps 0..282.
    EXPECT_EQ(resampled.NumFrames(), 565 / step + 1);
    EXPECT_EQ(resampled.frame_time_s, 1.0 / target_fps);
    ExpectSameHierarchy(motion, resampled);
    for (int frame = 0; frame < resampled.NumFrames(); ++frame) {
      ASSERT_EQ(resampled.values.row(frame), motion.values.row(step * frame)) << "frame " << frame;
    }
  }
}

TEST(BvhTest, ResamplingTo50FpsInterpolates) {
  const BvhMotion motion = ReadBvh(kStartHopStop);
  const BvhMotion resampled = ResampleBvh(motion, 50);
  // 1102 frames span 1101 / 120 = 9.175 s: frames 0..458 at 50 fps (t = 9.16 s).
  EXPECT_EQ(resampled.NumFrames(), 459);
  EXPECT_EQ(resampled.frame_time_s, 0.02);
  // Frame 1 (t = 0.02 s) is source frame 2.4: root position 0.6 * frame 2 + 0.4 * frame 3.
  for (int axis = 0; axis < 3; ++axis) {
    EXPECT_NEAR(resampled.values(1, axis), 0.6 * motion.values(2, axis) + 0.4 * motion.values(3, axis), 1e-12);
  }
  // Frame 5 (t = 0.1 s) is source frame 12 exactly.
  EXPECT_EQ(resampled.values.row(5), motion.values.row(12));
  // Every frame's rotations are the slerp of the neighbouring source frames' rotations, and
  // where a joint's angles move little between those frames (most of the clip; near gimbal lock
  // the CMU hand angles jump by up to 180 degrees a frame), the angles stay within a degree of
  // the linear interpolation of the source angles: no jumps by whole turns.
  double worst_rotation = 0;
  double worst_smooth_deg = 0;
  int num_smooth = 0;
  for (int frame = 0; frame < resampled.NumFrames(); ++frame) {
    const double source_position = frame * 120.0 / 50.0;
    const int before = std::min(static_cast<int>(source_position + 1e-9), motion.NumFrames() - 1);
    const int after = std::min(before + 1, motion.NumFrames() - 1);
    const double fraction = std::max(0.0, source_position - before);
    for (int joint = 0; joint < static_cast<int>(motion.joints.size()); ++joint) {
      const Eigen::Quaterniond rotation_before(JointRotation(motion, before, joint));
      const Eigen::Quaterniond rotation_after(JointRotation(motion, after, joint));
      const Eigen::Matrix3d expected = rotation_before.slerp(fraction, rotation_after).toRotationMatrix();
      worst_rotation = std::max(worst_rotation, (JointRotation(resampled, frame, joint) - expected).norm());

      const int offset = motion.ChannelOffset(joint);
      const int num_channels = static_cast<int>(motion.joints[joint].channels.size());
      const Eigen::RowVectorXd angles_before = motion.values.row(before).segment(offset, num_channels);
      const Eigen::RowVectorXd angles_after = motion.values.row(after).segment(offset, num_channels);
      if (joint == 0 || (angles_after - angles_before).cwiseAbs().maxCoeff() > 10) continue;
      ++num_smooth;
      const Eigen::RowVectorXd linear = (1 - fraction) * angles_before + fraction * angles_after;
      worst_smooth_deg = std::max(
          worst_smooth_deg, (resampled.values.row(frame).segment(offset, num_channels) - linear).cwiseAbs().maxCoeff());
    }
  }
  EXPECT_LT(worst_rotation, 1e-12);
  EXPECT_GT(num_smooth, 459 * 30 * 9 / 10);
  EXPECT_LT(worst_smooth_deg, 1.0);
}

TEST(BvhTest, ResamplingInterpolatesAcrossTheAngleWrap) {
  // Y goes from 170 to -170 degrees: 20 degrees the short way through 180, where interpolating
  // the angles would pass through 0.
  BvhMotion motion = OneJoint({BvhChannel::kXposition, BvhChannel::kZrotation, BvhChannel::kYrotation,
                               BvhChannel::kXrotation});
  motion.frame_time_s = 0.1;
  motion.values = Eigen::MatrixXd(2, 4);
  motion.values << 0, 0, 170, 0,  //
      1, 0, -170, 0;
  const BvhMotion resampled = ResampleBvh(motion, 20);
  ASSERT_EQ(resampled.NumFrames(), 3);
  EXPECT_NEAR(resampled.values(1, 0), 0.5, 1e-15);
  EXPECT_NEAR(resampled.values(1, 2), 180, 1e-9);
  EXPECT_NEAR(resampled.values(1, 1), 0, 1e-9);
  EXPECT_NEAR(resampled.values(1, 3), 0, 1e-9);
  EXPECT_EQ(resampled.values.row(2), motion.values.row(1));
}

TEST(BvhTest, ResamplingRejectsBadRates) {
  const BvhMotion motion = OneJoint({BvhChannel::kXrotation});
  EXPECT_THROW(ResampleBvh(motion, 0), std::invalid_argument);
  EXPECT_THROW(ResampleBvh(motion, -30), std::invalid_argument);
  EXPECT_THROW(ResampleBvh(motion, std::nan("")), std::invalid_argument);
  EXPECT_EQ(ResampleBvh(motion, 7).NumFrames(), 1);
}

// ---------------------------------------------------------------------------------------------
// Joint names.

TEST(BvhTest, DetectsAndMapsCmuNamings) {
  const std::vector<std::string>& names = CmuMotionBuilderNames();
  ASSERT_EQ(names.size(), 31u);
  const std::set<std::string> expected_names(names.begin(), names.end());
  // The project's skeleton: the same bones with the same parents as the synthetic body.
  const KinematicTree& tree = testing::SmallBody().Tree();
  std::map<std::string, std::string> skeleton_parents;
  for (int bone = 0; bone < tree.NumBones(); ++bone) {
    skeleton_parents[tree.Name(bone)] = tree.Parent(bone) < 0 ? "" : tree.Name(tree.Parent(bone));
  }
  EXPECT_EQ(std::set<std::string>(tree.Names().begin(), tree.Names().end()), expected_names);

  const std::pair<fs::path, JointNaming> files[] = {{kWalk, JointNaming::kCmuMotionBuilder},
                                                    {kStartWalkStop, JointNaming::kCmu3dsMax},
                                                    {kStartHopStop, JointNaming::kCmu3dsMax}};
  for (const auto& [path, naming] : files) {
    SCOPED_TRACE(path.filename().string());
    BvhMotion motion = ReadBvh(path);
    EXPECT_EQ(DetectJointNaming(motion), naming);
    const std::vector<std::string> unmapped = RenameJointsToCmuMotionBuilder(naming, &motion);
    EXPECT_TRUE(unmapped.empty()) << ::testing::PrintToString(unmapped);
    std::set<std::string> renamed;
    for (const BvhJoint& joint : motion.joints) renamed.insert(joint.name);
    EXPECT_EQ(renamed, expected_names);
    // Mapped by anatomy: every joint's parent is its bone's parent in the skeleton.
    EXPECT_EQ(ParentNames(motion), skeleton_parents);
  }

  // The names shared by both namings mean different joints.
  EXPECT_EQ(ToCmuMotionBuilderName(JointNaming::kCmu3dsMax, "LeftShoulder"), "LeftArm");
  EXPECT_EQ(ToCmuMotionBuilderName(JointNaming::kCmuMotionBuilder, "LeftShoulder"), "LeftShoulder");
  EXPECT_EQ(ToCmuMotionBuilderName(JointNaming::kCmu3dsMax, "Neck"), "Neck1");
  EXPECT_EQ(ToCmuMotionBuilderName(JointNaming::kCmu3dsMax, "lowerneck"), "Neck");
  EXPECT_EQ(ToCmuMotionBuilderName(JointNaming::kCmuMotionBuilder, "LeftHandIndex1"), "LeftHandFinger1");
  EXPECT_EQ(ToCmuMotionBuilderName(JointNaming::kCmu3dsMax, "LeftHandIndex1"), std::nullopt);
  EXPECT_EQ(ToCmuMotionBuilderName(JointNaming::kUnknown, "Hips"), std::nullopt);
  EXPECT_EQ(ToCmuMotionBuilderName(JointNaming::kCmu3dsMax, "lefthip"), std::nullopt);
}

TEST(BvhTest, RenamingReportsUnmappedJoints) {
  // An extra joint is reported and keeps its name.
  BvhMotion motion = ReadBvh(kStartWalkStop);
  BvhJoint extra;
  extra.name = "LeftHandIndex2";
  extra.parent = motion.FindJoint("LFingers").value();
  motion.joints.push_back(extra);
  EXPECT_EQ(RenameJointsToCmuMotionBuilder(JointNaming::kCmu3dsMax, &motion),
            std::vector<std::string>{"LeftHandIndex2"});
  EXPECT_EQ(motion.joints.back().name, "LeftHandIndex2");
  EXPECT_TRUE(motion.FindJoint("LeftHandFinger1").has_value());

  // Names that would collide: both finger spellings in one file keep theirs, and the one that
  // would have been renamed is reported.
  BvhMotion both;
  for (const char* name : {"Hips", "LeftHandIndex1", "LeftHandFinger1", "Tail"}) {
    BvhJoint joint;
    joint.name = name;
    joint.parent = both.joints.empty() ? -1 : 0;
    both.joints.push_back(joint);
  }
  EXPECT_EQ(RenameJointsToCmuMotionBuilder(JointNaming::kCmuMotionBuilder, &both),
            (std::vector<std::string>{"LeftHandIndex1", "Tail"}));
  EXPECT_EQ(both.joints[1].name, "LeftHandIndex1");
  EXPECT_EQ(both.joints[2].name, "LeftHandFinger1");
  CheckBvhMotion(both);

  // Names of neither naming.
  BvhMotion other;
  for (const char* name : {"pelvis", "spine_01", "thigh_l"}) {
    BvhJoint joint;
    joint.name = name;
    joint.parent = other.joints.empty() ? -1 : 0;
    other.joints.push_back(joint);
  }
  EXPECT_EQ(DetectJointNaming(other), JointNaming::kUnknown);
  EXPECT_EQ(RenameJointsToCmuMotionBuilder(JointNaming::kUnknown, &other).size(), 3u);
  EXPECT_EQ(other.joints[0].name, "pelvis");
}

// ---------------------------------------------------------------------------------------------
// Malformed files.

// A valid file; each case below changes one thing. Line numbers are on the right.
const std::vector<std::string> kValidLines = {
    "HIERARCHY",                                                                   // 1
    "ROOT Hips",                                                                   // 2
    "{",                                                                           // 3
    "\tOFFSET 0 0 0",                                                              // 4
    "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation",    // 5
    "\tJOINT Spine",                                                               // 6
    "\t{",                                                                         // 7
    "\t\tOFFSET 0 1 0",                                                            // 8
    "\t\tCHANNELS 3 Zrotation Xrotation Yrotation",                                // 9
    "\t\tEnd Site",                                                                // 10
    "\t\t{",                                                                       // 11
    "\t\t\tOFFSET 0 1 0",                                                          // 12
    "\t\t}",                                                                       // 13
    "\t}",                                                                         // 14
    "}",                                                                           // 15
    "MOTION",                                                                      // 16
    "Frames: 2",                                                                   // 17
    "Frame Time: 0.0083333",                                                       // 18
    "0 1 2 3 4 5 6 7 8",                                                           // 19
    "0 1 2 3 4 5 6 7 8",                                                           // 20
};

// The valid file with line `line` (1-based) replaced; an empty replacement removes the line's
// text but keeps the line, so the numbers of the lines after it stay.
std::string WithLine(int line, const std::string& replacement) {
  std::string text;
  for (int i = 0; i < static_cast<int>(kValidLines.size()); ++i) {
    text += (i + 1 == line ? replacement : kValidLines[i]) + "\n";
  }
  return text;
}

std::string ReadError(const std::string& text) {
  const testing::ScratchFolder folder("text");
  const fs::path path = folder / "bad.bvh";
  WriteFileAtomically(path, text);
  try {
    ReadBvh(path);
  } catch (const InputError& error) {
    return error.what();
  }
  return "no error";
}

TEST(BvhTest, TheValidTemplateReads) {
  const BvhMotion motion = ReadText("valid.bvh", WithLine(0, ""));
  EXPECT_EQ(motion.NumFrames(), 2);
  EXPECT_EQ(motion.values(1, 8), 8);
}

TEST(BvhTest, MalformedFilesNameFileLineAndExpectation) {
  struct Case {
    std::string text;
    std::string message;
  };
  std::string unclosed;  // the file without the line 14 '}' closing Spine
  for (int i = 0; i < static_cast<int>(kValidLines.size()); ++i) {
    if (i + 1 != 14) unclosed += kValidLines[i] + "\n";
  }
  std::string no_motion;  // the hierarchy only
  for (int i = 0; i < 15; ++i) no_motion += kValidLines[i] + "\n";
  const Case cases[] = {
      {WithLine(1, ""), "bad.bvh:2: expected 'HIERARCHY' at the start of a BVH file, found 'ROOT'"},
      {"", "bad.bvh:1: expected 'HIERARCHY' at the start of a BVH file, found end of file"},
      {no_motion, "bad.bvh:15: expected 'MOTION' after the hierarchy, found end of file"},
      {WithLine(16, ""), "bad.bvh:17: expected 'ROOT' or 'MOTION', found 'Frames:'"},
      {unclosed, "bad.bvh:15: unbalanced braces: expected '}' closing joint 'Hips' (opened at line 2), "
                 "found 'MOTION'"},
      {WithLine(16, "}\nMOTION"), "bad.bvh:16: unbalanced '}': no joint is open"},
      {WithLine(9, "CHANNELS 3 Zrotation Wrotation Yrotation"),
       "bad.bvh:9: unknown channel 'Wrotation' in joint 'Spine' (expected Xposition"},
      {WithLine(9, "CHANNELS 3 Zrotation Xrotation"),
       "bad.bvh:9: CHANNELS of joint 'Spine' says 3 but names 2 channels"},
      {WithLine(9, "CHANNELS 2 Zrotation Xrotation Yrotation"),
       "bad.bvh:9: CHANNELS of joint 'Spine' says 2 but names 3 channels"},
      {WithLine(9, "CHANNELS three Zrotation"), "bad.bvh:9: CHANNELS of joint 'Spine': expected a channel count"},
      {WithLine(9, "CHANNELS 2 Zrotation Zrotation"), "bad.bvh:9: channel 'Zrotation' appears twice in joint 'Spine'"},
      {WithLine(20, "0 1 2 3 4 5 6 7"), "bad.bvh:20: frame 1 has 8 values, expected 9 (the channels of the hierarchy)"},
      {WithLine(19, "0 1 2 3 4 5 6 7 8 9"), "bad.bvh:19: frame 0 has 10 values, expected 9"},
      {WithLine(19, "0 1 2 x 4 5 6 7 8"), "bad.bvh:19: value 4 of frame 0 is 'x', expected a number"},
      {WithLine(20, "0 1 2 3 4 5 6 7 8,5"), "bad.bvh:20: value 9 of frame 1 is '8,5', expected a number"},
      {WithLine(20, "0 1 +-2 3 4 5 6 7 8"), "bad.bvh:20: value 3 of frame 1 is '+-2', expected a number"},
      {WithLine(19, "0 1 2 3 nan 5 6 7 8"), "bad.bvh:19: value 5 of frame 0 is 'nan', expected a finite number"},
      {WithLine(19, "0 1 2 3 4 -inf 6 7 8"), "bad.bvh:19: value 6 of frame 0 is '-inf', expected a finite number"},
      {WithLine(19, "0 1 2 3 4 5 6 7 1e999"), "bad.bvh:19: value 9 of frame 0 is '1e999', expected a finite number"},
      {WithLine(17, "Frames: 5"), "bad.bvh:17: 'Frames: 5' but the file has only 2 frame lines"},
      {WithLine(17, "Frames: 1"), "bad.bvh:20: more frame lines than the 1 that 'Frames:' (line 17) declares"},
      {WithLine(17, "Frames: -2"), "bad.bvh:17: expected 'Frames: <count>'"},
      {WithLine(17, "Frame: 2"), "bad.bvh:17: expected 'Frames: <count>'"},
      {WithLine(18, "Frame Time: 0"), "bad.bvh:18: Frame Time must be a positive number of seconds, found '0'"},
      {WithLine(18, "Frame Time: -0.01"), "bad.bvh:18: Frame Time must be a positive number of seconds, found '-0.01'"},
      {WithLine(18, "Frame Time: fast"), "bad.bvh:18: Frame Time must be a positive number of seconds"},
      {WithLine(18, ""), "bad.bvh:19: expected 'Frame Time: <seconds>' after 'Frames:'"},
      {WithLine(6, "\tJOINT Hips"), "bad.bvh:6: joint name 'Hips' used twice (first at line 2)"},
      {WithLine(6, "\tJOINT"), "bad.bvh:6: expected one joint name after JOINT, found 0 words"},
      {WithLine(8, "\t\tOFFSET 0 1"), "bad.bvh:8: OFFSET of joint 'Spine' has 2 values, expected 3 numbers"},
      {WithLine(8, "\t\tOFFSET 0 one 0"), "bad.bvh:8: OFFSET of joint 'Spine': 'one' is not a number"},
      {WithLine(8, ""), "bad.bvh:14: joint 'Spine' has no OFFSET"},
      {WithLine(12, "\t\t\tOFFSET 0 1 inf"), "bad.bvh:12: OFFSET of the End Site of joint 'Spine': 'inf' is not a finite"},
      {WithLine(10, "\t\tEnd Sight"), "bad.bvh:10: expected 'End Site' in joint 'Spine'"},
      {WithLine(7, "\t[") , "bad.bvh:7: expected '{' after JOINT Spine, found '['"},
      {WithLine(9, "\t\tCHANNEL 3 Zrotation Xrotation Yrotation"),
       "bad.bvh:9: expected OFFSET, CHANNELS, JOINT, End Site or '}' in joint 'Spine', found 'CHANNEL'"},
  };
  for (const Case& test_case : cases) {
    EXPECT_THAT(ReadError(test_case.text), HasSubstr(test_case.message));
  }
  // A file that cannot be read names itself too.
  const testing::ScratchFolder folder;
  EXPECT_THROW(
      {
        try {
          ReadBvh(folder / "missing.bvh");
        } catch (const InputError& error) {
          EXPECT_THAT(error.what(), HasSubstr("missing.bvh"));
          throw;
        }
      },
      InputError);
}

TEST(BvhTest, BrokenMotionsAreContractErrors) {
  BvhMotion motion = OneJoint({BvhChannel::kXrotation});
  motion.values = Eigen::MatrixXd::Zero(1, 2);
  EXPECT_THROW(BvhToString(motion), std::invalid_argument);
  motion.values = Eigen::MatrixXd::Zero(1, 1);
  motion.frame_time_s = 0;
  const testing::ScratchFolder folder;
  EXPECT_THROW(WriteBvh(motion, folder / "never.bvh"), std::invalid_argument);
  EXPECT_FALSE(fs::exists(folder / "never.bvh"));
  motion.frame_time_s = 0.01;
  motion.joints[0].parent = 0;
  EXPECT_THROW(CheckBvhMotion(motion), std::invalid_argument);
  motion.joints[0].parent = -1;
  motion.joints[0].name = "two words";
  EXPECT_THROW(CheckBvhMotion(motion), std::invalid_argument);
}

}  // namespace
}  // namespace mocap
