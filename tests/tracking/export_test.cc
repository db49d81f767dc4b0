// Round trips of the exports (BVH through our reader, glb through tinygltf's loader, TRC through
// ours, the analysis JSON), and the real-client check: Blender imports BVH and glb headless.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <tiny_gltf.h>

#include "capture/camera_rig.h"
#include "capture/sequence.h"
#include "capture/sequence_render.h"
#include "core/error.h"
#include "core/file_util.h"
#include "model/body_state.h"
#include "model/bvh.h"
#include "model/model_io.h"
#include "model/pose_io.h"
#include "model/retarget.h"
#include "tests/scratch_folder.h"
#include "tracking/export_bvh.h"
#include "tracking/export_gltf.h"
#include "tracking/export_track.h"
#include "tracking/export_trc.h"
#include "tracking/overlay.h"
#include "tracking/track_plots.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;

const fs::path kSource(MOCAP_SOURCE_DIR);
constexpr int kFrames = 12;
constexpr int kFirstFrame = 3;
constexpr int kFrameWithoutPose = 7;  // written as "no silhouette", no body
constexpr double kFps = 30;

const BodyModel& DefaultModel() {
  static const BodyModel model = ReadBodyModel(kSource / "data" / "models" / "default.mbm");
  return model;
}

// A track folder written as the tracker writes one: a walk retargeted onto a scaled body,
// frames kFirstFrame.., one frame without a pose, summary.json with fps and the final body.
struct TestTrack {
  fs::path folder;
  BodyShape shape;
  std::map<int, Pose> poses;  // by frame, posed frames only
  std::vector<Pose> sequence_poses;  // every frame from 0, for rendering the sequence
};

const TestTrack& WalkTrack() {
  // Written once per test program, which removes the folder when it ends (the tests add their
  // exports to it); the folder is named after the test that first asks for it.
  static const testing::ScratchFolder folder("walk_track");
  static const TestTrack track = [] {
    const BodyModel& model = DefaultModel();
    TestTrack result;
    result.folder = folder.Path();
    result.shape = BodyShape::Mean(model);
    result.shape.bone_lengths_m *= 1.04;
    const RetargetedClip clip =
        RetargetClipFile((kSource / "data" / "motion" / "cmu" / "12_03_walk.bvh").string(), model, result.shape, kFps);
    // Poses of sequence frames 0 .. kFirstFrame + kFrames - 1; the track holds the last kFrames.
    result.sequence_poses.assign(clip.poses.begin(), clip.poses.begin() + kFirstFrame + kFrames);
    CentreMotion(Eigen::Vector2d(0.4, -0.3), &result.sequence_poses);
    const std::vector<Pose> poses(result.sequence_poses.begin() + kFirstFrame, result.sequence_poses.end());
    nlohmann::json lengths = nlohmann::json::object();
    for (int bone = 0; bone < model.NumBones(); ++bone) lengths[model.Tree().Name(bone)] = result.shape.bone_lengths_m[bone];
    for (int i = 0; i < kFrames; ++i) {
      const int frame = kFirstFrame + i;
      nlohmann::json json;
      if (frame == kFrameWithoutPose) {
        json = {{"frame", frame}, {"time_s", frame / kFps}, {"units", "m"}, {"fit", {{"status", "no silhouette"}}}};
      } else {
        json = FramePoseJson(model, FramePose{frame, frame / kFps, result.shape, poses[i]});
        json["fit"] = {{"status", "ok"}, {"cost", 1.5}, {"silhouette_iou", {0.9, 0.8}}};
        json["contacts"] = {{"LeftFoot", i % 2 == 0}, {"RightFoot", true}};
        result.poses[frame] = poses[i];
      }
      WriteFileAtomically(result.folder / "poses" / FrameFileName(frame, "json"), json.dump(1));
    }
    const nlohmann::json summary = {{"fps", kFps}, {"bone_lengths", lengths}, {"shape", std::vector<double>(10, 0.0)}};
    WriteFileAtomically(result.folder / "summary.json", summary.dump(1));
    return result;
  }();
  return track;
}

// The bone heads the clip's frame `frame` (from kFirstFrame) should show: the pose of that
// frame, or of the last posed frame before it.
Eigen::Matrix3Xd ExpectedJoints(int frame) {
  const TestTrack& track = WalkTrack();
  auto posed = track.poses.upper_bound(frame);
  --posed;
  return JointPositions(DefaultModel(), track.shape, posed->second);
}

TEST(ExportTrackTest, ReadsTheTrackAndHoldsFramesWithoutPose) {
  const ExportTrack track = ReadExportTrack(DefaultModel(), WalkTrack().folder);
  ASSERT_EQ(track.frames.size(), static_cast<size_t>(kFrames));
  EXPECT_DOUBLE_EQ(track.fps, kFps);
  EXPECT_NEAR((track.shape.bone_lengths_m - WalkTrack().shape.bone_lengths_m).norm(), 0, 1e-12);
  EXPECT_FALSE(track.frames[kFrameWithoutPose - kFirstFrame].has_pose);
  EXPECT_EQ(track.frames[kFrameWithoutPose - kFirstFrame].status, "no silhouette");
  EXPECT_NEAR(track.frames[0].mean_silhouette_iou, 0.85, 1e-12);
  EXPECT_TRUE(track.frames[0].contacts.at("LeftFoot"));
  const PoseClip clip = PoseClipOf(track);
  EXPECT_EQ(clip.first_frame, kFirstFrame);
  ASSERT_EQ(clip.poses.size(), static_cast<size_t>(kFrames));
  EXPECT_EQ(clip.held_frames, std::vector<int>{kFrameWithoutPose});
}

TEST(ExportTrackTest, BvhRoundTripGivesTheJointsBack) {
  const BodyModel& model = DefaultModel();
  const PoseClip clip = PoseClipOf(ReadExportTrack(model, WalkTrack().folder));
  const fs::path path = WalkTrack().folder / "walk.bvh";
  WriteBvh(BvhOfClip(model, clip), path);
  const BvhMotion motion = ReadBvh(path);
  ASSERT_EQ(motion.NumFrames(), kFrames);
  EXPECT_NEAR(motion.frame_time_s, 1.0 / kFps, 1e-12);
  ASSERT_EQ(static_cast<int>(motion.joints.size()), model.NumBones());
  // The offsets are the subject's rest skeleton: a child's offset length is its parent's bone
  // length where the child sits at the parent's tail (the shin hangs from the thigh's tail).
  const int shin = *motion.FindJoint("LeftLeg");
  EXPECT_NEAR(motion.joints[shin].offset.norm(),
              WalkTrack().shape.bone_lengths_m[*model.Tree().Find("LeftUpLeg")], 1e-9);
  double worst_m = 0;
  for (int f = 0; f < kFrames; ++f) {
    const std::vector<Eigen::Vector3d> joints_in_file = GlobalJointPositions(motion, f);
    const Eigen::Matrix3Xd expected = ExpectedJoints(kFirstFrame + f);
    for (size_t j = 0; j < motion.joints.size(); ++j) {
      const int bone = *model.Tree().Find(motion.joints[j].name);
      worst_m = std::max(worst_m, (WorldFromYUp() * joints_in_file[j] - expected.col(bone)).norm());
    }
  }
  // Shortest round-trip numbers; what is left is the Euler decomposition's rounding.
  EXPECT_LT(worst_m, 1e-9);
  std::printf("BVH round trip: %d frames, worst joint error %.3g m\n", motion.NumFrames(), worst_m);
}

// Global transform (4x4) of every node of a loaded glTF scene, with the animation sampled at key
// `key` (LINEAR keys at the frames, so the key values are the frame's).
std::vector<Eigen::Matrix4d> NodeTransformsAtKey(const tinygltf::Model& gltf, int key) {
  auto floats = [&](int accessor_index) {
    const tinygltf::Accessor& accessor = gltf.accessors[accessor_index];
    const tinygltf::BufferView& view = gltf.bufferViews[accessor.bufferView];
    return reinterpret_cast<const float*>(gltf.buffers[view.buffer].data.data() + view.byteOffset + accessor.byteOffset);
  };
  std::vector<std::vector<double>> rotations(gltf.nodes.size()), translations(gltf.nodes.size());
  for (size_t n = 0; n < gltf.nodes.size(); ++n) {
    rotations[n] = gltf.nodes[n].rotation;
    translations[n] = gltf.nodes[n].translation;
  }
  for (const tinygltf::AnimationChannel& channel : gltf.animations[0].channels) {
    const float* values = floats(gltf.animations[0].samplers[channel.sampler].output);
    if (channel.target_path == "rotation") {
      rotations[channel.target_node].assign(values + 4 * key, values + 4 * key + 4);
    } else if (channel.target_path == "translation") {
      translations[channel.target_node].assign(values + 3 * key, values + 3 * key + 3);
    }
  }
  std::vector<Eigen::Matrix4d> global(gltf.nodes.size(), Eigen::Matrix4d::Identity());
  std::function<void(int, const Eigen::Matrix4d&)> visit = [&](int node, const Eigen::Matrix4d& parent) {
    Eigen::Matrix4d local = Eigen::Matrix4d::Identity();
    if (rotations[node].size() == 4) {
      local.topLeftCorner<3, 3>() =
          Eigen::Quaterniond(rotations[node][3], rotations[node][0], rotations[node][1], rotations[node][2])
              .normalized()
              .toRotationMatrix();
    }
    if (translations[node].size() == 3) local.topRightCorner<3, 1>() << translations[node][0], translations[node][1], translations[node][2];
    global[node] = parent * local;
    for (int child : gltf.nodes[node].children) visit(child, global[node]);
  };
  for (int node : gltf.scenes[0].nodes) visit(node, Eigen::Matrix4d::Identity());
  return global;
}

TEST(ExportTrackTest, GlbReloadsWithTinygltfAndGivesTheJointsAndMeshBack) {
  const BodyModel& model = DefaultModel();
  const PoseClip clip = PoseClipOf(ReadExportTrack(model, WalkTrack().folder));
  const fs::path path = WalkTrack().folder / "walk.glb";
  const GlbStats stats = WriteGlb(model, clip, path);
  tinygltf::Model gltf;
  tinygltf::TinyGLTF loader;
  std::string error, warning;
  ASSERT_TRUE(loader.LoadBinaryFromFile(&gltf, &error, &warning, path.string())) << error;
  EXPECT_TRUE(warning.empty()) << warning;
  EXPECT_EQ(gltf.asset.version, "2.0");
  EXPECT_DOUBLE_EQ(gltf.asset.extras.Get("fps").GetNumberAsDouble(), kFps);
  EXPECT_EQ(gltf.asset.extras.Get("frames").GetNumberAsInt(), kFrames);
  ASSERT_EQ(gltf.skins.size(), 1u);
  ASSERT_EQ(static_cast<int>(gltf.skins[0].joints.size()), model.NumBones());
  ASSERT_EQ(gltf.meshes.size(), 1u);
  const tinygltf::Primitive& primitive = gltf.meshes[0].primitives[0];
  EXPECT_EQ(static_cast<int>(gltf.accessors[primitive.attributes.at("POSITION")].count), model.NumVertices());
  EXPECT_EQ(static_cast<int>(primitive.targets.size()), model.NumShapeComponents());
  const tinygltf::Accessor& times = gltf.accessors[gltf.animations[0].samplers[0].input];
  ASSERT_EQ(static_cast<int>(times.count), kFrames);
  EXPECT_NEAR(times.maxValues[0], (kFrames - 1) / kFps, 1e-6);

  // Joints: the bone nodes' world positions, turned back from Y-up, against forward kinematics.
  // Mesh: skinned from the file's own data (positions, weights, inverse bind matrices) against
  // our skinning. Single-precision floats in the file bound both at a few micrometres.
  auto floats = [&](int accessor_index) {
    const tinygltf::Accessor& accessor = gltf.accessors[accessor_index];
    const tinygltf::BufferView& view = gltf.bufferViews[accessor.bufferView];
    return reinterpret_cast<const float*>(gltf.buffers[view.buffer].data.data() + view.byteOffset + accessor.byteOffset);
  };
  auto shorts = [&](int accessor_index) {
    const tinygltf::Accessor& accessor = gltf.accessors[accessor_index];
    const tinygltf::BufferView& view = gltf.bufferViews[accessor.bufferView];
    return reinterpret_cast<const uint16_t*>(gltf.buffers[view.buffer].data.data() + view.byteOffset + accessor.byteOffset);
  };
  const float* positions = floats(primitive.attributes.at("POSITION"));
  const float* inverse_bind = floats(gltf.skins[0].inverseBindMatrices);
  BodyState<double> state(model);
  SetShape(model, WalkTrack().shape, &state);
  double worst_joint_m = 0, worst_vertex_m = 0;
  for (int f = 0; f < kFrames; ++f) {
    const std::vector<Eigen::Matrix4d> global = NodeTransformsAtKey(gltf, f);
    const Eigen::Matrix3Xd expected = ExpectedJoints(kFirstFrame + f);
    for (int bone = 0; bone < model.NumBones(); ++bone) {
      const int node = gltf.skins[0].joints[bone];
      ASSERT_EQ(gltf.nodes[node].name, model.Tree().Name(bone));
      const Eigen::Vector3d head_in_world = WorldFromYUp() * global[node].topRightCorner<3, 1>();
      worst_joint_m = std::max(worst_joint_m, (head_in_world - expected.col(bone)).norm());
    }
    auto posed = WalkTrack().poses.upper_bound(kFirstFrame + f);
    SetPose(model, (--posed)->second, &state);
    for (int v = 0; v < model.NumVertices(); v += 97) {
      Eigen::Vector4d skinned = Eigen::Vector4d::Zero();
      const Eigen::Vector4d rest(positions[3 * v], positions[3 * v + 1], positions[3 * v + 2], 1.0);
      for (int set = 0; set < stats.weight_sets; ++set) {
        const uint16_t* joints = shorts(primitive.attributes.at("JOINTS_" + std::to_string(set)));
        const float* weights = floats(primitive.attributes.at("WEIGHTS_" + std::to_string(set)));
        for (int k = 0; k < 4; ++k) {
          const int bone = joints[4 * v + k];
          const Eigen::Matrix4d bind = Eigen::Map<const Eigen::Matrix4f>(inverse_bind + 16 * bone).cast<double>();
          skinned += weights[4 * v + k] * (global[gltf.skins[0].joints[bone]] * bind * rest);
        }
      }
      const Eigen::Vector3d vertex_in_world = WorldFromYUp() * skinned.head<3>();
      worst_vertex_m = std::max(worst_vertex_m, (vertex_in_world - state.Positions().col(v)).norm());
    }
  }
  EXPECT_LT(worst_joint_m, 2e-5);
  EXPECT_LT(worst_vertex_m, 5e-5);
  std::printf("glb round trip: %zu bytes, %d frames, worst joint %.3g m, worst vertex %.3g m\n", stats.bytes,
              stats.frames, worst_joint_m, worst_vertex_m);
}

TEST(ExportTrackTest, TrcRoundTripGivesTheJointCentresBack) {
  const BodyModel& model = DefaultModel();
  const JointSeries series = JointSeriesOfTrack(model, ReadExportTrack(model, WalkTrack().folder));
  const fs::path path = WalkTrack().folder / "walk.trc";
  WriteFileAtomically(path, TrcOfJointSeries(series, "walk.trc"));
  const TrcData trc = ReadTrc(path);
  EXPECT_DOUBLE_EQ(trc.data_rate_hz, kFps);
  EXPECT_EQ(trc.units, "m");
  EXPECT_EQ(trc.marker_names, model.Tree().Names());
  ASSERT_EQ(trc.markers.size(), static_cast<size_t>(kFrames));
  double worst_m = 0;
  for (int f = 0; f < kFrames; ++f) {
    const int frame = kFirstFrame + f;
    EXPECT_NEAR(trc.times_s[f], frame / kFps, 1e-6);
    EXPECT_EQ(trc.frame_numbers[f], f + 1);
    if (frame == kFrameWithoutPose) {
      EXPECT_FALSE(trc.markers[f].allFinite());
      continue;
    }
    worst_m = std::max(worst_m, (WorldFromYUp() * trc.markers[f] - ExpectedJoints(frame)).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst_m, 6e-7);  // six decimals in the file
}

TEST(ExportTrackTest, TrcOfGroundTruthAndAnalysisJson) {
  GroundTruth truth;
  truth.fps = 60;
  truth.joint_names = {"Hips", "LeftUpLeg"};
  truth.bone_lengths_m = {{"LeftUpLeg", 0.45}};
  for (int f = 0; f < 4; ++f) {
    GroundTruthFrame frame;
    frame.frame = f;
    frame.joints_m = Eigen::Matrix3Xd(3, 2);
    frame.joints_m << 0.1 * f, 0.1 * f, 0, -0.1, 1.0, 0.9;
    frame.contacts = {{"LeftFoot", f < 2}};
    truth.frames.push_back(frame);
  }
  const JointSeries series = JointSeriesOfGroundTruth(truth);
  const fs::path path = WalkTrack().folder / "truth.trc";
  WriteFileAtomically(path, TrcOfJointSeries(series, "truth.trc"));
  const TrcData trc = ReadTrc(path);
  ASSERT_EQ(trc.markers.size(), 4u);
  EXPECT_NEAR((WorldFromYUp() * trc.markers[3] - truth.frames[3].joints_m).norm(), 0, 1e-6);
  const nlohmann::json json = AnalysisJson(series, {-1, 0});
  EXPECT_EQ(json["frames_with_pose"], 4);
  EXPECT_NEAR(json["joint_statistics"]["Hips"]["path_length_m"].get<double>(), 0.3, 1e-12);
  EXPECT_NEAR(json["joint_statistics"]["LeftUpLeg"]["distance_to_parent_mean_m"].get<double>(), std::hypot(0.1, 0.1), 1e-12);
  EXPECT_EQ(json["frames"][1]["contacts"]["LeftFoot"], true);
}

TEST(ExportTrackTest, MalformedTrcNamesFileAndLine) {
  const fs::path path = WalkTrack().folder / "bad.trc";
  WriteFileAtomically(path, "PathFileType\t4\t(X/Y/Z)\tbad.trc\nDataRate\tNumFrames\tNumMarkers\tUnits\tX\n30\t1\t1\tm\t1\n"
                            "Frame#\tTime\tHips\t\t\n\t\tX1\tY1\tZ1\n\n1\t0\t0.1\tabc\t0\n");
  try {
    ReadTrc(path);
    FAIL() << "no error";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("bad.trc:7: \"abc\" is not a number"), std::string::npos) << error.what();
  }
}

TEST(ExportTrackTest, FlexionAnglesFromJointCentres) {
  JointSeries series;
  series.joint_names = {"LeftUpLeg", "LeftLeg", "LeftFoot"};
  series.frames = {0, 1};
  Eigen::Matrix3Xd straight(3, 3), bent(3, 3);
  straight << 0, 0, 0, 0, 0, 0, 1.0, 0.55, 0.1;
  bent << 0, 0, 0.45, 0, 0, 0, 1.0, 0.55, 0.55;  // the shin turned 90 degrees to the front
  series.joints_m = {straight, bent};
  const std::vector<double> angles = FlexionAnglesDeg(series, "LeftLeg");
  EXPECT_NEAR(angles[0], 0, 1e-6);
  EXPECT_NEAR(angles[1], 90, 1e-9);
  EXPECT_TRUE(std::isnan(FlexionAnglesDeg(series, "LeftForeArm")[0]));  // arm joints missing
}

TEST(ExportTrackTest, OverlayVideosDrawTheBodyOverEveryView) {
  // A small two-camera rendering of the track's own motion, so the mesh lands on the person.
  const BodyModel& model = DefaultModel();
  const TestTrack& walk = WalkTrack();
  RingRigOptions ring;
  ring.num_cameras = 2;
  ring.width_px = 120;
  ring.height_px = 200;
  SequenceRenderOptions render;
  render.video = false;
  render.threads = 1;
  const fs::path sequence = walk.folder / "sequence";
  RenderSequence(model, walk.shape, walk.sequence_poses, RingRig(ring), render, sequence, true);
  const ExportTrack track = ReadExportTrack(model, walk.folder);
  OverlayOptions options;
  options.mosaic_tile_height_px = 100;
  const fs::path out = walk.folder / "overlay";
  const OverlayStats stats = WriteOverlayVideos(model, track, sequence, out, options, {kFirstFrame + 1});
  EXPECT_EQ(stats.frames, kFrames);
  EXPECT_EQ(stats.cameras, 2);
  ASSERT_EQ(stats.videos.size(), 3u);
  for (const fs::path& video : stats.videos) {
    cv::VideoCapture capture(video.string());
    ASSERT_TRUE(capture.isOpened()) << video;
    EXPECT_EQ(static_cast<int>(capture.get(cv::CAP_PROP_FRAME_COUNT)), kFrames) << video;
  }
  // The drawing changed the frame where the body is (mesh tint, outline, skeleton) and left the
  // rest: compare the overlay's first camera with the rendered image.
  cv::VideoCapture capture((out / "cam_01.avi").string());
  cv::Mat overlay;
  ASSERT_TRUE(capture.read(overlay));
  const cv::Mat original = cv::imread((sequence / "images" / "cam_01" / FrameFileName(kFirstFrame, "png")).string());
  const cv::Mat mask = cv::imread(MaskPath(sequence, "cam_01", kFirstFrame).string(), cv::IMREAD_GRAYSCALE);
  ASSERT_EQ(overlay.size(), original.size());
  // Outside: away from the body (lines, dots and contact rings reach a little beyond it) and
  // above the contact caption at the bottom.
  cv::Mat near_body;
  cv::dilate(mask, near_body, cv::Mat::ones(15, 15, CV_8U));
  double inside = 0, outside = 0;
  int inside_count = 0, outside_count = 0;
  for (int y = 0; y < mask.rows; ++y) {
    for (int x = 0; x < mask.cols; ++x) {
      const double change = cv::norm(cv::Vec3d(overlay.at<cv::Vec3b>(y, x)) - cv::Vec3d(original.at<cv::Vec3b>(y, x)));
      if (mask.at<uint8_t>(y, x) > 127) {
        inside += change;
        ++inside_count;
      } else if (near_body.at<uint8_t>(y, x) == 0 && y < mask.rows - 30) {
        outside += change;
        ++outside_count;
      }
    }
  }
  std::printf("overlay: mean change %.1f inside the body, %.1f away from it\n", inside / inside_count,
              outside / outside_count);
  ASSERT_GT(inside_count, 200);
  // Away from the body only MJPG re-encoding changes pixels (6.5 levels on average measured); the
  // tint and the skeleton move the body's pixels by tens.
  EXPECT_GT(inside / inside_count, 25.0);
  EXPECT_LT(outside / outside_count, 10.0);
  EXPECT_TRUE(fs::exists(out / ("mosaic_" + FrameFileName(kFirstFrame + 1, "png"))));
}

// The real client: Blender 3.4 (Debian 12) imports both files headless. Optional: skipped with a
// message where Blender is not installed (it is not in scripts/setup.sh: a big package).
TEST(ExportTrackTest, BlenderImportsBvhAndGlb) {
  if (std::system("command -v blender > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "blender is not installed (apt-get install blender): the Blender import check is skipped";
  }
  const BodyModel& model = DefaultModel();
  const PoseClip clip = PoseClipOf(ReadExportTrack(model, WalkTrack().folder));
  const fs::path bvh = WalkTrack().folder / "blender.bvh";
  const fs::path glb = WalkTrack().folder / "blender.glb";
  WriteBvh(BvhOfClip(model, clip), bvh);
  WriteGlb(model, clip, glb);
  const std::vector<int> frames = {0, 5, kFrames - 1};
  const std::string command = "blender -b --factory-startup --python " +
                              (kSource / "tests" / "tracking" / "blender_import.py").string() + " -- " + bvh.string() +
                              " " + glb.string() + " 0,5," + std::to_string(kFrames - 1) + " 2>&1";
  FILE* pipe = ::popen(command.c_str(), "r");
  ASSERT_NE(pipe, nullptr);
  std::string output;
  char buffer[4096];
  while (std::fgets(buffer, sizeof(buffer), pipe) != nullptr) output += buffer;
  ::pclose(pipe);
  ASSERT_NE(output.find("RESULT done"), std::string::npos) << output;

  std::map<std::string, double> figures;
  double worst_bvh_m = 0, worst_glb_m = 0, worst_bbox_m = 0;
  std::istringstream lines(output);
  BodyState<double> state(model);
  SetShape(model, WalkTrack().shape, &state);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("RESULT ", 0) != 0) continue;
    std::istringstream fields(line.substr(7));
    std::string kind, what;
    fields >> kind >> what;
    if (what == "joint") {
      int frame = 0;
      std::string name;
      Eigen::Vector3d head;
      fields >> frame >> name >> head.x() >> head.y() >> head.z();
      const int bone = *model.Tree().Find(name);
      const double error = (head - ExpectedJoints(kFirstFrame + frame).col(bone)).norm();
      (kind == "bvh" ? worst_bvh_m : worst_glb_m) = std::max(kind == "bvh" ? worst_bvh_m : worst_glb_m, error);
    } else if (what == "bbox") {
      int frame = 0;
      Eigen::Vector3d low, high;
      fields >> frame >> low.x() >> low.y() >> low.z() >> high.x() >> high.y() >> high.z();
      auto posed = WalkTrack().poses.upper_bound(kFirstFrame + frame);
      SetPose(model, (--posed)->second, &state);
      const Eigen::Matrix3Xd vertices = state.Positions();
      worst_bbox_m = std::max({worst_bbox_m, (low - vertices.rowwise().minCoeff()).cwiseAbs().maxCoeff(),
                               (high - vertices.rowwise().maxCoeff()).cwiseAbs().maxCoeff()});
    } else {
      double value = 0;
      fields >> value;
      figures[kind + " " + what] = value;
    }
  }
  EXPECT_EQ(figures["bvh frames"], kFrames);
  EXPECT_NEAR(figures["bvh fps"], kFps, 1e-6);
  EXPECT_EQ(figures["bvh bones"], model.NumBones());
  EXPECT_EQ(figures["glb frames"], kFrames);
  EXPECT_EQ(figures["glb bones"], model.NumBones());
  EXPECT_EQ(figures["glb vertices"], model.NumVertices());
  EXPECT_EQ(figures["glb shape_keys"], model.NumShapeComponents());
  // Blender keeps bones in single precision.
  EXPECT_LT(worst_bvh_m, 1e-4);
  EXPECT_LT(worst_glb_m, 1e-4);
  EXPECT_LT(worst_bbox_m, 1e-4);
  std::printf("Blender 3.4: bvh %g frames, worst joint %.3g m; glb %g frames, worst joint %.3g m, mesh bbox %.3g m\n",
              figures["bvh frames"], worst_bvh_m, figures["glb frames"], worst_glb_m, worst_bbox_m);
}

}  // namespace
}  // namespace mocap
