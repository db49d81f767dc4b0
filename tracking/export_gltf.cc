#include "tracking/export_gltf.h"

#include <algorithm>
#include <cstring>
#include <sstream>
#include <vector>

#include <tiny_gltf.h>

#include "core/error.h"
#include "core/file_util.h"
#include "model/body_state.h"
#include "model/skinning.h"
#include "tracking/export_bvh.h"

namespace mocap {

namespace {

// Appends typed data to the single buffer as its own 4-byte aligned buffer view and returns the
// view's index.
int AddBufferView(tinygltf::Model* gltf, const void* data, size_t bytes, int target) {
  std::vector<unsigned char>& buffer = gltf->buffers[0].data;
  while (buffer.size() % 4 != 0) buffer.push_back(0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = buffer.size();
  view.byteLength = bytes;
  view.target = target;
  const auto* begin = static_cast<const unsigned char*>(data);
  buffer.insert(buffer.end(), begin, begin + bytes);
  gltf->bufferViews.push_back(view);
  return static_cast<int>(gltf->bufferViews.size()) - 1;
}

// An accessor over a whole new buffer view of floats with `components` per element (1, 3, 4 or
// 16), with min and max when `bounds`.
int AddFloatAccessor(tinygltf::Model* gltf, const std::vector<float>& values, int components, int type, bool bounds,
                     int target = 0) {
  tinygltf::Accessor accessor;
  accessor.bufferView = AddBufferView(gltf, values.data(), values.size() * sizeof(float), target);
  accessor.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  accessor.count = values.size() / components;
  accessor.type = type;
  if (bounds) {
    accessor.minValues.assign(components, std::numeric_limits<double>::infinity());
    accessor.maxValues.assign(components, -std::numeric_limits<double>::infinity());
    for (size_t i = 0; i < values.size(); ++i) {
      const int c = static_cast<int>(i % components);
      accessor.minValues[c] = std::min(accessor.minValues[c], static_cast<double>(values[i]));
      accessor.maxValues[c] = std::max(accessor.maxValues[c], static_cast<double>(values[i]));
    }
  }
  gltf->accessors.push_back(accessor);
  return static_cast<int>(gltf->accessors.size()) - 1;
}

std::vector<double> QuaternionXyzw(const Eigen::Quaterniond& rotation) {
  const Eigen::Quaterniond unit = rotation.normalized();
  return {unit.x(), unit.y(), unit.z(), unit.w()};  // glTF and Eigen's coeffs() share x, y, z, w
}

std::vector<double> Vector(const Eigen::Vector3d& vector) { return {vector.x(), vector.y(), vector.z()}; }

}  // namespace

std::string GlbOfClip(const BodyModel& model, const PoseClip& clip, GlbStats* stats) {
  clip.shape.CheckFor(model);
  if (clip.poses.empty()) throw std::invalid_argument("GlbOfClip: the clip has no pose");
  const KinematicTree& tree = model.Tree();
  const int num_bones = model.NumBones();
  const int num_vertices = model.NumVertices();
  tinygltf::Model gltf;
  gltf.asset.version = "2.0";
  gltf.asset.generator = "mocap export";
  gltf.buffers.resize(1);

  // The bind pose: the model upright in the world at the origin (world_from_model takes the
  // model's up to +Z and forward to −Y, as retargeted clips face), then into glTF's Y-up axes.
  std::vector<RigidTransformd> model_from_bone_rest(num_bones);
  RestSkeleton(model, clip.shape.bone_lengths_m.data(), model_from_bone_rest.data());
  const Eigen::Matrix3d world_from_model_bind = YUpFromWorld().transpose() * YUpFromModel(model);
  const Eigen::Quaterniond world_from_model_bind_rotation(world_from_model_bind);

  // Nodes: 0 Armature, 1 Body, then one per bone (node 2 + bone).
  auto bone_node = [](int bone) { return 2 + bone; };
  gltf.nodes.resize(2 + num_bones);
  gltf.nodes[0].name = "Armature";
  gltf.nodes[0].rotation = QuaternionXyzw(Eigen::Quaterniond(YUpFromWorld()));
  gltf.nodes[0].children = {bone_node(tree.Root())};
  gltf.nodes[1].name = "Body";
  gltf.nodes[1].mesh = 0;
  gltf.nodes[1].skin = 0;
  for (int bone = 0; bone < num_bones; ++bone) {
    tinygltf::Node& node = gltf.nodes[bone_node(bone)];
    node.name = tree.Name(bone);
    for (int child : tree.Children(bone)) node.children.push_back(bone_node(child));
    const int parent = tree.Parent(bone);
    const RigidTransformd parent_from_bone =
        parent < 0 ? RigidTransformd(world_from_model_bind_rotation, Eigen::Vector3d::Zero()) * model_from_bone_rest[bone]
                   : model_from_bone_rest[parent].Inverse() * model_from_bone_rest[bone];
    node.rotation = QuaternionXyzw(parent_from_bone.rotation);
    node.translation = Vector(parent_from_bone.translation);
  }
  gltf.scenes.resize(1);
  gltf.scenes[0].name = "mocap";
  gltf.scenes[0].nodes = {0, 1};
  gltf.defaultScene = 0;

  // The skin: inverse bind matrices (bone_from_glTF-root, column-major 4x4) of the bind pose,
  // which the Armature node's turn into Y-up is part of.
  tinygltf::Skin skin;
  skin.name = "cmu_mb";
  skin.skeleton = bone_node(tree.Root());
  std::vector<float> inverse_bind(16 * num_bones);
  const RigidTransformd yup_from_world(Eigen::Quaterniond(YUpFromWorld()), Eigen::Vector3d::Zero());
  const RigidTransformd world_from_model(world_from_model_bind_rotation, Eigen::Vector3d::Zero());
  for (int bone = 0; bone < num_bones; ++bone) {
    skin.joints.push_back(bone_node(bone));
    const RigidTransformd yup_from_bone = yup_from_world * world_from_model * model_from_bone_rest[bone];
    Eigen::Matrix4d matrix = Eigen::Matrix4d::Identity();
    matrix.topRows<3>() = yup_from_bone.Inverse().ToMatrix3x4();
    for (int i = 0; i < 16; ++i) inverse_bind[16 * bone + i] = static_cast<float>(matrix(i % 4, i / 4));
  }
  skin.inverseBindMatrices = AddFloatAccessor(&gltf, inverse_bind, 16, TINYGLTF_TYPE_MAT4, false);
  gltf.skins.push_back(skin);

  // The mesh: the template for the subject's bone lengths with shape scores zero, in the bind
  // pose's Y-up axes; the shape components are morph targets.
  BodyShape base_shape = clip.shape;
  base_shape.shape.setZero();
  BodyState<double> state(model);
  SetShape(model, base_shape, &state);
  const Eigen::Matrix3d yup_from_model_bind = YUpFromWorld() * world_from_model_bind;
  std::vector<float> positions(3 * num_vertices);
  for (int v = 0; v < num_vertices; ++v) {
    const Eigen::Vector3d position = yup_from_model_bind * state.template_vertices.col(v).cast<double>();
    for (int axis = 0; axis < 3; ++axis) positions[3 * v + axis] = static_cast<float>(position[axis]);
  }
  tinygltf::Primitive primitive;
  primitive.mode = TINYGLTF_MODE_TRIANGLES;
  primitive.attributes["POSITION"] =
      AddFloatAccessor(&gltf, positions, 3, TINYGLTF_TYPE_VEC3, true, TINYGLTF_TARGET_ARRAY_BUFFER);

  std::vector<uint32_t> indices;
  for (const std::vector<int>& face : model.Data().faces) {
    for (size_t k = 1; k + 1 < face.size(); ++k) {
      indices.push_back(static_cast<uint32_t>(face[0]));
      indices.push_back(static_cast<uint32_t>(face[k]));
      indices.push_back(static_cast<uint32_t>(face[k + 1]));
    }
  }
  tinygltf::Accessor index_accessor;
  index_accessor.bufferView =
      AddBufferView(&gltf, indices.data(), indices.size() * sizeof(uint32_t), TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
  index_accessor.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
  index_accessor.count = indices.size();
  index_accessor.type = TINYGLTF_TYPE_SCALAR;
  gltf.accessors.push_back(index_accessor);
  primitive.indices = static_cast<int>(gltf.accessors.size()) - 1;

  // Skinning weights in sets of four, heaviest first, padded with zero weights.
  const BodyModelData& data = model.Data();
  const int weight_sets = std::max(1, (model.MaxWeightsPerVertex() + 3) / 4);
  std::vector<std::vector<uint16_t>> joint_sets(weight_sets, std::vector<uint16_t>(4 * num_vertices, 0));
  std::vector<std::vector<float>> weight_values(weight_sets, std::vector<float>(4 * num_vertices, 0.0f));
  for (int v = 0; v < num_vertices; ++v) {
    std::vector<std::pair<float, int>> weights;
    for (int k = data.weight_offsets[v]; k < data.weight_offsets[v + 1]; ++k) {
      weights.emplace_back(data.weight_values[k], data.weight_bones[k]);
    }
    std::sort(weights.begin(), weights.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
    for (size_t k = 0; k < weights.size(); ++k) {
      joint_sets[k / 4][4 * v + k % 4] = static_cast<uint16_t>(weights[k].second);
      weight_values[k / 4][4 * v + k % 4] = weights[k].first;
    }
  }
  for (int set = 0; set < weight_sets; ++set) {
    tinygltf::Accessor joints_accessor;
    joints_accessor.bufferView = AddBufferView(&gltf, joint_sets[set].data(), joint_sets[set].size() * sizeof(uint16_t),
                                               TINYGLTF_TARGET_ARRAY_BUFFER);
    joints_accessor.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
    joints_accessor.count = num_vertices;
    joints_accessor.type = TINYGLTF_TYPE_VEC4;
    gltf.accessors.push_back(joints_accessor);
    primitive.attributes["JOINTS_" + std::to_string(set)] = static_cast<int>(gltf.accessors.size()) - 1;
    primitive.attributes["WEIGHTS_" + std::to_string(set)] =
        AddFloatAccessor(&gltf, weight_values[set], 4, TINYGLTF_TYPE_VEC4, false, TINYGLTF_TARGET_ARRAY_BUFFER);
  }

  // Morph targets: displacement per unit shape score, in the bind pose's axes.
  tinygltf::Mesh mesh;
  mesh.name = "body";
  tinygltf::Value::Array target_names;
  for (int component = 0; component < model.NumShapeComponents(); ++component) {
    std::vector<float> displacement(3 * num_vertices);
    for (int v = 0; v < num_vertices; ++v) {
      const Eigen::Vector3d basis = data.shape_basis.block<3, 1>(3 * v, component).cast<double>();
      const Eigen::Vector3d turned = yup_from_model_bind * basis;
      for (int axis = 0; axis < 3; ++axis) displacement[3 * v + axis] = static_cast<float>(turned[axis]);
    }
    primitive.targets.push_back(
        {{"POSITION", AddFloatAccessor(&gltf, displacement, 3, TINYGLTF_TYPE_VEC3, true, TINYGLTF_TARGET_ARRAY_BUFFER)}});
    mesh.weights.push_back(clip.shape.shape[component]);
    target_names.emplace_back("shape_" + std::to_string(component));
  }
  if (!target_names.empty()) mesh.extras = tinygltf::Value(tinygltf::Value::Object{{"targetNames", tinygltf::Value(target_names)}});
  mesh.primitives.push_back(primitive);
  gltf.meshes.push_back(mesh);

  // The animation: local rotation of every bone per frame, root translation.
  const int num_frames = static_cast<int>(clip.poses.size());
  std::vector<float> times(num_frames);
  for (int frame = 0; frame < num_frames; ++frame) times[frame] = static_cast<float>(frame / clip.fps);
  tinygltf::Animation animation;
  animation.name = "track";
  const int time_accessor = AddFloatAccessor(&gltf, times, 1, TINYGLTF_TYPE_SCALAR, true);
  std::vector<std::vector<float>> rotations(num_bones, std::vector<float>(4 * num_frames));
  std::vector<float> root_translations(3 * num_frames);
  for (int frame = 0; frame < num_frames; ++frame) {
    const Pose& pose = clip.poses[frame];
    pose.CheckFor(model);
    for (int bone = 0; bone < num_bones; ++bone) {
      const int parent = tree.Parent(bone);
      Eigen::Quaterniond local;
      if (parent < 0) {
        // world_from_bone of the root: world_from_model (root rotation) times its rest rotation.
        local = AxisAngleToQuaternion(Eigen::Vector3d(pose.root_rotation_rad)) * model_from_bone_rest[bone].rotation;
        const Eigen::Vector3d& translation = pose.root_translation_m;
        for (int axis = 0; axis < 3; ++axis) root_translations[3 * frame + axis] = static_cast<float>(translation[axis]);
      } else {
        const RigidTransformd parent_from_bone_rest = model_from_bone_rest[parent].Inverse() * model_from_bone_rest[bone];
        local = parent_from_bone_rest.rotation * AxisAngleToQuaternion(Eigen::Vector3d(pose.bone_rotations_rad.col(bone)));
      }
      // Keep neighbouring keys in one hemisphere so LINEAR interpolation takes the short way.
      local.normalize();
      if (frame > 0) {
        const float* previous = &rotations[bone][4 * (frame - 1)];
        const double dot = previous[0] * local.x() + previous[1] * local.y() + previous[2] * local.z() + previous[3] * local.w();
        if (dot < 0) local.coeffs() = -local.coeffs();
      }
      for (int i = 0; i < 4; ++i) rotations[bone][4 * frame + i] = static_cast<float>(local.coeffs()[i]);
    }
  }
  auto add_channel = [&](int node, const std::string& path, int output) {
    tinygltf::AnimationSampler sampler;
    sampler.input = time_accessor;
    sampler.output = output;
    sampler.interpolation = "LINEAR";
    animation.samplers.push_back(sampler);
    tinygltf::AnimationChannel channel;
    channel.sampler = static_cast<int>(animation.samplers.size()) - 1;
    channel.target_node = node;
    channel.target_path = path;
    animation.channels.push_back(channel);
  };
  for (int bone = 0; bone < num_bones; ++bone) {
    add_channel(bone_node(bone), "rotation", AddFloatAccessor(&gltf, rotations[bone], 4, TINYGLTF_TYPE_VEC4, false));
  }
  add_channel(bone_node(tree.Root()), "translation",
              AddFloatAccessor(&gltf, root_translations, 3, TINYGLTF_TYPE_VEC3, false));
  gltf.animations.push_back(animation);

  gltf.asset.extras = tinygltf::Value(tinygltf::Value::Object{
      {"fps", tinygltf::Value(clip.fps)},
      {"frames", tinygltf::Value(num_frames)},
      {"first_frame", tinygltf::Value(clip.first_frame)},
      {"held_frames", tinygltf::Value(static_cast<int>(clip.held_frames.size()))},
      {"body_model", tinygltf::Value(model.Name())},
      {"world", tinygltf::Value(std::string("the Armature node turns the capture's Z-up world into glTF's Y-up"))}});
  gltf.buffers[0].name = "data";

  std::ostringstream stream;
  tinygltf::TinyGLTF writer;
  if (!writer.WriteGltfSceneToStream(&gltf, stream, false, true)) {
    throw std::runtime_error("tinygltf could not serialise the glTF model");
  }
  std::string bytes = stream.str();
  if (stats != nullptr) {
    stats->bytes = bytes.size();
    stats->vertices = num_vertices;
    stats->triangles = static_cast<int>(indices.size() / 3);
    stats->joints = num_bones;
    stats->frames = num_frames;
    stats->morph_targets = model.NumShapeComponents();
    stats->weight_sets = weight_sets;
  }
  return bytes;
}

GlbStats WriteGlb(const BodyModel& model, const PoseClip& clip, const std::filesystem::path& path) {
  GlbStats stats;
  WriteFileAtomically(path, GlbOfClip(model, clip, &stats));
  return stats;
}

}  // namespace mocap
