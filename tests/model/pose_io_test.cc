#include "model/pose_io.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/file_util.h"
#include "tests/scratch_folder.h"
#include "tests/model/test_models.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;

TEST(PoseIoTest, FrameRoundTripsAndJointsAreBoneHeads) {
  const BodyModel& model = testing::SmallBody();
  std::mt19937 random(12);
  FramePose frame{12, 0.2, testing::RandomShape(model, &random), testing::RandomPose(model, &random)};
  const testing::ScratchFolder folder;
  const fs::path path = folder / "000012.json";
  WriteFramePose(model, frame, path);
  const FramePose loaded = ReadFramePose(model, path);
  EXPECT_EQ(loaded.frame, 12);
  EXPECT_EQ(loaded.time_s, 0.2);
  // JSON numbers are written with round-trip precision.
  EXPECT_EQ(loaded.shape.bone_lengths_m, frame.shape.bone_lengths_m);
  EXPECT_EQ(loaded.shape.shape, frame.shape.shape);
  EXPECT_EQ(loaded.pose.root_translation_m, frame.pose.root_translation_m);
  EXPECT_EQ(loaded.pose.bone_rotations_rad, frame.pose.bone_rotations_rad);

  const nlohmann::json json = nlohmann::json::parse(ReadFileToString(path));
  const Eigen::Matrix3Xd joints = JointPositions(model, frame.shape, frame.pose);
  const int hips = model.Tree().Root();
  EXPECT_EQ(json["joints"]["Hips"][2].get<double>(), joints(2, hips));
  // The root head sits at the root translation.
  EXPECT_LT((joints.col(hips) - frame.pose.root_translation_m).norm(), 1e-15);
  EXPECT_FALSE(json["joint_rotations"].contains("Hips"));
}

TEST(PoseIoTest, BadFramesNameFileAndKey) {
  const BodyModel& model = testing::SmallBody();
  const testing::ScratchFolder folder;
  const fs::path path = folder / "bad.json";
  WriteFileAtomically(path, R"({"joint_rotations": {"Tail": [0, 0, 0]}})");
  EXPECT_THROW(ReadFramePose(model, path), InputError);
  WriteFileAtomically(path, R"({"shape": [1, 2]})");
  try {
    ReadFramePose(model, path);
    FAIL();
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), ::testing::HasSubstr("bad.json: shape: expected 10 shape scores"));
  }
  WriteFileAtomically(path, R"({"root": {"translation": [0, 0]}})");
  EXPECT_THROW(ReadFramePose(model, path), InputError);
}

}  // namespace
}  // namespace mocap
