// Joint names of BVH files mapped to the CMU MotionBuilder ("cmu_mb") names of the project's
// skeleton (MakeHuman's cmu_mb rig, 31 bones; model/synthetic_body.cc).
//
// Two namings of the CMU database are known:
// - kCmuMotionBuilder: the MotionBuilder-friendly conversion (e.g. 12_03_walk.bvh). Its names are
//   the skeleton's, except that the finger tips are LeftHandIndex1 / RightHandIndex1 where the
//   rig says LeftHandFinger1 / RightHandFinger1; both spellings map to the rig's.
// - kCmu3dsMax: the 3ds Max-friendly conversion (e.g. the 131_* files of bvh11): LeftHip,
//   LeftKnee, Chest, Chest2, lowerneck, LeftCollar, lhand, LFingers, ... Several names occur in
//   both namings for different joints (LeftShoulder is the collar bone in 3ds Max naming and the
//   upper arm in MotionBuilder naming; Neck is the upper neck in 3ds Max naming), so a name must
//   always be read together with its naming.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "model/bvh.h"

namespace mocap {

// The naming a BVH file's joints follow.
enum class JointNaming { kCmuMotionBuilder, kCmu3dsMax, kUnknown };

// "cmu_mb", "cmu_3dsmax" or "unknown", for messages.
const char* JointNamingName(JointNaming naming);

// The 31 cmu_mb bone names of the project's skeleton, root first.
const std::vector<std::string>& CmuMotionBuilderNames();

// The naming whose distinctive names (those not shared with the other naming) the motion's joints
// use more of; kUnknown when neither appears or both appear equally often.
JointNaming DetectJointNaming(const BvhMotion& motion);

// The cmu_mb name of joint `name` under `naming`, or nullopt when the naming has no such joint
// (always nullopt for kUnknown). Names are compared exactly (case-sensitive).
std::optional<std::string> ToCmuMotionBuilderName(JointNaming naming, const std::string& name);

// Renames the motion's joints to their cmu_mb names under `naming` and returns, in joint order,
// the names of the joints it left unchanged because they have no cmu_mb name. A joint whose
// cmu_mb name another joint would also end up with keeps its own name and is reported too, so
// names stay unique (a joint already named so keeps the name). Joints, channels and values are
// otherwise untouched.
std::vector<std::string> RenameJointsToCmuMotionBuilder(JointNaming naming, BvhMotion* motion);

}  // namespace mocap
