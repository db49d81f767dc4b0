// BVH export of a pose clip on the body model's cmu_mb skeleton, for Blender, MotionBuilder and
// game engines.
//
// The file is Y-up (BVH's convention; Blender's importer turns it into its Z-up world, which is
// then the project's world again): file_from_world maps the project's Z-up world (x, y, z) to
// (x, z, −y). One joint per bone, named as the bone; OFFSETs are the subject's rest skeleton
// (bone head minus parent head, from its bone lengths) in metres; leaf bones end in an End Site
// at their tail. The root has "Xposition Yposition Zposition Zrotation Xrotation Yrotation",
// the other joints "Zrotation Xrotation Yrotation" (the CMU files' order). Joints rest unrotated
// as BVH requires, so a joint's world rotation is the bone's skinning rotation (posed from rest).
#pragma once

#include <filesystem>

#include <Eigen/Core>

#include "model/body_model.h"
#include "model/bvh.h"
#include "tracking/export_track.h"

namespace mocap {

// The rotation from the project's Z-up world to Y-up file axes (BVH, glTF, TRC).
Eigen::Matrix3d YUpFromWorld();

// The rotation that stands the model's rest frame upright in Y-up file axes: the model's up to
// +Y, its forward to +Z (identity for MakeHuman-derived models, which are Y-up facing +Z).
Eigen::Matrix3d YUpFromModel(const BodyModel& model);

// The clip as a BVH motion: one frame per pose, frame time 1 / fps, lengths in metres.
// GlobalJointPositions of frame k mapped by YUpFromWorld()ᵀ are the bone heads of pose k.
BvhMotion BvhOfClip(const BodyModel& model, const PoseClip& clip);

}  // namespace mocap
