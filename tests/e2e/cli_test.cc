// End-to-end runs of the `mocap` binary as a user would run it.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <string>

#include <gmock/gmock.h>
#include <nlohmann/json.hpp>
#include <gtest/gtest.h>

#include "core/file_util.h"
#include "model/mesh_io.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

struct RunResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr together
};

RunResult RunMocap(const std::string& arguments) {
  const std::string command = std::string(MOCAP_BINARY) + " " + arguments + " 2>&1";
  RunResult result;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return result;
  std::array<char, 4096> buffer;
  while (size_t n = fread(buffer.data(), 1, buffer.size(), pipe)) result.output.append(buffer.data(), n);
  const int status = pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

fs::path TestDir(const std::string& name) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("mocap_e2e_" + name);
  fs::remove_all(dir);
  return dir;
}

TEST(CliTest, HelpListsEveryCommandAndEachHasAnExample) {
  const RunResult help = RunMocap("--help");
  EXPECT_EQ(help.exit_code, 0);
  for (const char* command : {"demo", "synth-model", "model-info", "pose-mesh", "makehuman-pack",
                              "makehuman-subject", "synth-scans", "scan-sheet", "retarget", "learn", "fit-scan",
                              "render", "track", "eval", "export", "overlay", "plot"}) {
    EXPECT_THAT(help.output, HasSubstr(command));
    const RunResult command_help = RunMocap(std::string(command) + " --help");
    EXPECT_EQ(command_help.exit_code, 0) << command;
    EXPECT_THAT(command_help.output, HasSubstr("Example: mocap " + std::string(command))) << command;
  }
  EXPECT_THAT(RunMocap("--version").output, HasSubstr("mocap 0."));
}

TEST(CliTest, DemoWritesAPosedBodyStandingOnTheFloor) {
  const fs::path out = TestDir("demo");
  const RunResult demo = RunMocap("demo --out " + out.string());
  ASSERT_EQ(demo.exit_code, 0) << demo.output;
  for (const char* file : {"rest.ply", "posed.ply", "posed.obj", "pose.json", "model.mbm", "config.json"}) {
    EXPECT_TRUE(fs::exists(out / file)) << file;
  }
  const Mesh posed = ReadMesh(out / "posed.ply");
  const Mesh rest = ReadMesh(out / "rest.ply");
  ASSERT_EQ(posed.vertices.cols(), rest.vertices.cols());
  // The demo pose stands the body up along world z with its feet near z = 0.
  EXPECT_NEAR(posed.vertices.row(2).minCoeff(), 0.0, 0.03);
  EXPECT_GT(posed.vertices.row(2).maxCoeff(), 1.5);
  // The shipped model file it wrote checks out and the mesh can be reposed from the frame JSON.
  EXPECT_EQ(RunMocap("model-info " + (out / "model.mbm").string()).exit_code, 0);
  const RunResult repose = RunMocap("pose-mesh --model " + (out / "model.mbm").string() + " --pose " +
                               (out / "pose.json").string() + " --out " + (out / "again.ply").string());
  ASSERT_EQ(repose.exit_code, 0) << repose.output;
  const Mesh again = ReadMesh(out / "again.ply");
  EXPECT_LT((again.vertices - posed.vertices).cwiseAbs().maxCoeff(), 1e-5);
}

TEST(CliTest, ScanCorpusFromTheShippedAssets) {
  const fs::path dir = TestDir("corpus");
  const std::string corpus = (dir / "corpus").string();
  const RunResult synth = RunMocap("synth-scans --out " + corpus + " --subjects 3 --scans 5 --multi-pose-subjects 1");
  ASSERT_EQ(synth.exit_code, 0) << synth.output;
  EXPECT_THAT(synth.output, HasSubstr("3 subjects, 5 scans (1 subjects with several poses hold 3)"));
  EXPECT_TRUE(fs::exists(dir / "corpus" / "s000" / "p002.ply"));
  // A second run does not overwrite the corpus without --force.
  const RunResult again = RunMocap("synth-scans --out " + corpus + " --subjects 3 --scans 5 --multi-pose-subjects 1");
  EXPECT_EQ(again.exit_code, 2);
  EXPECT_THAT(again.output, HasSubstr("exists already"));
  const RunResult sheet = RunMocap("scan-sheet " + corpus + " --out " + (dir / "sheet.png").string());
  ASSERT_EQ(sheet.exit_code, 0) << sheet.output;
  EXPECT_GT(fs::file_size(dir / "sheet.png"), 10000u);

  // Learning from it (a tiny model) and fitting one of its scans with no landmarks.
  const std::string model = (dir / "model.mbm").string();
  const RunResult learn = RunMocap("learn --corpus " + corpus + " --out " + model + " --components 1 --rounds 1");
  ASSERT_EQ(learn.exit_code, 0) << learn.output;
  EXPECT_THAT(learn.output, HasSubstr("fit-scan on training scans: mean"));
  EXPECT_TRUE(fs::exists(model + ".report.json"));
  const RunResult fit = RunMocap("fit-scan --model " + model + " --scan " + corpus + "/s001/p000.ply --json " +
                                 (dir / "fit.json").string() + " --out " + (dir / "fit.ply").string());
  ASSERT_EQ(fit.exit_code, 0) << fit.output;
  const std::string fit_json = ReadFileToString(dir / "fit.json");
  EXPECT_THAT(fit_json, HasSubstr("\"mean_error_mm\""));
  EXPECT_EQ(ReadMesh(dir / "fit.ply").vertices.cols(), 13380);
  EXPECT_EQ(RunMocap("fit-scan --model " + model + " --scan " + (dir / "missing.ply").string()).exit_code, 2);
  EXPECT_EQ(RunMocap("learn --corpus " + corpus + " --out " + model + " --components 5").exit_code, 2);

  const RunResult subject = RunMocap("makehuman-subject --height 1 --out " + (dir / "tall.ply").string());
  ASSERT_EQ(subject.exit_code, 0) << subject.output;
  const Mesh tall = ReadMesh(dir / "tall.ply");
  EXPECT_NEAR(tall.vertices.row(1).maxCoeff() - tall.vertices.row(1).minCoeff(), 2.39, 0.01);
  EXPECT_EQ(RunMocap("makehuman-subject --age 0.2 --out " + (dir / "child.ply").string()).exit_code, 2);
}

TEST(CliTest, RetargetWritesFramesThatPoseMeshReads) {
  const fs::path dir = TestDir("retarget");
  const std::string clip = std::string(MOCAP_SOURCE_DIR) + "/data/motion/cmu/131_01_start_walk_stop.bvh";
  const RunResult run = RunMocap("retarget " + clip + " --out " + dir.string() + " --fps 10 --sheet " +
                                 (dir / "sheet.png").string());
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_THAT(run.output, HasSubstr("83 frames at 10 fps"));
  EXPECT_TRUE(fs::exists(dir / "poses" / "000082.json"));
  EXPECT_TRUE(fs::exists(dir / "sheet.png"));
  const RunResult mesh = RunMocap("pose-mesh --model " + (dir / "model.mbm").string() + " --pose " +
                                  (dir / "poses" / "000040.json").string() + " --out " + (dir / "f40.ply").string());
  ASSERT_EQ(mesh.exit_code, 0) << mesh.output;
  const Mesh posed = ReadMesh(dir / "f40.ply");
  // Near the floor (mid-stride: a heel lifts a few centimetres), upright along z.
  EXPECT_NEAR(posed.vertices.row(2).minCoeff(), 0.0, 0.05);
  EXPECT_GT(posed.vertices.row(2).maxCoeff(), 1.5);
  EXPECT_EQ(RunMocap("retarget " + (dir / "missing.bvh").string() + " --out " + (dir / "x").string()).exit_code, 2);
}

// Render a small sequence, turn its ground truth into a track, and score it: the oracle scores 0.
TEST(CliTest, RenderedGroundTruthAsATrackScoresZero) {
  const fs::path dir = TestDir("render_eval");
  const fs::path sequence = dir / "seq";
  const RunResult render = RunMocap("render --out " + sequence.string() +
                                    " --ring 3 --image-width 90 --image-height 160 --frames 8 --mask-noise 1 --sheet " +
                                    (dir / "sheet.png").string());
  ASSERT_EQ(render.exit_code, 0) << render.output;
  EXPECT_THAT(render.output, HasSubstr("8 frames x 3 cameras"));
  EXPECT_TRUE(fs::exists(dir / "sheet.png"));
  EXPECT_TRUE(fs::exists(sequence / "masks" / "cam_03" / "000007.png"));
  EXPECT_TRUE(fs::exists(sequence / "videos" / "cam_01.avi"));

  const nlohmann::json truth = nlohmann::json::parse(ReadFileToString(sequence / "groundtruth" / "joints.json"));
  ASSERT_EQ(truth["frames"].size(), 8u);
  for (const nlohmann::json& frame : truth["frames"]) {
    nlohmann::json joints = nlohmann::json::object();
    for (size_t j = 0; j < truth["joint_names"].size(); ++j) joints[truth["joint_names"][j].get<std::string>()] = frame["joints"][j];
    const nlohmann::json track = {{"frame", frame["frame"]}, {"joints", joints}, {"bone_lengths", truth["bone_lengths"]}};
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.json", frame["frame"].get<int>());
    WriteFileAtomically(dir / "track" / "poses" / name, track.dump());
  }
  const RunResult eval = RunMocap("eval " + (dir / "track").string() + " --groundtruth " + sequence.string());
  ASSERT_EQ(eval.exit_code, 0) << eval.output;
  EXPECT_THAT(eval.output, HasSubstr("8 of 8 frames scored"));
  const nlohmann::json report = nlohmann::json::parse(ReadFileToString(dir / "track" / "eval.json"));
  EXPECT_NEAR(report["mpjpe_mm"].get<double>(), 0, 1e-6);
  EXPECT_NEAR(report["bone_length_error_mm"].get<double>(), 0, 1e-6);
  EXPECT_EQ(report["joints"].size(), 31u);
  EXPECT_TRUE(fs::exists(dir / "track" / "eval.png"));

  // The ground truth and the track made of it export as the same joint centres; the ground truth
  // has no rotations, so BVH of it is refused with the reason.
  const RunResult truth_trc = RunMocap("export " + sequence.string() + " --format trc -o " + (dir / "truth.trc").string());
  ASSERT_EQ(truth_trc.exit_code, 0) << truth_trc.output;
  const RunResult track_trc = RunMocap("export " + (dir / "track").string() + " --format trc -o " + (dir / "track.trc").string());
  ASSERT_EQ(track_trc.exit_code, 0) << track_trc.output;
  const std::string truth_text = ReadFileToString(dir / "truth.trc");
  const std::string track_text = ReadFileToString(dir / "track.trc");
  EXPECT_EQ(truth_text.substr(truth_text.find('\n')), track_text.substr(track_text.find('\n')));
  const RunResult truth_bvh = RunMocap("export " + sequence.string() + " --format bvh");
  EXPECT_EQ(truth_bvh.exit_code, 2);
  EXPECT_THAT(truth_bvh.output, HasSubstr("holds joint positions only"));
  const RunResult track_bvh = RunMocap("export " + (dir / "track").string() + " --format bvh");
  EXPECT_EQ(track_bvh.exit_code, 2);
  EXPECT_THAT(track_bvh.output, HasSubstr("no frame with a pose"));
  EXPECT_EQ(RunMocap("export " + (dir / "track").string() + " --format fbx").exit_code, 2);

  const RunResult missing = RunMocap("eval " + (dir / "nothing").string() + " --groundtruth " + sequence.string());
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_THAT(missing.output, HasSubstr("no poses/ folder"));
  const RunResult again = RunMocap("render --out " + sequence.string() + " --frames 2");
  EXPECT_EQ(again.exit_code, 2);
  EXPECT_THAT(again.output, HasSubstr("--force"));
  const RunResult bad_noise = RunMocap("render --out " + (dir / "x").string() + " --mask-noise 5");
  EXPECT_EQ(bad_noise.exit_code, 2);
  EXPECT_THAT(bad_noise.output, HasSubstr("mask noise level"));
}

TEST(CliTest, BadInputIsNamedAndExitsNonZero) {
  const fs::path dir = TestDir("bad");
  fs::create_directories(dir);
  const RunResult missing_pose = RunMocap("demo --out " + (dir / "o").string() + " --pose " + (dir / "nope.json").string());
  EXPECT_EQ(missing_pose.exit_code, 2);
  EXPECT_THAT(missing_pose.output, HasSubstr("nope.json"));
  EXPECT_FALSE(fs::exists(dir / "o"));

  WriteFileAtomically(dir / "broken.mbm", "MOCAPBM\n garbage");
  const RunResult broken = RunMocap("model-info " + (dir / "broken.mbm").string());
  EXPECT_EQ(broken.exit_code, 2);
  EXPECT_THAT(broken.output, HasSubstr("broken.mbm: not a mocap body model file"));

  WriteFileAtomically(dir / "typo.json", R"({"joint_rotation": {}})");
  const RunResult typo = RunMocap("pose-mesh --pose " + (dir / "typo.json").string() + " --out " +
                             (dir / "x.ply").string());
  EXPECT_EQ(typo.exit_code, 0) << "tracker frames may carry extra keys";

  // A sequence without masks, and a tracker config with a typo.
  fs::create_directories(dir / "seq");
  fs::copy_file(fs::path(MOCAP_SOURCE_DIR) / "data" / "pose2sim" / "calibration" / "Calib_qualisys.toml",
                dir / "seq" / "calibration.toml");
  const RunResult no_masks = RunMocap("track " + (dir / "seq").string() + " --out " + (dir / "t").string());
  EXPECT_EQ(no_masks.exit_code, 2);
  EXPECT_THAT(no_masks.output, HasSubstr("no masks/<camera>/ folder"));
  WriteFileAtomically(dir / "tracker.json", R"({"model_point": 100})");
  const RunResult bad_config = RunMocap("track " + (dir / "seq").string() + " --out " + (dir / "t").string() +
                                        " --config " + (dir / "tracker.json").string());
  EXPECT_EQ(bad_config.exit_code, 2);
  EXPECT_THAT(bad_config.output, HasSubstr("tracker.json: unknown key 'model_point'"));

  EXPECT_EQ(RunMocap("no-such-command").exit_code, 2);
  EXPECT_EQ(RunMocap("synth-model --out " + (dir / "m.mbm").string() + " --rings 3").exit_code, 2);
}

}  // namespace
}  // namespace mocap
