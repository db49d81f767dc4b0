// End-to-end runs of the `mocap` binary as a user would run it.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <string>

#include <gmock/gmock.h>
#include <nlohmann/json.hpp>
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "capture/board_detection.h"
#include "capture/board_render.h"
#include "capture/camera_rig.h"
#include "core/calibration.h"
#include "core/file_util.h"
#include "model/mesh_io.h"
#include "tests/scratch_folder.h"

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

TEST(CliTest, HelpListsEveryCommandAndEachHasAnExample) {
  const RunResult help = RunMocap("--help");
  EXPECT_EQ(help.exit_code, 0);
  for (const char* command : {"demo", "synth-model", "model-info", "pose-mesh", "makehuman-pack",
                              "makehuman-subject", "synth-scans", "scan-sheet", "retarget", "learn", "fit-scan",
                              "render", "silhouettes", "record", "calibrate", "calib", "track", "eval",
                              "export", "overlay", "plot", "export-mjcf"}) {
    EXPECT_THAT(help.output, HasSubstr(command));
    const RunResult command_help = RunMocap(std::string(command) + " --help");
    EXPECT_EQ(command_help.exit_code, 0) << command;
    EXPECT_THAT(command_help.output, HasSubstr("Example: mocap " + std::string(command))) << command;
  }
  EXPECT_THAT(RunMocap("--version").output, HasSubstr("mocap 0."));
}

TEST(CliTest, DemoWritesAPosedBodyStandingOnTheFloor) {
  const testing::ScratchFolder folder;
  const fs::path out = folder / "demo";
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
  const testing::ScratchFolder folder;
  const fs::path dir = folder / "corpus";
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
  const RunResult negative_ridge = RunMocap("learn --corpus " + corpus + " --out " + model + " --template-ridge -1");
  EXPECT_EQ(negative_ridge.exit_code, 2);
  EXPECT_THAT(negative_ridge.output, HasSubstr("template ridge must be >= 0"));

  // The base mesh's form (no ethnic target) with the full max-height target (data/makehuman/README.md).
  const RunResult subject = RunMocap("makehuman-subject --height 1 --african 0 --asian 0 --caucasian 0 --out " +
                                     (dir / "tall.ply").string());
  ASSERT_EQ(subject.exit_code, 0) << subject.output;
  const Mesh tall = ReadMesh(dir / "tall.ply");
  EXPECT_NEAR(tall.vertices.row(1).maxCoeff() - tall.vertices.row(1).minCoeff(), 2.39, 0.01);
  EXPECT_EQ(RunMocap("makehuman-subject --age 0.2 --out " + (dir / "child.ply").string()).exit_code, 2);
}

// The young average gender targets are empty: a woman and a man differ through the ethnic
// targets, which the commands start at MakeHuman's default mix (a third each).
TEST(CliTest, MakeHumanSubjectGenderShapesTheBody) {
  const testing::ScratchFolder folder;
  const fs::path dir = folder / "makehuman_gender";
  const auto subject = [&dir](const std::string& name, const std::string& options) {
    const fs::path path = dir / (name + ".ply");
    const RunResult run = RunMocap("makehuman-subject " + options + " --out " + path.string());
    EXPECT_EQ(run.exit_code, 0) << run.output;
    return ReadMesh(path).vertices;
  };
  const auto largest_difference_m = [](const Eigen::Matrix3Xd& a, const Eigen::Matrix3Xd& b) {
    return (a - b).colwise().norm().maxCoeff();
  };
  const Eigen::Matrix3Xd woman = subject("woman", "--gender 0");
  const Eigen::Matrix3Xd man = subject("man", "--gender 1");
  EXPECT_GT(largest_difference_m(woman, man), 0.05);
  // With no ethnic target at all, gender has nothing to act on at average muscle and weight.
  const std::string no_ethnic = " --african 0 --asian 0 --caucasian 0";
  EXPECT_LT(largest_difference_m(subject("base_woman", "--gender 0" + no_ethnic), subject("base_man", "--gender 1" + no_ethnic)),
            1e-6);
  EXPECT_EQ(RunMocap("makehuman-subject --african -1 --out " + (dir / "bad.ply").string()).exit_code, 2);
}

TEST(CliTest, RetargetWritesFramesThatPoseMeshReads) {
  const testing::ScratchFolder folder;
  const fs::path dir = folder / "retarget";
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
  const testing::ScratchFolder folder;
  const fs::path dir = folder / "render_eval";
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
  const testing::ScratchFolder folder;
  const fs::path dir = folder / "bad";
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
  EXPECT_THAT(no_masks.output, HasSubstr("masks/<camera>/ folder for any calibrated camera"));
  WriteFileAtomically(dir / "tracker.json", R"({"model_point": 100})");
  const RunResult bad_config = RunMocap("track " + (dir / "seq").string() + " --out " + (dir / "t").string() +
                                        " --config " + (dir / "tracker.json").string());
  EXPECT_EQ(bad_config.exit_code, 2);
  EXPECT_THAT(bad_config.output, HasSubstr("tracker.json: unknown key 'model_point'"));

  // Live tracking: a source or a sequence, not both or neither; a calibration; sources that exist;
  // a held-out camera that is calibrated.
  const RunResult neither = RunMocap("track --out " + (dir / "t").string());
  EXPECT_EQ(neither.exit_code, 2);
  EXPECT_THAT(neither.output, HasSubstr("give a sequence folder SEQ, or --device/--video cameras"));
  const RunResult no_calibration = RunMocap("track --video " + (dir / "a.avi").string() + " --out " + (dir / "t").string());
  EXPECT_EQ(no_calibration.exit_code, 2);
  EXPECT_THAT(no_calibration.output, HasSubstr("need --calibration"));
  const RunResult live_preload = RunMocap("track --video " + (dir / "a.avi").string() + " --calibration " +
                                          (dir / "seq" / "calibration.toml").string() + " --out " + (dir / "t").string() +
                                          " --preload");
  EXPECT_EQ(live_preload.exit_code, 2);
  EXPECT_THAT(live_preload.output, HasSubstr("--preload are for a sequence folder"));
  const RunResult no_video = RunMocap("track --video " + (dir / "missing.avi").string() + " --calibration " +
                                      (dir / "seq" / "calibration.toml").string() + " --out " + (dir / "t").string());
  EXPECT_EQ(no_video.exit_code, 2);
  EXPECT_THAT(no_video.output, HasSubstr("missing.avi"));
  fs::create_directories(dir / "seq" / "masks" / "cam_01");
  const RunResult holdout = RunMocap("track " + (dir / "seq").string() + " --out " + (dir / "t").string() +
                                     " --holdout cam99");
  EXPECT_EQ(holdout.exit_code, 2);
  EXPECT_THAT(holdout.output, HasSubstr("held-out camera 'cam99'"));

  EXPECT_EQ(RunMocap("no-such-command").exit_code, 2);
  EXPECT_EQ(RunMocap("synth-model --out " + (dir / "m.mbm").string() + " --rings 3").exit_code, 2);
}

// export-mjcf writes a MuJoCo model of the mean subject (or one from a JSON file) and nothing
// on bad input.
TEST(CliTest, ExportMjcfWritesTheSubjectAndNamesBadInput) {
  const testing::ScratchFolder folder;
  const fs::path dir = folder / "mjcf";
  fs::create_directories(dir);
  const RunResult mean = RunMocap("export-mjcf --out " + (dir / "mean.xml").string() + " --floor");
  ASSERT_EQ(mean.exit_code, 0) << mean.output;
  const std::string xml = ReadFileToString(dir / "mean.xml");
  EXPECT_THAT(xml, HasSubstr("<freejoint name=\"Hips\"/>"));
  EXPECT_THAT(xml, HasSubstr("<joint name=\"LeftLeg\" type=\"hinge\""));
  EXPECT_THAT(xml, HasSubstr("name=\"floor\""));
  EXPECT_THAT(mean.output, HasSubstr("60 degrees of freedom"));

  // Longer legs make a heavier body.
  WriteFileAtomically(dir / "subject.json", R"({"bone_lengths": {"LeftLeg": 0.55, "RightLeg": 0.55}})");
  const RunResult tall = RunMocap("export-mjcf --out " + (dir / "tall.xml").string() + " --subject " +
                                  (dir / "subject.json").string());
  ASSERT_EQ(tall.exit_code, 0) << tall.output;
  auto mass_of = [](const std::string& output) {
    const size_t at = output.find("mass ");
    return at == std::string::npos ? 0.0 : std::stod(output.substr(at + 5));
  };
  EXPECT_GT(mass_of(tall.output), mass_of(mean.output) + 0.5) << tall.output << mean.output;

  WriteFileAtomically(dir / "physics.json", R"({"inertia": {"densty_kg_m3": 1000}})");
  const RunResult typo = RunMocap("export-mjcf --out " + (dir / "typo.xml").string() + " --physics " +
                                  (dir / "physics.json").string());
  EXPECT_EQ(typo.exit_code, 2);
  EXPECT_THAT(typo.output, HasSubstr("physics.json: inertia: unknown key 'densty_kg_m3'"));
  EXPECT_FALSE(fs::exists(dir / "typo.xml"));
  WriteFileAtomically(dir / "alien.json", R"({"bone_lengths": {"Tail": 0.3}})");
  const RunResult alien = RunMocap("export-mjcf --out " + (dir / "alien.xml").string() + " --subject " +
                                   (dir / "alien.json").string());
  EXPECT_EQ(alien.exit_code, 2);
  EXPECT_THAT(alien.output, HasSubstr("alien.json: bone_lengths: Tail"));
  EXPECT_FALSE(fs::exists(dir / "alien.xml"));
}

// Capture commands: a device that does not exist, a sequence without frames, masks that exist.
TEST(CliTest, CaptureCommandsNameWhatIsMissing) {
  const testing::ScratchFolder folder;
  const fs::path dir = folder / "capture";
  fs::create_directories(dir / "seq");
  const RunResult no_device = RunMocap("record --device /dev/no_such_camera --out " + (dir / "rec").string());
  EXPECT_EQ(no_device.exit_code, 2);
  EXPECT_THAT(no_device.output, HasSubstr("/dev/no_such_camera: no such video device"));
  EXPECT_FALSE(fs::exists(dir / "rec"));

  const RunResult no_calibration = RunMocap("silhouettes " + (dir / "seq").string());
  EXPECT_EQ(no_calibration.exit_code, 2);
  EXPECT_THAT(no_calibration.output, HasSubstr("calibration.toml: no calibration in the sequence"));
  fs::copy_file(fs::path(MOCAP_SOURCE_DIR) / "data" / "pose2sim" / "balancing" / "calibration.toml",
                dir / "seq" / "calibration.toml");
  const RunResult no_frames = RunMocap("silhouettes " + (dir / "seq").string());
  EXPECT_EQ(no_frames.exit_code, 2);
  EXPECT_THAT(no_frames.output, HasSubstr("has usable frames"));
  fs::create_directories(dir / "seq" / "masks");
  const RunResult masks_exist = RunMocap("silhouettes " + (dir / "seq").string());
  EXPECT_EQ(masks_exist.exit_code, 2);
  EXPECT_THAT(masks_exist.output, HasSubstr("masks: already exists"));
}

// The shipped real recording: silhouettes of its first frames from video, with the sheet.
TEST(CliTest, SilhouettesOfTheShippedRecording) {
  const testing::ScratchFolder folder;
  const fs::path dir = folder / "p2s";
  const RunResult run = RunMocap("silhouettes " + (fs::path(MOCAP_SOURCE_DIR) / "data" / "pose2sim" / "balancing").string() +
                                 " --out " + (dir / "masks").string() + " --frames 12 --working-scale 0.25");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_THAT(run.output, HasSubstr("12 frames, 4 cameras"));
  EXPECT_THAT(run.output, HasSubstr("resampled"));  // cam01/cam02: 1080 wide against a calibrated 1088
  for (const char* camera : {"cam01", "cam02", "cam03", "cam04"}) {
    const cv::Mat mask = cv::imread((dir / "masks" / camera / "000011.png").string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(mask.empty()) << camera;
    EXPECT_EQ(mask.rows, 1920);
    // The person takes a few per cent of the image: neither nothing nor the whole scene.
    const double share = cv::countNonZero(mask) / static_cast<double>(mask.total());
    EXPECT_GT(share, 0.02) << camera;
    EXPECT_LT(share, 0.2) << camera;
  }
  EXPECT_TRUE(fs::exists(dir / "masks" / "contact_sheet.png"));
}

TEST(CliTest, CalibConvertWritesTheLaboratoryTomlAndNothingOnBadInput) {
  const testing::ScratchFolder folder;
  const fs::path dir = folder / "calib";
  fs::create_directories(dir);
  const fs::path calibration = fs::path(MOCAP_SOURCE_DIR) / "data" / "pose2sim" / "calibration";
  const RunResult convert = RunMocap("calib convert --pose2sim-distortion " + (calibration / "Calib.qca.txt").string() +
                                     " " + (dir / "calibration.toml").string());
  EXPECT_EQ(convert.exit_code, 0) << convert.output;
  EXPECT_THAT(convert.output, HasSubstr("4 cameras"));
  EXPECT_THAT(convert.output, HasSubstr("[cam_04] cam04"));
  const Calibration written = ReadCalibrationToml(dir / "calibration.toml");
  const Calibration lab = ReadCalibrationToml(calibration / "Calib_qualisys.toml");
  ASSERT_EQ(written.cameras.size(), 4u);
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(written.cameras[i].intrinsics.fx, lab.cameras[i].intrinsics.fx, 1e-12);
    EXPECT_LT((written.cameras[i].cam_from_world.translation -
               lab.cameras[i].cam_from_world.translation).norm(), 1e-12);
  }

  // An existing OUT is kept without --force; a broken input writes nothing.
  const RunResult again = RunMocap("calib convert " + (calibration / "Calib.qca.txt").string() +
                                   " " + (dir / "calibration.toml").string());
  EXPECT_EQ(again.exit_code, 2);
  EXPECT_THAT(again.output, HasSubstr("pass --force"));
  std::string qca = ReadFileToString(calibration / "Calib.qca.txt");
  qca.replace(qca.find("<transform "), 11, "<transfrom ");
  WriteFileAtomically(dir / "broken.qca.txt", qca);
  const RunResult broken = RunMocap("calib convert " + (dir / "broken.qca.txt").string() + " " +
                                    (dir / "out.toml").string());
  EXPECT_EQ(broken.exit_code, 2);
  EXPECT_THAT(broken.output, HasSubstr("broken.qca.txt"));
  EXPECT_THAT(broken.output, HasSubstr("camera 'cam01'"));
  EXPECT_FALSE(fs::exists(dir / "out.toml"));
}

}  // namespace
}  // namespace mocap

namespace mocap {
namespace {

// A 3 m ring of four cameras and rendered views of a board with 4 x 7 inner corners of 60 mm: frame 0 the board on the floor (corner 0
// at the world origin, printed face up), then boards held in the middle facing each pair of
// neighbouring cameras. Writes <dir>/truth.toml and <dir>/views/<camera>/frame_NN.png.
Calibration WriteBoardViews(const fs::path& dir, const BoardSpec& board = BoardSpec()) {
  RingRigOptions ring;
  ring.num_cameras = 4;
  ring.radius_m = 1.5;
  ring.camera_height_m = 2.2;
  ring.target_height_m = 0.6;
  ring.width_px = 640;
  ring.height_px = 480;
  ring.horizontal_fov_deg = 62;
  const Calibration rig = RingRig(ring);
  WriteCalibrationToml(rig, dir / "truth.toml");
  std::vector<RigidTransformd> world_from_board = {
      RigidTransformd(Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX())), Eigen::Vector3d::Zero())};
  const Eigen::Vector3d board_middle(0.18, 0.09, 0.0);
  for (int pair = 0; pair < 4; ++pair) {
    for (const double tilt : {pair % 2 == 0 ? -0.3 : 0.25}) {
      const Eigen::Vector3d centre_0 = CameraCenterInWorld(rig.cameras[pair]);
      const Eigen::Vector3d centre_1 = CameraCenterInWorld(rig.cameras[(pair + 1) % 4]);
      const Eigen::Vector3d middle(0.1 * tilt, -0.1 * tilt, 1.0 + 0.3 * tilt);
      // The printed face looks at the point between the two cameras; board z points away.
      const Eigen::Vector3d z_axis = (middle - 0.5 * (centre_0 + centre_1)).normalized();
      const Eigen::Vector3d x_axis =
          (Eigen::AngleAxisd(tilt, z_axis) * Eigen::Vector3d::UnitZ().cross(z_axis)).normalized();
      Eigen::Matrix3d rotation;
      rotation.col(0) = x_axis;
      rotation.col(1) = z_axis.cross(x_axis);
      rotation.col(2) = z_axis;
      world_from_board.push_back(RigidTransformd::FromMatrix(rotation, middle - rotation * board_middle));
    }
  }
  for (const Camera& camera : rig.cameras) {
    fs::create_directories(dir / "views" / camera.name);
    for (size_t f = 0; f < world_from_board.size(); ++f) {
      char name[32];
      std::snprintf(name, sizeof(name), "frame_%02zu.png", f);
      cv::imwrite((dir / "views" / camera.name / name).string(),
                  RenderBoardView(camera.intrinsics, board, camera.cam_from_world * world_from_board[f]));
    }
  }
  return rig;
}

TEST(CliTest, CalibrateRecoversARenderedRigFromAFloorBoardOrSurveyedPoints) {
  const testing::ScratchFolder folder;
  const fs::path dir = folder / "calibrate";
  const Calibration truth = WriteBoardViews(dir);
  const std::string common = "calibrate --initial " + (dir / "truth.toml").string() + " --extrinsics " +
                             (dir / "views").string() + " --floor-frame frame_00.png";

  // The rig comes back in the floor board's world.
  const RunResult good = RunMocap(common + " --out " + (dir / "rig.toml").string());
  ASSERT_EQ(good.exit_code, 0) << good.output;
  const Calibration solved = ReadCalibrationToml(dir / "rig.toml");
  ASSERT_EQ(solved.cameras.size(), 4u);
  double worst_deg = 0.0, worst_mm = 0.0;
  for (const Camera& camera : truth.cameras) {
    const Camera* found = solved.Find(camera.name);
    ASSERT_NE(found, nullptr) << camera.name;
    worst_deg = std::max(worst_deg, AngleBetween(found->cam_from_world.rotation, camera.cam_from_world.rotation) * 180 / M_PI);
    worst_mm = std::max(worst_mm, 1000 * (CameraCenterInWorld(*found) - CameraCenterInWorld(camera)).norm());
  }
  std::printf("rendered rig through mocap calibrate: worst rotation error %.4f deg, position %.2f mm\n", worst_deg,
              worst_mm);
  // Rendered and detected corners at 640 x 480 with one held board per camera pair (the library
  // test, tests/capture/bundle_adjustment_test.cc, holds the issue's 0.1 deg / 5 mm at 0.3 px);
  // measured 0.12 deg / 5.2 mm at 800 x 600 with two boards per pair.
  EXPECT_LT(worst_deg, 0.3);
  EXPECT_LT(worst_mm, 12.0);
  const nlohmann::json report = nlohmann::json::parse(ReadFileToString(dir / "rig.toml.report.json"));
  EXPECT_TRUE(report["checks"]["passed"].get<bool>());
  EXPECT_EQ(report["world"]["world_up"], nlohmann::json::array({0, 0, 1}));
  EXPECT_TRUE(fs::exists(dir / "rig.toml.report.png"));

  // The world from surveyed points instead (exact image positions), and a mirrored survey refused.
  for (const double y_sign : {1.0, -1.0}) {
    nlohmann::json points = nlohmann::json::array();
    const std::vector<Eigen::Vector3d> surveyed = {{0.4, 0.4, 0}, {-0.4, 0.4, 0}, {-0.4, -0.4, 0}, {0.4, -0.4, 0}, {0, 0, 1.2}};
    for (size_t i = 0; i < surveyed.size(); ++i) {
      nlohmann::json image;
      for (const Camera& camera : truth.cameras) {
        const Eigen::Vector2d pixel = ProjectWorldPoint(camera, surveyed[i]);
        image[camera.name] = {pixel.x(), pixel.y()};
      }
      points.push_back({{"name", "P" + std::to_string(i)},
                        {"world", {surveyed[i].x(), y_sign * surveyed[i].y(), surveyed[i].z()}},
                        {"image", image}});
    }
    WriteFileAtomically(dir / "points.json", nlohmann::json({{"units", "m"}, {"points", points}}).dump(1));
    const fs::path out = dir / (y_sign > 0 ? "surveyed.toml" : "mirrored.toml");
    const RunResult run = RunMocap("calibrate --initial " + (dir / "truth.toml").string() + " --extrinsics " +
                                   (dir / "views").string() + " --world-points " + (dir / "points.json").string() +
                                   " --out " + out.string());
    if (y_sign > 0) {
      ASSERT_EQ(run.exit_code, 0) << run.output;
      const Calibration surveyed_rig = ReadCalibrationToml(out);
      for (const Camera& camera : truth.cameras) {
        EXPECT_LT((CameraCenterInWorld(*surveyed_rig.Find(camera.name)) - CameraCenterInWorld(camera)).norm(), 0.012)
            << camera.name;
      }
    } else {
      EXPECT_EQ(run.exit_code, 1) << run.output;
      EXPECT_THAT(run.output, HasSubstr("mirror image of the reconstruction"));
      EXPECT_FALSE(fs::exists(out));
    }
  }

}

TEST(CliTest, CalibrateRecoversARenderedRigFromACharucoBoard) {
  const testing::ScratchFolder folder;
  const fs::path dir = folder / "calibrate_charuco";
  // 4 x 7 inner corners of 120 mm: the markers need about 3 px a bit, which 60 mm squares do not
  // give at 2.5 m in these 640 x 480 views (the floor board is then not found).
  const std::string board = "charuco:5x8:0.12:0.09:DICT_4X4_50";
  const Calibration truth = WriteBoardViews(dir, ParseBoardSpec(board));
  const RunResult run = RunMocap("calibrate --board " + board + " --initial " + (dir / "truth.toml").string() +
                                 " --extrinsics " + (dir / "views").string() + " --floor-frame 0 --out " +
                                 (dir / "rig.toml").string());
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const Calibration solved = ReadCalibrationToml(dir / "rig.toml");
  ASSERT_EQ(solved.cameras.size(), 4u);
  double worst_deg = 0.0, worst_mm = 0.0;
  for (const Camera& camera : truth.cameras) {
    const Camera* found = solved.Find(camera.name);
    ASSERT_NE(found, nullptr) << camera.name;
    worst_deg = std::max(worst_deg, AngleBetween(found->cam_from_world.rotation, camera.cam_from_world.rotation) * 180 / M_PI);
    worst_mm = std::max(worst_mm, 1000 * (CameraCenterInWorld(*found) - CameraCenterInWorld(camera)).norm());
  }
  std::printf("rendered ChArUco rig through mocap calibrate: worst rotation error %.4f deg, position %.2f mm\n",
              worst_deg, worst_mm);
  EXPECT_LT(worst_deg, 0.3);
  EXPECT_LT(worst_mm, 12.0);
}

TEST(CliTest, CalibrateRefusesACameraWithoutTheBoardAndMixedImageSizes) {
  const testing::ScratchFolder folder;
  const fs::path dir = folder / "calibrate_bad";
  WriteBoardViews(dir);
  const std::string common = "calibrate --initial " + (dir / "truth.toml").string() + " --extrinsics " +
                             (dir / "views").string() + " --floor-frame frame_00.png";

  // A camera that never sees the board: named, and no calibration written unless forced.
  for (const fs::directory_entry& entry : fs::directory_iterator(dir / "views" / "cam_03")) {
    cv::imwrite(entry.path().string(), cv::Mat(480, 640, CV_8UC1, cv::Scalar(110)));
  }
  const RunResult blind = RunMocap(common + " --out " + (dir / "blind.toml").string());
  EXPECT_EQ(blind.exit_code, 1) << blind.output;
  EXPECT_THAT(blind.output, HasSubstr("camera cam_03 sees the board in no frame together with a calibrated camera"));
  EXPECT_FALSE(fs::exists(dir / "blind.toml"));
  const RunResult forced = RunMocap(common + " --force --out " + (dir / "blind.toml").string());
  EXPECT_EQ(forced.exit_code, 0) << forced.output;
  EXPECT_THAT(ReadFileToString(dir / "blind.toml"), HasSubstr("forced = true"));
  EXPECT_EQ(ReadCalibrationToml(dir / "blind.toml").cameras.size(), 3u);

  // Mixed image sizes within a camera: the file is named, exit code 2.
  cv::imwrite((dir / "views" / "cam_02" / "frame_02.png").string(), cv::Mat(300, 400, CV_8UC1, cv::Scalar(110)));
  const RunResult mixed = RunMocap(common + " --out " + (dir / "mixed.toml").string());
  EXPECT_EQ(mixed.exit_code, 2) << mixed.output;
  EXPECT_THAT(mixed.output, HasSubstr("frame_02.png: image size 400x300 differs"));
}

}  // namespace
}  // namespace mocap
