#include "model/scan_corpus.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <limits>
#include <chrono>
#include <mutex>
#include <random>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "core/config.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/geometry.h"
#include "core/log.h"
#include "core/progress.h"
#include "model/dual_quaternion_skinning.h"
#include "model/joint_names.h"
#include "model/makehuman_subject.h"
#include "model/mesh_io.h"
#include "model/retarget.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;

// One frame of a motion as a motion of its own.
BvhMotion SingleFrame(const BvhMotion& motion, int frame) {
  BvhMotion single = motion;
  single.values = motion.values.row(frame);
  return single;
}

// The default rig as a retarget target for one subject's shaped mesh; bones follow either a
// cmu_mb joint (below) or the source joint of their own name.
//
// The default-rig bones that cmu_mb's reference lists name follow the cmu_mb bone they lie
// along on the subject (the one nearest the bone's midpoint), not the list that names them: the
// lists put the lowest neck bone (neck01, along cmu_mb's Neck) under Neck1 and the two above it
// under Neck, which folded the neck whenever a clip's Neck and Neck1 point apart (the corpus'
// posed cmu_mb neck was 7–38 mm long against 35–64 at rest).
RetargetSkeleton DefaultRigSkeleton(const MakeHumanAssets& assets, const Eigen::Matrix3Xd& vertices,
                                    bool follow_own_names, const BvhMotion& source) {
  const MakeHumanRig& rig = assets.DefaultRig();
  const MakeHumanSkeleton rest = RigSkeleton(rig, vertices);
  RetargetSkeleton skeleton;
  skeleton.bone_names = rest.bone_names;
  skeleton.parents = rest.parents;
  skeleton.heads_m = rest.heads_m;
  skeleton.tails_m = rest.tails_m;

  std::vector<int> followed;  // cmu_mb bones a default-rig bone may follow
  std::set<std::string> referenced;
  const MakeHumanRig& cmu_rig = assets.CmuRig();
  for (int b = 0; b < static_cast<int>(cmu_rig.bones.size()); ++b) {
    const MakeHumanRig::Bone& bone = cmu_rig.bones[b];
    // CMU hand, finger and thumb joints are near gimbal lock and noisy, and a direction
    // alignment leaves the palm's twist undetermined: hands keep their rest pose relative to
    // the forearm instead.
    if (bone.name.find("Finger") != std::string::npos || bone.name.find("Thumb") != std::string::npos ||
        bone.name.find("Hand") != std::string::npos || bone.name.find("Shoulder") != std::string::npos) {
      continue;
    }
    followed.push_back(b);
    referenced.insert(bone.reference.begin(), bone.reference.end());
  }
  const MakeHumanSkeleton cmu = CmuSkeleton(assets, vertices);
  for (size_t b = 0; b < rig.bones.size(); ++b) {
    std::string joint;
    if (follow_own_names) {
      if (source.FindJoint(rig.bones[b].name)) joint = rig.bones[b].name;
    } else if (referenced.count(rig.bones[b].name) > 0) {
      const Eigen::Vector3d middle = 0.5 * (skeleton.heads_m.col(static_cast<Eigen::Index>(b)) +
                                            skeleton.tails_m.col(static_cast<Eigen::Index>(b)));
      double nearest = std::numeric_limits<double>::infinity();
      for (int c : followed) {
        const double distance = SegmentDistance(middle, cmu.heads_m.col(c), cmu.tails_m.col(c));
        if (distance < nearest) {
          nearest = distance;
          joint = cmu_rig.bones[c].name;
        }
      }
    }
    skeleton.source_joints.push_back(joint);
  }
  return skeleton;
}

struct ScanPlan {
  int subject = 0;
  int scan_in_subject = 0;
  int pose = 0;
};

std::string SubjectId(int subject) {
  char text[16];
  std::snprintf(text, sizeof(text), "s%03d", subject);
  return text;
}

std::string ScanName(int scan) {
  char text[16];
  std::snprintf(text, sizeof(text), "p%03d", scan);
  return text;
}

nlohmann::json AttributesJson(const MakeHumanAttributes& attributes) {
  nlohmann::json json = {{"gender", attributes.gender},       {"age", attributes.age},
                         {"age_years", attributes.AgeYears()}, {"muscle", attributes.muscle},
                         {"weight", attributes.weight},       {"height", attributes.height},
                         {"proportions", attributes.proportions}, {"african", attributes.african},
                         {"asian", attributes.asian},         {"caucasian", attributes.caucasian}};
  json["measures"] = attributes.measures;
  return json;
}

uint64_t FolderBytes(const fs::path& folder) {
  uint64_t bytes = 0;
  for (const auto& entry : fs::recursive_directory_iterator(folder)) {
    if (entry.is_regular_file()) bytes += entry.file_size();
  }
  return bytes;
}

}  // namespace

SynthesizedScan SynthesizeScan(const MakeHumanAssets& assets, const Eigen::Matrix3Xd& shaped_vertices_m,
                               const ScanPose& pose) {
  const RetargetSkeleton target = DefaultRigSkeleton(assets, shaped_vertices_m, pose.on_default_rig, pose.motion);
  const RetargetedMotion motion = Retarget(pose.motion, target, pose.world_from_source);
  const std::vector<RigidTransformd> transforms = RetargetedBoneTransforms(target, motion, 0);
  const Eigen::Matrix3d y_up_from_world = WorldFromYUp().transpose();

  // Posed in the Z-up world, then back to the corpus' Y-up frame.
  SynthesizedScan scan;
  scan.vertices_m = y_up_from_world * DualQuaternionSkinning(shaped_vertices_m.leftCols(kMakeHumanBodyVertices),
                                                             assets.DefaultWeights().per_vertex, transforms);
  const std::vector<std::string> joint_names = CmuJointNames(assets);
  const Eigen::Matrix3Xd rest_joints = RigJointPositions(assets.CmuRig(), joint_names, shaped_vertices_m);
  scan.cmu_joints_m.resize(3, rest_joints.cols());
  for (Eigen::Index j = 0; j < rest_joints.cols(); ++j) {
    const Eigen::Vector3d joint = rest_joints.col(j);
    int nearest = 0;
    double nearest_distance = std::numeric_limits<double>::infinity();
    for (int bone = 0; bone < static_cast<int>(target.bone_names.size()); ++bone) {
      const double distance = SegmentDistance(joint, target.heads_m.col(bone), target.tails_m.col(bone));
      if (distance < nearest_distance - 1e-9) {
        nearest_distance = distance;
        nearest = bone;
      }
    }
    scan.cmu_joints_m.col(j) = y_up_from_world * (transforms[nearest] * joint);
  }
  // Standing on y = 0 with the root joint above the origin.
  const auto hips = std::find(joint_names.begin(), joint_names.end(), assets.CmuRig().bones.front().head_joint);
  const Eigen::Index root = hips - joint_names.begin();
  const Eigen::Vector3d shift(-scan.cmu_joints_m(0, root), -scan.vertices_m.row(1).minCoeff(), -scan.cmu_joints_m(2, root));
  scan.vertices_m.colwise() += shift;
  scan.cmu_joints_m.colwise() += shift;
  return scan;
}

bool ScanCorpusOptions::Check() const {
  bool ok = true;
  auto require = [&ok](bool condition, const std::string& message) {
    if (!condition) {
      spdlog::error("scan corpus: {}", message);
      ok = false;
    }
  };
  require(num_subjects >= 1, "at least one subject");
  require(num_multi_pose_subjects >= 0 && num_multi_pose_subjects <= num_subjects,
          "multi-pose subjects must be between 0 and the number of subjects");
  const int singles = num_subjects - num_multi_pose_subjects;
  require(num_scans >= singles + 2 * num_multi_pose_subjects,
          "too few scans: each single subject needs 1 and each multi-pose subject at least 2");
  require(num_multi_pose_subjects > 0 || num_scans == num_subjects,
          "with no multi-pose subject there is exactly one scan per subject");
  require(noise_mm >= 0, "noise must be >= 0 mm");
  require(clip_sample_fps > 0, "clip sample rate must be positive");
  require(threads >= 0, "threads must be >= 0");
  return ok;
}

std::vector<ScanPose> LoadScanPoses(const std::vector<fs::path>& default_rig_poses,
                                    const std::vector<fs::path>& clips, double clip_sample_fps) {
  std::vector<ScanPose> poses;
  for (const fs::path& path : default_rig_poses) {
    const BvhMotion motion = ReadBvh(path);
    for (int frame = 0; frame < motion.NumFrames(); ++frame) {
      // MakeHuman writes its pose files Z-up.
      poses.push_back({path.filename().string() + "#" + std::to_string(frame), SingleFrame(motion, frame), true,
                       Eigen::Matrix3d::Identity()});
    }
  }
  for (const fs::path& path : clips) {
    BvhMotion motion = ReadBvh(path);
    const std::vector<std::string> unmapped = RenameJointsToCmuMotionBuilder(DetectJointNaming(motion), &motion);
    if (!unmapped.empty()) {
      throw InputError(path.string() + ": joints without a cmu_mb name: " + unmapped.front() +
                       (unmapped.size() > 1 ? " and " + std::to_string(unmapped.size() - 1) + " more" : ""));
    }
    const BvhMotion sampled = ResampleBvh(motion, clip_sample_fps);
    // Frame 0 of CMU clips is the calibration T-pose: offered once like any other frame.
    for (int frame = 0; frame < sampled.NumFrames(); ++frame) {
      poses.push_back({path.filename().string() + "#" + std::to_string(frame), SingleFrame(sampled, frame), false,
                       WorldFromYUp()});
    }
  }
  if (poses.empty()) throw InputError("scan corpus: no poses given");
  return poses;
}

ScanCorpusReport WriteScanCorpus(const MakeHumanAssets& assets, const std::vector<ScanPose>& poses,
                                 const ScanCorpusOptions& options, const fs::path& out, bool replace) {
  if (!options.Check()) throw InputError("scan corpus: invalid options (see above)");
  if (fs::exists(out) && !replace) {
    throw InputError(out.string() + ": exists already (pass --force to replace it)");
  }
  const auto start = std::chrono::steady_clock::now();
  std::mt19937 random(options.seed);

  // Plan: subjects' attributes, how many scans each, and which poses (distinct within a subject).
  std::vector<MakeHumanAttributes> attributes(options.num_subjects);
  for (MakeHumanAttributes& subject : attributes) subject = SampleAdultAttributes(&random);
  std::vector<int> scans_per_subject(options.num_subjects, 1);
  const int multi = options.num_multi_pose_subjects;
  const int multi_scans = options.num_scans - (options.num_subjects - multi);
  for (int s = 0; s < multi; ++s) scans_per_subject[s] = multi_scans / multi + (s < multi_scans % multi ? 1 : 0);
  std::vector<ScanPlan> plan;
  std::uniform_int_distribution<int> any_pose(0, static_cast<int>(poses.size()) - 1);
  for (int s = 0; s < options.num_subjects; ++s) {
    std::set<int> used;
    for (int k = 0; k < scans_per_subject[s]; ++k) {
      int pose = any_pose(random);
      while (used.count(pose) && used.size() < poses.size()) pose = any_pose(random);
      used.insert(pose);
      plan.push_back({s, k, pose});
    }
  }

  // Build in a temporary folder beside `out`.
  const fs::path parent = out.has_parent_path() ? out.parent_path() : fs::path(".");
  fs::create_directories(parent);
  const fs::path temporary = parent / ("." + out.filename().string() + ".partial-" + std::to_string(::getpid()));
  fs::remove_all(temporary);
  fs::create_directories(temporary);

  const std::vector<std::string> cmu_names = [&] {
    std::vector<std::string> names;
    for (const MakeHumanRig::Bone& bone : assets.CmuRig().bones) names.push_back(bone.name);
    return names;
  }();
  Progress progress("synth-scans", "scans", static_cast<int64_t>(plan.size()));
  std::atomic<size_t> next_subject{0};
  std::mutex error_mutex;
  std::string first_error;

  auto work = [&]() {
    for (size_t s = next_subject++; s < static_cast<size_t>(options.num_subjects); s = next_subject++) {
      try {
        const int subject = static_cast<int>(s);
        const Eigen::Matrix3Xd shaped = assets.ShapedVertices(attributes[subject]);
        const Eigen::Matrix3Xd body = shaped.leftCols(kMakeHumanBodyVertices);
        const MakeHumanSkeleton cmu = CmuSkeleton(assets, shaped);
        const std::string id = SubjectId(subject);
        fs::create_directories(temporary / id);
        // Bone heads among the cmu_mb joints, in bone order.
        const std::vector<std::string> joint_names = CmuJointNames(assets);
        std::vector<Eigen::Index> head_of_bone;
        for (const MakeHumanRig::Bone& bone : assets.CmuRig().bones) {
          head_of_bone.push_back(std::find(joint_names.begin(), joint_names.end(), bone.head_joint) - joint_names.begin());
        }
        std::mt19937 noise_random(options.seed * 7919u + static_cast<uint32_t>(subject));
        std::normal_distribution<double> noise(0.0, options.noise_mm / 1000.0);

        for (const ScanPlan& scan : plan) {
          if (scan.subject != subject) continue;
          const ScanPose& pose = poses[scan.pose];
          const SynthesizedScan synthesized = SynthesizeScan(assets, shaped, pose);
          Eigen::Matrix3Xd posed = synthesized.vertices_m;
          Eigen::Matrix3Xd joints = synthesized.cmu_joints_m(Eigen::all, head_of_bone);
          if (options.noise_mm > 0) {
            for (Eigen::Index i = 0; i < posed.size(); ++i) posed.data()[i] += noise(noise_random);
          }
          const std::string name = ScanName(scan.scan_in_subject);
          WriteMesh(Mesh{posed, assets.Base().body_faces}, temporary / id / (name + ".ply"));

          nlohmann::json truth;
          truth["subject"] = id;
          truth["units"] = "m";
          truth["up"] = {0, 1, 0};
          truth["attributes"] = AttributesJson(attributes[subject]);
          truth["pose_source"] = pose.label;
          truth["noise_mm"] = options.noise_mm;
          truth["skinning"] = "dual quaternion, MakeHuman default rig (163 bones)";
          truth["joint_names"] = cmu_names;
          nlohmann::json joint_list = nlohmann::json::array();
          for (Eigen::Index b = 0; b < joints.cols(); ++b) joint_list.push_back({joints(0, b), joints(1, b), joints(2, b)});
          truth["joints"] = joint_list;
          nlohmann::json lengths = nlohmann::json::object();
          const Eigen::VectorXd bone_lengths = cmu.LengthsM();
          for (size_t b = 0; b < cmu_names.size(); ++b) lengths[cmu_names[b]] = bone_lengths[static_cast<Eigen::Index>(b)];
          truth["bone_lengths"] = lengths;
          WriteFileAtomically(temporary / id / (name + ".json"), truth.dump(1) + "\n");
          progress.Advance();
        }
      } catch (const std::exception& error) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (first_error.empty()) first_error = error.what();
        return;
      }
    }
  };
  const int threads = options.threads > 0 ? options.threads : std::max(1u, std::thread::hardware_concurrency());
  std::vector<std::thread> workers;
  for (int t = 0; t < threads; ++t) workers.emplace_back(work);
  for (std::thread& worker : workers) worker.join();
  progress.Finish();
  if (!first_error.empty()) {
    fs::remove_all(temporary);
    throw InputError("synth-scans failed: " + first_error);
  }

  // The index, then the rename that makes the corpus appear whole.
  nlohmann::json index;
  index["units"] = "m";
  index["up"] = {0, 1, 0};
  index["generator"] = {{"tool", "mocap synth-scans"},
                        {"seed", options.seed},
                        {"noise_mm", options.noise_mm},
                        {"clip_sample_fps", options.clip_sample_fps},
                        {"skinning", "dual quaternion, MakeHuman default rig (163 bones)"}};
  nlohmann::json subjects = nlohmann::json::array();
  ScanCorpusReport report;
  for (int s = 0; s < options.num_subjects; ++s) {
    nlohmann::json scans = nlohmann::json::array();
    for (int k = 0; k < scans_per_subject[s]; ++k) scans.push_back(SubjectId(s) + "/" + ScanName(k) + ".ply");
    subjects.push_back({{"id", SubjectId(s)}, {"scans", scans}});
    if (scans_per_subject[s] > 1) {
      ++report.num_multi_pose_subjects;
      report.num_scans_of_multi_pose_subjects += scans_per_subject[s];
    }
  }
  index["subjects"] = subjects;
  WriteFileAtomically(temporary / "index.json", index.dump(1) + "\n");

  if (fs::exists(out)) {
    const fs::path old = parent / ("." + out.filename().string() + ".old-" + std::to_string(::getpid()));
    fs::rename(out, old);
    fs::rename(temporary, out);
    fs::remove_all(old);
  } else {
    fs::rename(temporary, out);
  }
  report.num_subjects = options.num_subjects;
  report.num_scans = static_cast<int>(plan.size());
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  report.bytes = FolderBytes(out);
  return report;
}

int ScanCorpusIndex::NumScans() const {
  int count = 0;
  for (const Subject& subject : subjects) count += static_cast<int>(subject.scans.size());
  return count;
}

ScanCorpusIndex ReadScanCorpusIndex(const fs::path& folder) {
  const fs::path path = folder / "index.json";
  const nlohmann::json json = ReadJsonFile(path);
  JsonObjectReader reader(json, path.string());
  ScanCorpusIndex index;
  index.folder = folder;
  std::string units;
  reader.ReadRequired("units", &units);
  CheckValue(units == "m", reader, "units", "must be \"m\"");
  std::vector<double> up = {0, 1, 0};
  reader.Read("up", &up);
  CheckValue(up.size() == 3 && Eigen::Vector3d(up[0], up[1], up[2]).norm() > 0, reader, "up", "expected a non-zero 3-vector");
  index.up = Eigen::Vector3d(up[0], up[1], up[2]).normalized();
  if (reader.Has("generator")) reader.Raw("generator");
  const nlohmann::json& subjects = reader.Raw("subjects");
  CheckValue(subjects.is_array() && !subjects.empty(), reader, "subjects", "expected a non-empty array");
  std::set<std::string> ids;
  for (size_t i = 0; i < subjects.size(); ++i) {
    JsonObjectReader subject_reader(subjects[i], path.string() + ": subjects[" + std::to_string(i) + "]");
    ScanCorpusIndex::Subject subject;
    subject_reader.ReadRequired("id", &subject.id);
    CheckValue(ids.insert(subject.id).second, subject_reader, "id", "repeats an earlier subject's id");
    std::vector<std::string> scans;
    subject_reader.ReadRequired("scans", &scans);
    CheckValue(!scans.empty(), subject_reader, "scans", "a subject needs at least one scan");
    for (const std::string& scan : scans) {
      const fs::path scan_path = folder / scan;
      if (!fs::is_regular_file(scan_path)) throw InputError(subject_reader.Where("scans") + ": no file " + scan_path.string());
      subject.scans.push_back(scan_path);
    }
    subject_reader.Finish();
    index.subjects.push_back(std::move(subject));
  }
  return index;
}

}  // namespace mocap
