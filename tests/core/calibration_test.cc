#include "core/calibration.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <ostream>
#include <random>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/file_util.h"
#include "tests/scratch_folder.h"

namespace mocap {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

const char kQualisysPath[] = MOCAP_SOURCE_DIR "/data/pose2sim/calibration/Calib_qualisys.toml";

// Writes `text` to `folder/file_name` and returns the path.
std::filesystem::path WriteText(const testing::ScratchFolder& folder, const std::string& file_name,
                                const std::string& text) {
  const std::filesystem::path path = folder / file_name;
  std::ofstream(path) << text;
  return path;
}

// Every double (and the other fields) of two calibrations compared with ==.
void ExpectIdentical(const Calibration& a, const Calibration& b) {
  ASSERT_EQ(a.cameras.size(), b.cameras.size());
  EXPECT_EQ(a.adjusted, b.adjusted);
  EXPECT_EQ(a.error, b.error);
  for (size_t i = 0; i < a.cameras.size(); ++i) {
    SCOPED_TRACE("camera " + std::to_string(i));
    const Camera& camera_a = a.cameras[i];
    const Camera& camera_b = b.cameras[i];
    EXPECT_EQ(camera_a.name, camera_b.name);
    EXPECT_EQ(camera_a.section, camera_b.section);
    EXPECT_EQ(camera_a.fisheye, camera_b.fisheye);
    EXPECT_EQ(IntrinsicParameters(camera_a.intrinsics), IntrinsicParameters(camera_b.intrinsics));
    EXPECT_EQ(camera_a.intrinsics.width_px, camera_b.intrinsics.width_px);
    EXPECT_EQ(camera_a.intrinsics.height_px, camera_b.intrinsics.height_px);
    EXPECT_EQ(camera_a.cam_from_world_axis_angle_rad, camera_b.cam_from_world_axis_angle_rad);
    EXPECT_EQ(camera_a.cam_from_world.rotation.coeffs(), camera_b.cam_from_world.rotation.coeffs());
    EXPECT_EQ(camera_a.cam_from_world.translation, camera_b.cam_from_world.translation);
  }
}

TEST(CalibrationTest, ReadsThePose2SimQualisysFile) {
  const Calibration calibration = ReadCalibrationToml(kQualisysPath);
  ASSERT_EQ(calibration.cameras.size(), 4u);
  const Camera& camera = calibration.cameras[0];
  EXPECT_EQ(camera.name, "cam_01");
  EXPECT_EQ(camera.section, "cam_01");
  EXPECT_EQ(camera.intrinsics.fx, 1681.244873046875);
  EXPECT_EQ(camera.intrinsics.fy, 1681.075439453125);
  EXPECT_EQ(camera.intrinsics.cx, 532.97369384375);
  EXPECT_EQ(camera.intrinsics.cy, 948.137390140625);
  EXPECT_EQ(camera.intrinsics.width_px, 1088);
  EXPECT_EQ(camera.intrinsics.height_px, 1920);
  EXPECT_EQ(camera.intrinsics.k1, -0.000721609375);
  EXPECT_EQ(camera.intrinsics.p2, 1.078125e-05);
  EXPECT_EQ(camera.intrinsics.k3, 0.0);
  EXPECT_EQ(camera.cam_from_world_axis_angle_rad,
            Eigen::Vector3d(1.6882754799999993, 1.0483220499999997, -0.41955852000000016));
  EXPECT_EQ(camera.cam_from_world.translation,
            Eigen::Vector3d(0.3211048899999996, 0.9563320600000009, 2.8907130499999996));
  EXPECT_LT((camera.cam_from_world.AxisAngle() - camera.cam_from_world_axis_angle_rad).norm(),
            1e-14);
  EXPECT_FALSE(camera.fisheye);
  EXPECT_FALSE(calibration.adjusted);
  EXPECT_EQ(calibration.error, 0.0);
  EXPECT_TRUE(calibration.Check());

  // File order, names found; every camera sits 2.5 to 5 m from the lab origin and sees it.
  for (int i = 0; i < 4; ++i) {
    const std::string name = "cam_0" + std::to_string(i + 1);
    EXPECT_EQ(calibration.cameras[i].name, name);
    ASSERT_EQ(calibration.Find(name), &calibration.cameras[i]);
    const Camera& each = calibration.cameras[i];
    const double distance_m = CameraCenterInWorld(each).norm();
    EXPECT_GT(distance_m, 2.5) << name;
    EXPECT_LT(distance_m, 5.0) << name;
    ASSERT_TRUE(IsInFront(each, Eigen::Vector3d::Zero())) << name;
    EXPECT_TRUE(IsInImage(each.intrinsics, ProjectWorldPoint(each, Eigen::Vector3d::Zero())))
        << name;
  }
  EXPECT_EQ(calibration.Find("cam_05"), nullptr);
}

TEST(CalibrationTest, WriteThenReadIsExact) {
  const testing::ScratchFolder folder;
  const Calibration original = ReadCalibrationToml(kQualisysPath);
  const std::filesystem::path path = folder / "calibration.toml";
  WriteCalibrationToml(original, path);
  const Calibration read_back = ReadCalibrationToml(path);
  ExpectIdentical(original, read_back);
  // Writing again gives the same text.
  EXPECT_EQ(CalibrationToTomlString(read_back), ReadFileToString(path));
  // The Pose2Sim layout and number text are kept: the file is written back byte for byte.
  const std::string text = ReadFileToString(path);
  std::string original_text = ReadFileToString(kQualisysPath);
  if (original_text.back() != '\n') original_text += '\n';
  EXPECT_EQ(text, original_text);
  EXPECT_THAT(text, HasSubstr("[cam_01]\nname = \"cam_01\"\nsize = [ 1088.0, 1920.0]\n"));
  EXPECT_THAT(text, HasSubstr("matrix = [ [ 1681.244873046875, 0.0, 532.97369384375], [ 0.0, "
                              "1681.075439453125, 948.137390140625], [ 0.0, 0.0, 1.0]]\n"));
  EXPECT_THAT(text, HasSubstr("rotation = [ 1.6882754799999993, 1.0483220499999997, "
                              "-0.41955852000000016]\n"));
  EXPECT_THAT(text, HasSubstr("[metadata]\nadjusted = false\nerror = 0.0\n"));
}

TEST(CalibrationTest, RandomDoublesRoundTripExactly) {
  // Shortest round-trip formatting and toml++'s parsing must give back every bit, at any
  // magnitude; random mantissas exercise the 17th digit.
  std::mt19937 random(4242);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_real_distribution<double> exponent(-30.0, 30.0);
  const auto any_magnitude = [&]() { return unit(random) * std::pow(10.0, exponent(random)); };
  Calibration calibration;
  calibration.adjusted = true;
  calibration.error = std::abs(any_magnitude());
  for (int i = 0; i < 50; ++i) {
    Camera camera;
    camera.name = "camera " + std::to_string(i) + " \"quoted\" \\ é";
    camera.section = i % 3 == 0 ? "" : "section " + std::to_string(i);
    CameraIntrinsics& intrinsics = camera.intrinsics;
    intrinsics.fx = 1000.0 * (1.5 + unit(random));
    intrinsics.fy = std::abs(any_magnitude()) + 1e-300;
    intrinsics.cx = any_magnitude();
    intrinsics.cy = any_magnitude();
    intrinsics.k1 = any_magnitude();
    intrinsics.k2 = any_magnitude();
    intrinsics.p1 = any_magnitude();
    intrinsics.p2 = any_magnitude();
    intrinsics.k3 = i % 2 == 0 ? 0.0 : any_magnitude();
    intrinsics.width_px = 1 + static_cast<int>(random() % 8000);
    intrinsics.height_px = 1 + static_cast<int>(random() % 8000);
    camera.cam_from_world_axis_angle_rad =
        Eigen::Vector3d(unit(random), unit(random), unit(random)) * 1.8;
    camera.cam_from_world = RigidTransformd::FromAxisAngle(
        camera.cam_from_world_axis_angle_rad,
        Eigen::Vector3d(any_magnitude(), any_magnitude(), any_magnitude()));
    calibration.cameras.push_back(camera);
  }
  const testing::ScratchFolder folder;
  const std::filesystem::path path = folder / "random.toml";
  WriteCalibrationToml(calibration, path);
  Calibration read_back = ReadCalibrationToml(path);
  // Empty section keys were written as cam_NN by position.
  ASSERT_EQ(read_back.cameras.size(), calibration.cameras.size());
  EXPECT_EQ(read_back.cameras[0].section, "cam_01");
  EXPECT_EQ(read_back.cameras[3].section, "cam_04");
  EXPECT_EQ(read_back.cameras[1].section, "section 1");
  for (size_t i = 0; i < calibration.cameras.size(); i += 3) {
    read_back.cameras[i].section.clear();
  }
  ExpectIdentical(calibration, read_back);
}

TEST(CalibrationTest, ChangedPoseIsWrittenFromTheQuaternion) {
  Calibration calibration = ReadCalibrationToml(kQualisysPath);
  // A pose changed after reading (e.g. by bundle adjustment) without touching the stored vector.
  const Eigen::Vector3d new_axis_angle_rad(0.1, -0.2, 0.3);
  calibration.cameras[1].cam_from_world.rotation = AxisAngleToQuaternion(new_axis_angle_rad);
  const testing::ScratchFolder folder;
  const std::filesystem::path path = folder / "changed.toml";
  WriteCalibrationToml(calibration, path);
  const Calibration read_back = ReadCalibrationToml(path);
  EXPECT_LT((read_back.cameras[1].cam_from_world_axis_angle_rad - new_axis_angle_rad).norm(),
            1e-15);
  // The unchanged cameras still round-trip exactly.
  EXPECT_EQ(read_back.cameras[0].cam_from_world_axis_angle_rad,
            calibration.cameras[0].cam_from_world_axis_angle_rad);
}

// A valid camera section; tests replace or remove one line of it.
std::string CameraSection(const std::string& section, const std::string& name) {
  return "[" + section + "]\n" + "name = \"" + name + "\"\n" +
         "size = [ 1088.0, 1920.0]\n"
         "matrix = [ [ 1681.5, 0.0, 532.5], [ 0.0, 1681.0, 948.0], [ 0.0, 0.0, 1.0]]\n"
         "distortions = [ -0.0007, 0.002, 9.5e-06, 1.1e-05]\n"
         "rotation = [ 1.68, 1.04, -0.41]\n"
         "translation = [ 0.32, 0.95, 2.89]\n"
         "fisheye = false\n\n";
}

// `text` with the line that sets `key` replaced by `line` (removed when `line` is empty).
std::string ReplaceLine(const std::string& text, const std::string& key, const std::string& line) {
  const size_t begin = text.find("\n" + key + " = ");
  EXPECT_NE(begin, std::string::npos) << key;
  const size_t end = text.find('\n', begin + 1);
  return text.substr(0, begin + 1) + (line.empty() ? "" : line + "\n") + text.substr(end + 1);
}

TEST(CalibrationTest, AcceptsIntegersFiveCoefficientsAndExtraMetadata) {
  std::string text = CameraSection("left", "cam_a");
  text = ReplaceLine(text, "size", "size = [1088, 1920]");
  text = ReplaceLine(text, "matrix", "matrix = [[1681, 0, 532], [0, 1681, 948], [0, 0, 1]]");
  text = ReplaceLine(text, "distortions", "distortions = [0.1, 0.01, 0, 0, -0.002]");
  text = ReplaceLine(text, "fisheye", "");
  text += CameraSection("cam_7", "cam_b");
  text += "[metadata]\nadjusted = true\nerror = 0.25\nwritten_by = \"anipose\"\n";
  const testing::ScratchFolder folder;
  const Calibration calibration = ReadCalibrationToml(WriteText(folder, "integers.toml", text));
  ASSERT_EQ(calibration.cameras.size(), 2u);
  const Camera& camera = calibration.cameras[0];
  EXPECT_EQ(camera.section, "left");
  EXPECT_EQ(camera.intrinsics.width_px, 1088);
  EXPECT_EQ(camera.intrinsics.height_px, 1920);
  EXPECT_EQ(camera.intrinsics.fx, 1681.0);
  EXPECT_EQ(camera.intrinsics.cy, 948.0);
  EXPECT_EQ(camera.intrinsics.k3, -0.002);
  EXPECT_EQ(calibration.cameras[1].section, "cam_7");
  EXPECT_TRUE(calibration.adjusted);
  EXPECT_EQ(calibration.error, 0.25);

  // Section keys survive a round trip, and a used k3 is written as a fifth coefficient.
  const std::filesystem::path path = folder / "written.toml";
  WriteCalibrationToml(calibration, path);
  EXPECT_THAT(ReadFileToString(path),
              AllOf(HasSubstr("[left]\n"), HasSubstr("[cam_7]\n"),
                    HasSubstr("distortions = [ 0.1, 0.01, 0.0, 0.0, -0.002]\n")));
  ExpectIdentical(calibration, ReadCalibrationToml(path));
}

TEST(CalibrationTest, SectionsKeepFileOrder) {
  const std::string text = CameraSection("cam_10", "ten") + CameraSection("cam_02", "two") +
                           CameraSection("alpha", "alpha");
  const testing::ScratchFolder folder;
  const Calibration calibration = ReadCalibrationToml(WriteText(folder, "order.toml", text));
  ASSERT_EQ(calibration.cameras.size(), 3u);
  EXPECT_EQ(calibration.cameras[0].name, "ten");
  EXPECT_EQ(calibration.cameras[1].name, "two");
  EXPECT_EQ(calibration.cameras[2].name, "alpha");
}

TEST(CalibrationTest, WriteRejectsAnInvalidCalibration) {
  Calibration calibration = ReadCalibrationToml(kQualisysPath);
  calibration.cameras[1].section = "cam_01";  // duplicate section key
  EXPECT_THROW(CalibrationToTomlString(calibration), std::invalid_argument);
  EXPECT_THROW(CalibrationToTomlString(Calibration()), std::invalid_argument);
}

TEST(CalibrationTest, MissingFileIsAnInputError) {
  const std::string path = "/nonexistent/folder/missing_calibration.toml";
  try {
    ReadCalibrationToml(path);
    FAIL() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), HasSubstr("missing_calibration.toml"));
  }
}

// A tracker reading a rig with one broken camera leaves that camera out and says why.
TEST(CalibrationTest, LenientReadLeavesOutABrokenCameraAndSaysWhy) {
  const testing::ScratchFolder folder;
  const std::string broken =
      ReplaceLine(CameraSection("cam_02", "cam02"), "translation", "translation = [nan, 0.0, 1.0]");
  const std::filesystem::path path =
      WriteText(folder, "one_broken.toml", CameraSection("cam_01", "cam01") + broken + CameraSection("cam_03", "cam03"));
  EXPECT_THROW(ReadCalibrationToml(path), InputError);
  std::vector<std::string> rejected;
  const Calibration calibration = ReadCalibrationToml(path, &rejected);
  ASSERT_EQ(calibration.cameras.size(), 2u);
  EXPECT_EQ(calibration.cameras[0].name, "cam01");
  EXPECT_EQ(calibration.cameras[1].name, "cam03");
  ASSERT_EQ(rejected.size(), 1u);
  EXPECT_THAT(rejected[0], AllOf(HasSubstr("one_broken.toml"), HasSubstr("[cam_02]"), HasSubstr("translation"),
                                 HasSubstr("finite")));
  // Every camera broken: still an error, naming the file and the first problem.
  const std::filesystem::path all_broken = WriteText(folder, "all_broken.toml", broken);
  rejected.clear();
  try {
    ReadCalibrationToml(all_broken, &rejected);
    ADD_FAILURE() << "expected InputError";
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), AllOf(HasSubstr("all_broken.toml"), HasSubstr("no usable camera"), HasSubstr("finite")));
  }
}

// One malformed file and the words its error message must contain (besides the file name).
struct BadInput {
  std::string test_name;
  std::string text;
  std::vector<std::string> expected_substrings;
};

// Names the case in gtest's output instead of dumping its bytes.
void PrintTo(const BadInput& bad_input, std::ostream* stream) { *stream << bad_input.test_name; }

std::string Valid() { return CameraSection("cam_01", "cam01"); }

std::vector<BadInput> BadInputs() {
  return {
      {"SyntaxError", "[cam_01\nname = \"cam01\"\n", {"invalid TOML", ":1:"}},
      {"SyntaxErrorLine", Valid() + "oops = [1, 2\n", {"invalid TOML", ":10:"}},
      {"MissingName", ReplaceLine(Valid(), "name", ""), {"[cam_01]", "name", "missing"}},
      {"MissingMatrix", ReplaceLine(Valid(), "matrix", ""), {"[cam_01]", "matrix", "missing"}},
      {"MissingDistortions", ReplaceLine(Valid(), "distortions", ""),
       {"[cam_01]", "distortions", "missing"}},
      {"MissingRotation", ReplaceLine(Valid(), "rotation", ""), {"[cam_01]", "rotation"}},
      {"MissingTranslation", ReplaceLine(Valid(), "translation", ""),
       {"[cam_01]", "translation", "missing"}},
      {"MissingSize", ReplaceLine(Valid(), "size", ""), {"[cam_01]", "size", "missing"}},
      {"NameNotString", ReplaceLine(Valid(), "name", "name = 3"), {"name", "string"}},
      {"EmptyName", ReplaceLine(Valid(), "name", "name = \"\""), {"name", "non-empty"}},
      {"DuplicateName", Valid() + CameraSection("cam_02", "cam01"),
       {"[cam_02]", "name", "cam01"}},
      {"RotationTooShort", ReplaceLine(Valid(), "rotation", "rotation = [1.0, 2.0]"),
       {"[cam_01]", "rotation", "Rodrigues"}},
      {"TranslationTooLong", ReplaceLine(Valid(), "translation", "translation = [1, 2, 3, 4]"),
       {"translation", "metres"}},
      {"ThreeDistortions", ReplaceLine(Valid(), "distortions", "distortions = [0.1, 0.2, 0.3]"),
       {"distortions", "4 or 5"}},
      {"SixDistortions",
       ReplaceLine(Valid(), "distortions", "distortions = [0.1, 0.2, 0.3, 0, 0, 0]"),
       {"distortions", "4 or 5"}},
      {"DistortionsNotArray", ReplaceLine(Valid(), "distortions", "distortions = 0.1"),
       {"distortions", "4 or 5"}},
      {"NonNumericSize", ReplaceLine(Valid(), "size", "size = [\"wide\", 1920]"),
       {"size", "number", "wide"}},
      {"NonNumericRotation", ReplaceLine(Valid(), "rotation", "rotation = [1.0, true, 0.0]"),
       {"rotation", "element 1", "number"}},
      {"NanTranslation", ReplaceLine(Valid(), "translation", "translation = [nan, 0.0, 1.0]"),
       {"translation", "finite"}},
      {"InfiniteFocal",
       ReplaceLine(Valid(), "matrix", "matrix = [[inf, 0, 5], [0, 100, 5], [0, 0, 1]]"),
       {"matrix", "row 0 element 0", "finite"}},
      {"NegativeInfiniteDistortion",
       ReplaceLine(Valid(), "distortions", "distortions = [-inf, 0, 0, 0]"),
       {"distortions", "finite"}},
      {"Skew", ReplaceLine(Valid(), "matrix", "matrix = [[100, 0.5, 5], [0, 100, 5], [0, 0, 1]]"),
       {"matrix", "skew"}},
      {"BadBottomRow",
       ReplaceLine(Valid(), "matrix", "matrix = [[100, 0, 5], [0, 100, 5], [0, 0, 2]]"),
       {"matrix", "[0.0, 0.0, 1.0]"}},
      {"NonZeroBelowDiagonal",
       ReplaceLine(Valid(), "matrix", "matrix = [[100, 0, 5], [3, 100, 5], [0, 0, 1]]"),
       {"matrix", "zeros"}},
      {"MatrixTwoRows", ReplaceLine(Valid(), "matrix", "matrix = [[100, 0, 5], [0, 100, 5]]"),
       {"matrix", "3x3"}},
      {"MatrixShortRow",
       ReplaceLine(Valid(), "matrix", "matrix = [[100, 0, 5], [0, 100], [0, 0, 1]]"),
       {"matrix", "row 1"}},
      {"MatrixFlat", ReplaceLine(Valid(), "matrix", "matrix = [100, 0, 5, 0, 100, 5, 0, 0, 1]"),
       {"matrix", "3x3"}},
      {"ZeroFocal", ReplaceLine(Valid(), "matrix", "matrix = [[0, 0, 5], [0, 100, 5], [0, 0, 1]]"),
       {"matrix", "positive focal"}},
      {"NegativeFocal",
       ReplaceLine(Valid(), "matrix", "matrix = [[100, 0, 5], [0, -100, 5], [0, 0, 1]]"),
       {"matrix", "positive focal"}},
      {"ZeroWidth", ReplaceLine(Valid(), "size", "size = [0, 1920]"), {"size", "positive"}},
      {"NegativeHeight", ReplaceLine(Valid(), "size", "size = [1088.0, -1.0]"),
       {"size", "positive"}},
      {"FractionalSize", ReplaceLine(Valid(), "size", "size = [1088.5, 1920.0]"),
       {"size", "whole"}},
      {"Fisheye", ReplaceLine(Valid(), "fisheye", "fisheye = true"),
       {"[cam_01]", "fisheye", "not supported"}},
      {"FisheyeNotBool", ReplaceLine(Valid(), "fisheye", "fisheye = \"no\""),
       {"fisheye", "true or false"}},
      {"UnknownKey", Valid() + "focal_length = 1681.0\n", {"[cam_01]", "focal_length", "unknown"}},
      {"TwoUnknownKeys", ReplaceLine(Valid(), "rotation", "rotaton = [0, 0, 0]\nskew = 0"),
       {"rotaton", "skew", "unknown keys"}},
      {"UnknownSubTable", Valid() + "[cam_01.extra]\nx = 1\n", {"[cam_01]", "extra", "unknown"}},
      {"TopLevelKey", "version = 2\n" + Valid(), {"version", "sections"}},
      {"NoCameras", "[metadata]\nadjusted = false\nerror = 0.0\n", {"no camera"}},
      {"EmptyFile", "", {"no camera"}},
      {"MetadataNotTable", "metadata = 1\n" + Valid(), {"metadata", "sections"}},
      {"MetadataAdjustedNotBool", Valid() + "[metadata]\nadjusted = 1\n",
       {"[metadata]", "adjusted", "true or false"}},
      {"MetadataErrorNotNumber", Valid() + "[metadata]\nerror = \"small\"\n",
       {"[metadata]", "error", "number"}},
      {"MetadataErrorNegative", Valid() + "[metadata]\nerror = -1.0\n",
       {"[metadata]", "error", "non-negative"}},
  };
}

class CalibrationBadInputTest : public ::testing::TestWithParam<BadInput> {};

TEST_P(CalibrationBadInputTest, ThrowsInputErrorNamingFileAndKey) {
  const BadInput& bad_input = GetParam();
  const testing::ScratchFolder folder;
  const std::string file_name = "bad_" + bad_input.test_name + ".toml";
  const std::filesystem::path path = WriteText(folder, file_name, bad_input.text);
  try {
    ReadCalibrationToml(path);
    ADD_FAILURE() << "expected InputError for:\n" << bad_input.text;
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), HasSubstr(file_name));
    for (const std::string& expected : bad_input.expected_substrings) {
      EXPECT_THAT(error.what(), HasSubstr(expected));
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Malformed, CalibrationBadInputTest, ::testing::ValuesIn(BadInputs()),
                         [](const ::testing::TestParamInfo<BadInput>& param_info) {
                           return param_info.param.test_name;
                         });

}  // namespace
}  // namespace mocap
