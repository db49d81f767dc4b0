#include "tracking/refine_track.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "capture/sequence.h"
#include "core/config.h"
#include "core/error.h"
#include "core/file_util.h"
#include "model/pose_io.h"
#include "model/retarget.h"
#include "tests/scratch_folder.h"
#include "tests/tracking/physics_test_body.h"
#include "tracking/export_track.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;
using testing::DefaultModel;
using testing::FreeRig;
using testing::kSource;

constexpr double kFps = 30;
constexpr int kFrames = 24;
constexpr int kLostFrame = 14;

// Mean |third difference| of the joint centres over runs of consecutive posed frames, per s³.
double Jitter(const ExportTrack& track) {
  double sum = 0;
  int count = 0;
  for (size_t t = 3; t < track.frames.size(); ++t) {
    bool run = true;
    for (size_t k = t - 3; k <= t; ++k) run = run && track.frames[k].has_pose && track.frames[k].status == "ok";
    if (!run || track.frames[t].frame != track.frames[t - 3].frame + 3) continue;
    const Eigen::Matrix3Xd third = track.frames[t].joints_m - 3 * track.frames[t - 1].joints_m +
                                   3 * track.frames[t - 2].joints_m - track.frames[t - 3].joints_m;
    sum += third.colwise().norm().mean() * kFps * kFps * kFps;
    ++count;
  }
  return count > 0 ? sum / count : 0;
}

// A track folder as the tracker writes one: a noisy walk, frame kLostFrame lost.
fs::path WriteNoisyWalkTrack(const fs::path& folder) {
  const BodyModel& model = DefaultModel();
  const BodyShape shape = BodyShape::Mean(model);
  const RetargetedClip clip = RetargetClipFile((kSource / "data" / "motion" / "cmu" / "12_03_walk.bvh").string(), model, shape, kFps);
  fs::create_directories(folder / "poses");
  std::mt19937 random(3);
  std::normal_distribution<double> rotation(0, 0.03), translation(0, 0.005);
  for (int f = 0; f < kFrames; ++f) {
    Eigen::VectorXd q = FreeRig().FromPose(clip.poses[10 + f]);
    for (Eigen::Index i = 0; i < q.size(); ++i) q[i] += i < 3 ? translation(random) : rotation(random);
    nlohmann::json json = FramePoseJson(model, FramePose{f, f / kFps, shape, FreeRig().ToPose(q)});
    json["fit"] = {{"status", f == kLostFrame ? "lost" : "ok"}, {"cost", 1.5}, {"silhouette_iou", {0.9, 0.8}}};
    WriteFileAtomically(folder / "poses" / FrameFileName(f, "json"), json.dump(1) + "\n");
  }
  WriteFileAtomically(folder / "summary.json", nlohmann::json{{"fps", kFps}, {"frames", kFrames}}.dump(1) + "\n");
  return folder;
}

// `mocap refine`: every frame comes out; the ok frames refined (smoother, marked, with contacts
// and their fit kept), the lost one as it was; the summary keeps the input's and records every
// physics setting.
TEST(RefineTrackTest, RefinesEveryOkRunAndCopiesTheRest) {
  const testing::ScratchFolder root;
  const fs::path input = WriteNoisyWalkTrack(root / "track"), output = root / "refined";
  const PhysicsOptions options = ReadPhysicsOptions(kSource / "configs" / "physics.json");
  const RefineTrackStats stats = RefineTrack(DefaultModel(), FreeRig(), input, output, options, Eigen::Vector3d::UnitZ());
  EXPECT_EQ(stats.frames, kFrames);
  EXPECT_EQ(stats.refined, kFrames - 1);

  for (int f = 0; f < kFrames; ++f) {
    SCOPED_TRACE(f);
    const fs::path name = FrameFileName(f, "json");
    const nlohmann::json before = ReadJsonFile(input / "poses" / name), after = ReadJsonFile(output / "poses" / name);
    if (f == kLostFrame) {
      EXPECT_EQ(after, before);
      continue;
    }
    EXPECT_TRUE(after.value("refined", false));
    EXPECT_EQ(after.at("fit"), before.at("fit"));
    EXPECT_EQ(after.at("frame"), before.at("frame"));
    EXPECT_NE(after.at("joints"), before.at("joints"));
    // Contacts need a frame either side within the run.
    const bool inner = f != 0 && f != kLostFrame - 1 && f != kLostFrame + 1 && f != kFrames - 1;
    if (inner) {
      EXPECT_TRUE(after.contains("contacts"));
    }
  }
  const double jitter_before = Jitter(ReadExportTrack(DefaultModel(), input));
  const double jitter_after = Jitter(ReadExportTrack(DefaultModel(), output));
  std::printf("noisy walk track: jitter %.0f -> %.0f m/s3 refined\n", jitter_before, jitter_after);
  EXPECT_LT(jitter_after, 0.6 * jitter_before);

  const nlohmann::json summary = ReadJsonFile(output / "summary.json");
  EXPECT_EQ(summary.at("frames"), kFrames);
  const nlohmann::json& refinement = summary.at("physics_refinement");
  EXPECT_EQ(refinement.at("frames_refined"), kFrames - 1);
  EXPECT_EQ(refinement.at("settings"), PhysicsOptionsJson(options));
  EXPECT_EQ(refinement.at("lag_frames"), options.refine.window_frames - 1);
}

TEST(RefineTrackTest, BadInputNamesTheFile) {
  const testing::ScratchFolder root;
  const fs::path input = WriteNoisyWalkTrack(root / "track");
  PhysicsOptions options = ReadPhysicsOptions(kSource / "configs" / "physics.json");
  const auto message_of = [&](const PhysicsOptions& physics) -> std::string {
    try {
      RefineTrack(DefaultModel(), FreeRig(), input, root / "refined", physics, Eigen::Vector3d::UnitZ());
    } catch (const InputError& error) {
      return error.what();
    }
    return "";
  };
  PhysicsOptions off = options;
  off.refine.window_frames = 0;
  EXPECT_NE(message_of(off).find("window_frames"), std::string::npos);
  const fs::path broken = input / "poses" / FrameFileName(5, "json");
  std::ofstream(broken) << "{\"frame\": 5, \"pose\": ";
  EXPECT_NE(message_of(options).find(broken.filename().string()), std::string::npos) << message_of(options);
  EXPECT_FALSE(fs::exists(root / "refined" / "summary.json"));
}

}  // namespace
}  // namespace mocap
