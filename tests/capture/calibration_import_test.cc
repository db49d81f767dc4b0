#include "capture/calibration_import.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>

#include "core/error.h"
#include "core/file_util.h"
#include "core/rotation.h"
#include "tests/capture/test_folder.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;

const char kQualisysPath[] = MOCAP_SOURCE_DIR "/data/pose2sim/calibration/Calib.qca.txt";
const char kLabTomlPath[] = MOCAP_SOURCE_DIR "/data/pose2sim/calibration/Calib_qualisys.toml";

using CalibrationImportTest = testing::TestFolderTest;

// Two cameras with every intrinsic non-trivial and poses far from identity.
Calibration KnownCalibration() {
  Calibration calibration;
  for (int i = 0; i < 2; ++i) {
    Camera camera;
    camera.name = i == 0 ? "1" : "side_cam";
    camera.intrinsics.fx = 1500.123456789 + 10 * i;
    camera.intrinsics.fy = 1498.987654321 + 10 * i;
    camera.intrinsics.cx = 960.5 - 3.25 * i;
    camera.intrinsics.cy = 540.25 + 1.5 * i;
    camera.intrinsics.k1 = -0.123456789;
    camera.intrinsics.k2 = 0.0456 * (i + 1);
    camera.intrinsics.p1 = 0.00123;
    camera.intrinsics.p2 = -0.00045;
    camera.intrinsics.k3 = -0.0078 * (i + 1);
    camera.intrinsics.width_px = 1920;
    camera.intrinsics.height_px = 1080 + 8 * i;
    const Eigen::Vector3d axis_angle_rad(0.3 + i, -1.2, 2.1 - 0.5 * i);
    camera.cam_from_world = RigidTransformd::FromAxisAngle(
        axis_angle_rad, Eigen::Vector3d(0.123456789, -1.5 + i, 3.75));
    camera.cam_from_world_axis_angle_rad = axis_angle_rad;
    calibration.cameras.push_back(camera);
  }
  return calibration;
}

// Which EasyMocap keys WriteEasyMocap leaves out, to make broken files.
struct EasyMocapOmissions {
  bool rodrigues = false;
  bool rotation_matrix = false;
  bool translation = false;
  bool intrinsic_matrix = false;
  bool image_size = false;
};

// Omissions with the named keys left out.
EasyMocapOmissions Omit(bool rodrigues, bool rotation_matrix, bool translation,
                        bool intrinsic_matrix, bool image_size = false) {
  EasyMocapOmissions omissions;
  omissions.rodrigues = rodrigues;
  omissions.rotation_matrix = rotation_matrix;
  omissions.translation = translation;
  omissions.intrinsic_matrix = intrinsic_matrix;
  omissions.image_size = image_size;
  return omissions;
}

// intri.yml and extri.yml of `calibration` as EasyMocap writes them (cv::FileStorage).
void WriteEasyMocap(const Calibration& calibration, const fs::path& folder,
                    const EasyMocapOmissions& omit = {}) {
  cv::FileStorage intri((folder / "intri.yml").string(), cv::FileStorage::WRITE);
  cv::FileStorage extri((folder / "extri.yml").string(), cv::FileStorage::WRITE);
  for (cv::FileStorage* storage : {&intri, &extri}) {
    *storage << "names" << "[";
    for (const Camera& camera : calibration.cameras) *storage << camera.name;
    *storage << "]";
  }
  for (const Camera& camera : calibration.cameras) {
    const CameraIntrinsics& in = camera.intrinsics;
    const cv::Mat k = (cv::Mat_<double>(3, 3) << in.fx, 0, in.cx, 0, in.fy, in.cy, 0, 0, 1);
    const cv::Mat dist = (cv::Mat_<double>(1, 5) << in.k1, in.k2, in.p1, in.p2, in.k3);
    if (!omit.intrinsic_matrix) intri << "K_" + camera.name << k;
    intri << "dist_" + camera.name << dist;
    if (!omit.image_size) {
      intri << "H_" + camera.name << in.height_px << "W_" + camera.name << in.width_px;
    }
    cv::Mat rodrigues;
    cv::Mat rotation;
    cv::Mat translation;
    cv::eigen2cv(Eigen::Vector3d(camera.cam_from_world.AxisAngle()), rodrigues);
    cv::eigen2cv(Eigen::Matrix3d(camera.cam_from_world.RotationMatrix()), rotation);
    cv::eigen2cv(Eigen::Vector3d(camera.cam_from_world.translation), translation);
    if (!omit.rodrigues) extri << "R_" + camera.name << rodrigues;
    if (!omit.rotation_matrix) extri << "Rot_" + camera.name << rotation;
    if (!omit.translation) extri << "T_" + camera.name << translation;
  }
}

// Largest difference between two cameras' projections of a few points in front of `a`.
void ExpectSameCamera(const Camera& a, const Camera& b, double tolerance) {
  EXPECT_EQ(a.name, b.name);
  const CameraIntrinsics& x = a.intrinsics;
  const CameraIntrinsics& y = b.intrinsics;
  EXPECT_EQ(x.width_px, y.width_px);
  EXPECT_EQ(x.height_px, y.height_px);
  for (auto [p, q] : {std::pair{x.fx, y.fx}, {x.fy, y.fy}, {x.cx, y.cx}, {x.cy, y.cy},
                      {x.k1, y.k1}, {x.k2, y.k2}, {x.p1, y.p1}, {x.p2, y.p2}, {x.k3, y.k3}}) {
    EXPECT_NEAR(p, q, tolerance);
  }
  EXPECT_LT((a.cam_from_world.RotationMatrix() - b.cam_from_world.RotationMatrix())
                .cwiseAbs()
                .maxCoeff(),
            tolerance);
  EXPECT_LT((a.cam_from_world.translation - b.cam_from_world.translation).cwiseAbs().maxCoeff(),
            tolerance);
}

TEST_F(CalibrationImportTest, EasyMocapRoundTripIsExact) {
  const Calibration known = KnownCalibration();
  WriteEasyMocap(known, folder_);
  const Calibration imported = ImportCalibration(folder_);
  ASSERT_EQ(imported.cameras.size(), 2u);
  for (int i = 0; i < 2; ++i) ExpectSameCamera(known.cameras[i], imported.cameras[i], 1e-9);
  // The same through the file name, and with only one of the two rotations written.
  WriteEasyMocap(known, folder_, Omit(true, false, false, false));
  ExpectSameCamera(known.cameras[1], ImportCalibration(folder_ / "extri.yml").cameras[1], 1e-9);
  WriteEasyMocap(known, folder_, Omit(false, true, false, false));
  ExpectSameCamera(known.cameras[0], ImportCalibration(folder_ / "intri.yml").cameras[0], 1e-9);
  // And it writes as calibration.toml that reads back the same.
  WriteCalibrationToml(imported, folder_ / "calibration.toml");
  const Calibration reread = ReadCalibrationToml(folder_ / "calibration.toml");
  for (int i = 0; i < 2; ++i) ExpectSameCamera(known.cameras[i], reread.cameras[i], 1e-9);
}

// Calls `import` and returns the InputError's message (failing when none is thrown).
std::string InputErrorOf(const std::function<void()>& import) {
  try {
    import();
  } catch (const InputError& error) {
    return error.what();
  }
  ADD_FAILURE() << "expected an InputError";
  return "";
}

TEST_F(CalibrationImportTest, BrokenEasyMocapFilesNameFileCameraAndProblem) {
  const Calibration known = KnownCalibration();
  WriteEasyMocap(known, folder_, Omit(false, false, true, false));
  EXPECT_THAT(InputErrorOf([&] { ImportCalibration(folder_); }),
              AllOf(HasSubstr("extri.yml"), HasSubstr("camera '1'"), HasSubstr("T_1 is missing")));
  WriteEasyMocap(known, folder_, Omit(false, false, false, true));
  EXPECT_THAT(InputErrorOf([&] { ImportCalibration(folder_); }),
              AllOf(HasSubstr("intri.yml"), HasSubstr("camera '1'"), HasSubstr("K_1 is missing")));
  WriteEasyMocap(known, folder_, Omit(true, true, false, false));
  EXPECT_THAT(InputErrorOf([&] { ImportCalibration(folder_); }),
              AllOf(HasSubstr("extri.yml"), HasSubstr("neither R_1 nor Rot_1")));

  // No W_/H_: an error unless a size is given for such cameras.
  WriteEasyMocap(known, folder_, Omit(false, false, false, false, true));
  EXPECT_THAT(InputErrorOf([&] { ImportCalibration(folder_); }),
              AllOf(HasSubstr("intri.yml"), HasSubstr("camera '1'"), HasSubstr("image size")));
  CalibrationImportOptions options;
  options.easymocap.width_px_when_missing = 1280;
  options.easymocap.height_px_when_missing = 720;
  EXPECT_EQ(ImportCalibration(folder_, options).cameras.at(1).intrinsics.height_px, 720);

  // A non-finite focal length.
  Calibration with_nan = known;
  with_nan.cameras[1].intrinsics.fx = std::nan("");
  WriteEasyMocap(with_nan, folder_);
  EXPECT_THAT(InputErrorOf([&] { ImportCalibration(folder_); }),
              AllOf(HasSubstr("intri.yml"), HasSubstr("camera 'side_cam'"),
                    HasSubstr("non-finite")));

  // Not YAML at all, and a missing file.
  Write("intri.yml", "%YAML:1.0\n---\nnames: [ \"1\"\nK_1: {{{\n");
  EXPECT_THAT(InputErrorOf([&] { ImportCalibration(folder_); }),
              AllOf(HasSubstr("intri.yml"), HasSubstr("malformed")));
  WriteEasyMocap(known, folder_);
  fs::remove(folder_ / "extri.yml");
  EXPECT_THAT(InputErrorOf([&] { ImportEasyMocap(folder_ / "intri.yml", folder_ / "extri.yml"); }),
              AllOf(HasSubstr("extri.yml"), HasSubstr("no such file")));
}

// Camera names compared without '_': the laboratory's toml says "cam_01", the .qca serial and
// the videos say "cam01".
std::string WithoutUnderscores(std::string name) {
  name.erase(std::remove(name.begin(), name.end(), '_'), name.end());
  return name;
}

TEST_F(CalibrationImportTest, QualisysReproducesTheLaboratoryToml) {
  CalibrationImportOptions options;
  options.qualisys.distortion_in_sub_pixel_units = true;  // as Pose2Sim converts
  const Calibration imported = ImportCalibration(kQualisysPath, options);
  const Calibration lab = ReadCalibrationToml(kLabTomlPath);
  ASSERT_EQ(imported.cameras.size(), lab.cameras.size());
  double focal_px = 0, principal_point_px = 0, distortion = 0, rotation = 0, translation_m = 0;
  double rodrigues_rad = 0;
  for (size_t i = 0; i < lab.cameras.size(); ++i) {
    const Camera& ours = imported.cameras[i];
    const Camera& theirs = lab.cameras[i];
    EXPECT_EQ(ours.name, WithoutUnderscores(theirs.name));
    EXPECT_EQ(ours.intrinsics.width_px, theirs.intrinsics.width_px);
    EXPECT_EQ(ours.intrinsics.height_px, theirs.intrinsics.height_px);
    const CameraIntrinsics& a = ours.intrinsics;
    const CameraIntrinsics& b = theirs.intrinsics;
    focal_px = std::max({focal_px, std::abs(a.fx - b.fx), std::abs(a.fy - b.fy)});
    principal_point_px = std::max({principal_point_px, std::abs(a.cx - b.cx),
                                   std::abs(a.cy - b.cy)});
    distortion = std::max({distortion, std::abs(a.k1 - b.k1), std::abs(a.k2 - b.k2),
                           std::abs(a.p1 - b.p1), std::abs(a.p2 - b.p2), std::abs(a.k3 - b.k3)});
    rotation = std::max(rotation, (ours.cam_from_world.RotationMatrix() -
                                   theirs.cam_from_world.RotationMatrix())
                                      .cwiseAbs()
                                      .maxCoeff());
    rodrigues_rad = std::max(rodrigues_rad, (ours.cam_from_world_axis_angle_rad -
                                             theirs.cam_from_world_axis_angle_rad)
                                                .cwiseAbs()
                                                .maxCoeff());
    translation_m = std::max(translation_m, (ours.cam_from_world.translation -
                                             theirs.cam_from_world.translation)
                                                .cwiseAbs()
                                                .maxCoeff());
  }
  std::printf("largest differences to Calib_qualisys.toml: focal %.3g px, principal point %.3g px, "
              "distortion %.3g, rotation matrix entries %.3g, Rodrigues %.3g rad, "
              "translation %.3g m\n",
              focal_px, principal_point_px, distortion, rotation, rodrigues_rad, translation_m);
  // Measured: 0 px, 0 px, 0, 8.9e-16, 8.9e-16 rad, 5.6e-16 m. The .qca was written from this toml
  // by Pose2Sim's calib_toml_to_qca (intrinsics and distortion times 64, pose inverted and
  // flipped, printed with 17 digits), so only double rounding remains.
  EXPECT_LT(focal_px, 1e-12);
  EXPECT_LT(principal_point_px, 1e-12);
  EXPECT_LT(distortion, 1e-15);
  EXPECT_LT(rotation, 1e-12);
  EXPECT_LT(rodrigues_rad, 1e-12);
  EXPECT_LT(translation_m, 1e-12);
}

TEST_F(CalibrationImportTest, QualisysDistortionIsPlainByDefault) {
  const Calibration imported = ImportCalibration(kQualisysPath);
  EXPECT_DOUBLE_EQ(imported.cameras.at(0).intrinsics.k1, -0.046183);
  EXPECT_DOUBLE_EQ(imported.cameras.at(0).intrinsics.p2, 0.00069);
}

TEST_F(CalibrationImportTest, QualisysCamerasInNaturalOrderOfSerialsVideoCamerasOnly) {
  std::string text = ReadFileToString(kQualisysPath);
  text.replace(text.find("serial=\"cam01\""), 14, "serial=\"cam10\"");
  text.replace(text.find("serial=\"cam02\""), 14, "serial=\"cam2\"");
  text.replace(text.find("model=\"none\" point-count=\"999999999\" serial=\"cam03\""), 12,
               "model=\"Miqus M3\"");
  const Calibration imported = ImportCalibration(Write("renamed.qca.txt", text));
  ASSERT_EQ(imported.cameras.size(), 3u);  // cam03 is a marker camera now
  EXPECT_EQ(imported.cameras[0].name, "cam2");
  EXPECT_EQ(imported.cameras[1].name, "cam04");
  EXPECT_EQ(imported.cameras[2].name, "cam10");
}

TEST_F(CalibrationImportTest, BrokenQualisysFilesNameFileCameraAndProblem) {
  const std::string original = ReadFileToString(kQualisysPath);
  // Replaces the first `from` of the real file by `to` and imports it.
  const auto import_edited = [&](const std::string& from, const std::string& to) {
    std::string text = original;
    const size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
    const fs::path path = Write("edited.qca.txt", text);
    return InputErrorOf([&] { ImportCalibration(path); });
  };
  EXPECT_THAT(import_edited("</cameras>", ""),
              AllOf(HasSubstr("edited.qca.txt:39: malformed XML"), HasSubstr("Premature end")));
  EXPECT_THAT(import_edited(" x=\"1460.2323709212087\"", ""),
              AllOf(HasSubstr("edited.qca.txt"), HasSubstr("camera 'cam01'"),
                    HasSubstr("<transform> x is missing")));
  EXPECT_THAT(import_edited("focalLengthU=\"107118.695313\"", "focalLengthU=\"nan\""),
              AllOf(HasSubstr("camera 'cam02'"), HasSubstr("focalLengthU: non-finite")));
  EXPECT_THAT(import_edited("centerPointV=\"61120.328125\"", "centerPointV=\"6l120\""),
              AllOf(HasSubstr("camera 'cam03'"), HasSubstr("expected a number")));
  EXPECT_THAT(import_edited("r11=\"0.2586331447643361\"", "r11=\"0.9\""),
              AllOf(HasSubstr("camera 'cam04'"), HasSubstr("not a rotation matrix")));
  EXPECT_THAT(import_edited("serial=\"cam02\" viewrotation=\"0\"",
                            "serial=\"cam02\" viewrotation=\"90\""),
              AllOf(HasSubstr("camera 'cam02'"), HasSubstr("viewrotation 90")));
  EXPECT_THAT(InputErrorOf([&] { ImportCalibration(folder_ / "absent.qca.txt"); }),
              AllOf(HasSubstr("absent.qca.txt"), HasSubstr("no such file")));
  EXPECT_THAT(InputErrorOf([&] { ImportCalibration(Write("rig.json", "{}")); }),
              AllOf(HasSubstr("rig.json"), HasSubstr("unknown calibration format")));
}

}  // namespace
}  // namespace mocap
