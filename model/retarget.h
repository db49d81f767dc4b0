// Retargeting a BVH motion onto a target skeleton (the cmu_mb skeleton of a subject, or
// MakeHuman's 163-bone default rig): each target bone follows one source joint, with the two
// rest poses aligned, and the root path is scaled by the ratio of the two legs.
//
// Rotations transfer as world-orientation changes: target bone b at time t has the world
// rotation G_j(t)·A_b relative to its own rest, where G_j is the source joint's world rotation
// (BVH joints rest unrotated) and A_b the rest alignment that turns b's rest direction onto the
// source bone's rest direction (for the root, the rotation that best aligns the directions to
// its children and grandchildren). A bone that follows no joint, or the same joint as its
// parent, keeps its rest orientation relative to its parent. Both skeletons are Y-up (BVH and MakeHuman); the result is in the
// project's Z-up world (x, y, z) = (x_src, −z_src, y_src).
#pragma once

#include <algorithm>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/rigid_transform.h"
#include "model/body_model.h"
#include "model/bvh.h"
#include "model/pose.h"

namespace mocap {

// The rotation from Y-up source/model axes to the project's Z-up world.
Eigen::Matrix3d WorldFromYUp();

struct RetargetSkeleton {
  std::vector<std::string> bone_names;
  // Parent index per bone, -1 for the root (parents before children).
  std::vector<int> parents;
  // Rest heads and tails (3 x bones, metres, Y-up model frame).
  Eigen::Matrix3Xd heads_m;
  Eigen::Matrix3Xd tails_m;
  // Per bone, the source joint it follows; empty follows the parent.
  std::vector<std::string> source_joints;
};

// The target skeleton of a body model (bone heads and tails for its mean lengths) following the
// source joints of the same names, except the hip offsets (LHipJoint, RHipJoint), which keep
// their rest orientation in the pelvis.
RetargetSkeleton RetargetSkeletonOf(const BodyModel& model, const BodyShape& shape);

struct RetargetedMotion {
  double fps = 0;
  // Per frame and bone: the rotation R_b taking the bone's rest geometry (Y-up model axes) to
  // the world (world_from_rest).
  std::vector<std::vector<Eigen::Quaterniond>> bone_rotations;
  // Per frame: the world position of the root bone's head, metres.
  std::vector<Eigen::Vector3d> root_positions_m;
  // The scale applied to the source's root path (target leg length / source leg length).
  double root_scale = 1;

  int NumFrames() const { return static_cast<int>(root_positions_m.size()); }
};

// The motion on `target`. `world_from_source` turns the source's axes into the Z-up world:
// WorldFromYUp() for Y-up files (CMU), identity for Z-up ones (MakeHuman's pose files). Throws
// InputError when a source joint named by the target is missing from the motion (the message
// names it).
RetargetedMotion Retarget(const BvhMotion& source, const RetargetSkeleton& target,
                          const Eigen::Matrix3d& world_from_source = WorldFromYUp());

// Per-bone skinning transforms (world_from_model_rest) of a target skeleton at a frame: x in the
// rest model frame goes to R_b (x − head_b) + posed head_b, in world.
std::vector<RigidTransformd> RetargetedBoneTransforms(const RetargetSkeleton& target,
                                                      const RetargetedMotion& motion, int frame);

// The body model pose of a frame retargeted onto RetargetSkeletonOf(model, ...).
Pose RetargetedPose(const BodyModel& model, const RetargetedMotion& motion, int frame);

// Vertices whose main bone is a foot or toe bone (names containing "Foot" or "Toe") whose name
// starts with `side` ("Left", "Right", or "" for both).
std::vector<int> FootVertices(const BodyModel& model, const std::string& side);

// The lowest world height (z) among `vertices` of posed vertices as BodyState holds them (4 x n);
// infinity when `vertices` is empty.
template <typename Scalar>
double LowestHeight(const Eigen::Matrix<Scalar, 4, Eigen::Dynamic>& posed_vertices, const std::vector<int>& vertices) {
  double lowest = std::numeric_limits<double>::infinity();
  for (int v : vertices) lowest = std::min(lowest, static_cast<double>(posed_vertices(2, v)));
  return lowest;
}

// Where a foot stands still in a clip (FlattenStanceFeet).
struct StanceOptions {
  double speed_m_s = 0.25;               // ankle and ball (toe bone head) both slower than this
  double height_above_lowest_m = 0.05;   // ankle within this of its lowest over the clip
  int min_stance_frames = 5;             // fewer: the foot is left as it is
};

struct StanceFootCorrection {
  struct Foot {
    std::vector<int> stance_frames;  // where the foot stands still (StanceOptions)
    double tilt_rad = 0;  // the foot bone's correction; 0 when none was made
    // After grounding (RetargetClipFile): the median height of the foot's lowest vertex over its
    // stance frames, 0 without any. The two legs of a retargeted clip may stand a few centimetres
    // apart (the subject's hips sit in another place in the pelvis than the source's).
    double floor_m = 0;
  };
  Foot left, right;
};

// Makes each foot stand flat where it stands still. A bone's rest alignment (its direction onto
// the source bone's) says nothing of its roll or of where the sole lies around it, so a
// retargeted foot stands tilted by whatever angle its source skeleton's ankle-to-toe line
// makes with the target's sole: in the CMU walk on the default body, heel and toe tip stand
// 2-8 cm apart in height. For each foot bone that follows its own source joint (the foot, the
// toes), one constant rotation in its rest frame turns the rest model's up (+Y: the rest body
// stands flat) onto the world up as the bone sees it on average over the foot's stance frames
// (StanceOptions); pieces moving with a corrected bone keep their place on it. Rotations apply
// from the stance frames to the whole clip, so a foot's roll and pitch in swing change by the
// same angle, and the heading is kept (the smallest rotation between the two directions).
StanceFootCorrection FlattenStanceFeet(const RetargetSkeleton& target, RetargetedMotion* motion,
                                       const StanceOptions& options = {});

// Puts the motion's soles on the floor z = 0: lowers (or raises) the root path by the first
// quartile over frames of the lowest sole point of `model` (vertices of bones named *Foot or
// *Toe*): a foot stands in most frames, while kneeling or flight frames are the few extremes
// (a subject's leg proportions differ from the source's, so a scaled root path alone leaves
// the feet a few centimetres off the floor in some poses). Returns that correction in metres (positive: the clip was lowered).
double GroundRetargetedMotion(const BodyModel& model, const BodyShape& shape, RetargetedMotion* motion);

// A clip file retargeted onto a body: read, joints renamed to cmu_mb, resampled to `fps`,
// retargeted, stance feet flattened (FlattenStanceFeet), grounded; one pose per output frame.
struct RetargetedClip {
  std::vector<Pose> poses;
  double root_scale = 1;
  double lowered_m = 0;
  StanceFootCorrection feet;
};

// Throws InputError naming the file when it cannot be read or has joints without a cmu_mb name.
RetargetedClip RetargetClipFile(const std::string& path, const BodyModel& model, const BodyShape& shape, double fps);

}  // namespace mocap
