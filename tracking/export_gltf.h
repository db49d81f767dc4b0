// glTF 2.0 binary (.glb) export of a pose clip through tinygltf: the subject's skinned mesh, its
// cmu_mb skeleton and one animation, for Blender, game engines and web viewers.
//
// - Scene: a node "Armature" (turning the project's Z-up world into glTF's Y-up: YUpFromWorld())
//   holding the bone nodes (named as the bones, rest translation and rotation relative to the
//   parent), and a node "Body" with the mesh and the skin.
// - Mesh: the subject's template (its bone lengths, shape scores zero) upright in the bind pose,
//   triangles (quads split), skinning weights in JOINTS_n / WEIGHTS_n sets of four; the model's
//   shape components as morph targets with the subject's scores as default weights.
// - Animation "track": per bone a rotation channel and for the root a translation channel, one
//   key per frame at frame / fps seconds (LINEAR).
// - asset.extras: {"fps", "frames", "first_frame", "generator_note"}: the frame rate is kept.
// Tinygltf types stay inside export_gltf.cc.
#pragma once

#include <filesystem>
#include <string>

#include "model/body_model.h"
#include "tracking/export_track.h"

namespace mocap {

struct GlbStats {
  size_t bytes = 0;
  int vertices = 0;
  int triangles = 0;
  int joints = 0;
  int frames = 0;
  int morph_targets = 0;
  int weight_sets = 0;  // JOINTS_n / WEIGHTS_n pairs
};

// The clip as .glb bytes.
std::string GlbOfClip(const BodyModel& model, const PoseClip& clip, GlbStats* stats = nullptr);

// Writes GlbOfClip atomically; throws InputError when the file cannot be written.
GlbStats WriteGlb(const BodyModel& model, const PoseClip& clip, const std::filesystem::path& path);

}  // namespace mocap
