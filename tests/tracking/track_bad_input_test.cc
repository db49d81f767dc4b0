// Bad input while tracking a sequence: each problem is survived and recorded in summary.json,
// and the frames that can be tracked still are.
#include <fstream>
#include <sstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "capture/sequence.h"
#include "core/calibration.h"
#include "core/file_util.h"
#include "tests/scratch_folder.h"
#include "tests/tracking/default_model.h"
#include "tests/tracking/rendered_walk.h"
#include "tracking/evaluation.h"
#include "tracking/track_sequence.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;

using ::testing::HasSubstr;
using testing::DefaultModel;
using testing::DefaultRig;

// The summary's input problems that mention `camera` and `words` (in "problem" or "detail").
int CountProblems(const nlohmann::json& problems, const std::string& camera, const std::string& words) {
  int count = 0;
  for (const nlohmann::json& entry : problems) {
    const std::string text = entry.dump();
    if (text.find(camera) != std::string::npos && text.find(words) != std::string::npos) ++count;
  }
  return count;
}

// Six cameras, eight frames, and at once: one camera turned 8 degrees on its mount since it was
// calibrated, one camera's calibration section with a NaN, one camera's masks missing for two
// frames, and a frame where the person is gone from every view.
TEST(TrackBadInputTest, SurvivesAndRecordsEachProblem) {
  const testing::ScratchFolder folder;
  const fs::path sequence = folder / "seq";
  testing::RenderRingWalk(sequence, 10, 8);

  Calibration calibration = ReadCalibrationToml(sequence / "calibration.toml");
  Camera* turned = calibration.Find("cam_03");
  ASSERT_NE(turned, nullptr);
  const Eigen::Quaterniond turn(Eigen::AngleAxisd(8 * M_PI / 180, Eigen::Vector3d::UnitY()));
  turned->cam_from_world.rotation = turn * turned->cam_from_world.rotation;
  turned->cam_from_world.translation = turn * turned->cam_from_world.translation;
  std::string text = CalibrationToTomlString(calibration);
  const size_t section = text.find("[cam_05]");
  ASSERT_NE(section, std::string::npos);
  const size_t translation = text.find("translation = ", section);
  text.replace(translation, text.find('\n', translation) - translation, "translation = [nan, 0.0, 3.5]");
  WriteFileAtomically(sequence / "calibration.toml", text);
  for (int frame : {3, 4}) fs::remove(MaskFile(sequence / "masks", "cam_02", frame));
  for (int camera = 1; camera <= 6; ++camera) {
    const fs::path mask = MaskFile(sequence / "masks", "cam_0" + std::to_string(camera), 6);
    cv::Mat image = cv::imread(mask.string(), cv::IMREAD_GRAYSCALE);
    image.setTo(0);
    cv::imwrite(mask.string(), image);
  }

  TrackJob job;
  job.sequence = sequence;
  job.out = folder / "track";
  const SequenceTrackStats stats = TrackSequence(job, DefaultModel(), DefaultRig(), testing::FastTrackerOptions());
  EXPECT_EQ(stats.frames, 8);
  EXPECT_EQ(stats.tracked, 7);
  EXPECT_EQ(stats.without_silhouette, 1);

  std::ifstream file(job.out / "summary.json");
  const nlohmann::json summary = nlohmann::json::parse(file);
  const nlohmann::json& problems = summary.at("input_problems");
  EXPECT_EQ(CountProblems(problems, "[cam_05]", "finite"), 1) << problems.dump(1);
  EXPECT_EQ(CountProblems(problems, "cam_03", "disagree"), 1) << problems.dump(1);
  EXPECT_EQ(CountProblems(problems, "cam_02", "missing"), 1) << problems.dump(1);
  for (const nlohmann::json& entry : problems) {
    if (entry.value("camera", "") == "cam_02") {
      EXPECT_EQ(entry.at("frame_ranges"), nlohmann::json::parse("[[3, 4]]"));
    }
  }
  EXPECT_EQ(summary.at("cameras"), nlohmann::json::parse(R"(["cam_01", "cam_02", "cam_04", "cam_06"])"));
  ASSERT_EQ(summary.at("failed_frames").size(), 1u);
  EXPECT_EQ(summary.at("failed_frames")[0].at("frame"), 6);
  EXPECT_EQ(summary.at("failed_frames")[0].at("status"), "no silhouette");
  // Frames 0-5 are the first window, which the empty frame closes; frame 7 is tracked on its own.
  EXPECT_EQ(summary.at("after_window").at("frames"), 1);
  EXPECT_EQ(stats.single_frames, 1);
  EXPECT_GT(summary.at("after_window").at("solve_ms_median").get<double>(), 0.0);
  EXPECT_EQ(summary.at("after_window").at("solve_ms_mean"), summary.at("after_window").at("solve_ms_median"));  // one frame

  // The frames with silhouettes are tracked about as well as with every camera right (21 mm):
  // measured 27.8 mm on 2026-12-15 (four cameras left for the frames of the window).
  const Evaluation evaluation = Evaluate(ReadGroundTruth(sequence), ReadTrack(job.out), {});
  std::printf("bad input: %d frames scored, MPJPE %.1f mm\n", evaluation.scored_frames, evaluation.mpjpe_mm);
  EXPECT_EQ(evaluation.scored_frames, 7);
  EXPECT_LT(evaluation.mpjpe_mm, 45.0);
}

}  // namespace
}  // namespace mocap
