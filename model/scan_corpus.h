// A synthetic registered-scan corpus from the MakeHuman assets (DESIGN.md "Registered scan
// corpus"): subjects with sampled adult attributes, each in one or several poses taken from BVH
// clips and MakeHuman's CC0 poses, posed with the full 163-bone default rig and dual-quaternion
// skinning (so that the project's own 31-bone linear-blend model cannot reproduce them
// exactly), with optional per-vertex noise, plus a ground-truth file per scan.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "model/bvh.h"
#include "model/makehuman_assets.h"

namespace mocap {

struct ScanCorpusOptions {
  // Subjects, scans in all, and subjects with more than one scan; the other subjects get one
  // scan each. The defaults mirror the seed's data set (Hasler et al.: 111 subjects, 520
  // scans, 43 subjects with several poses holding most of them).
  int num_subjects = 111;
  int num_scans = 520;
  int num_multi_pose_subjects = 43;
  // Standard deviation of the Gaussian noise added to every vertex coordinate, millimetres.
  double noise_mm = 1.0;
  // Rate at which frames of BVH clips are offered as poses (frames per second of the clip).
  double clip_sample_fps = 10;
  // Seed of every random choice: the same options give the same corpus.
  uint32_t seed = 1;
  // Worker threads (0: all cores).
  int threads = 0;
  bool Check() const;  // logs each violated constraint and returns false
};

// One pose that a scan can take: a single-frame motion on the cmu_mb names (CMU clips) or on
// the default rig's bone names (MakeHuman's CC0 poses).
struct ScanPose {
  std::string label;  // "<file>#<frame>"
  BvhMotion motion;
  bool on_default_rig = false;
  // The source file's axes in the Z-up world (MakeHuman's pose files are Z-up, CMU's Y-up).
  Eigen::Matrix3d world_from_source = Eigen::Matrix3d::Identity();
};

// Poses from MakeHuman CC0 pose files (default-rig names) and CMU clips (either CMU naming),
// the clips sampled at `clip_sample_fps`. Throws InputError naming a malformed file.
std::vector<ScanPose> LoadScanPoses(const std::vector<std::filesystem::path>& default_rig_poses,
                                    const std::vector<std::filesystem::path>& clips, double clip_sample_fps);

// One subject in one pose, before noise: the body (3 x 13,380, metres, Y-up, standing on
// y = 0 with the root above the origin) and the posed cmu_mb joints named by CmuJointNames()
// (bone heads and tails; 3 x joints).
struct SynthesizedScan {
  Eigen::Matrix3Xd vertices_m;
  Eigen::Matrix3Xd cmu_joints_m;
};

// Poses a shaped subject (the full 19,158-vertex mesh of MakeHumanAssets::ShapedVertices) with
// the 163-bone default rig and dual-quaternion skinning. Each cmu_mb joint moves with the
// default bone whose segment is nearest to it at rest.
SynthesizedScan SynthesizeScan(const MakeHumanAssets& assets, const Eigen::Matrix3Xd& shaped_vertices_m,
                               const ScanPose& pose);

struct ScanCorpusReport {
  int num_subjects = 0;
  int num_scans = 0;
  int num_multi_pose_subjects = 0;
  int num_scans_of_multi_pose_subjects = 0;
  double seconds = 0;
  uint64_t bytes = 0;
};

// Writes the corpus to `out`: built in a temporary folder beside it and renamed into place, so
// an interrupted run leaves no half corpus. An existing `out` is an InputError unless `replace`.
ScanCorpusReport WriteScanCorpus(const MakeHumanAssets& assets, const std::vector<ScanPose>& poses,
                                 const ScanCorpusOptions& options, const std::filesystem::path& out,
                                 bool replace);

// A corpus' index.json as read.
struct ScanCorpusIndex {
  struct Subject {
    std::string id;
    std::vector<std::filesystem::path> scans;  // absolute paths
  };
  std::filesystem::path folder;
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  std::vector<Subject> subjects;
  int NumScans() const;
};

// Reads <folder>/index.json; throws InputError naming the file and the entry for malformed
// JSON, units other than metres, a subject without scans, a repeated id, or a scan file that
// does not exist.
ScanCorpusIndex ReadScanCorpusIndex(const std::filesystem::path& folder);

}  // namespace mocap
