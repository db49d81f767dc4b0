#include "model/model_io.h"

#include <stdexcept>

#include <nlohmann/json.hpp>

#include "core/binary_container.h"
#include "core/error.h"

namespace mocap {
namespace {

constexpr ContainerMagic kMagic = {'M', 'O', 'C', 'A', 'P', 'B', 'M', '\n'};

}  // namespace

void WriteBodyModel(const BodyModel& model, const std::filesystem::path& path) {
  const BodyModelData& data = model.Data();
  const size_t num_bones = model.NumBones();
  const size_t num_vertices = model.NumVertices();

  nlohmann::json payload;
  payload["name"] = data.name;
  payload["units"] = "m";
  payload["up"] = {data.up_in_model.x(), data.up_in_model.y(), data.up_in_model.z()};
  payload["forward"] = {data.forward_in_model.x(), data.forward_in_model.y(),
                        data.forward_in_model.z()};
  payload["num_bones"] = num_bones;
  payload["num_vertices"] = num_vertices;
  payload["num_shape_components"] = model.NumShapeComponents();
  payload["num_weights"] = model.NumWeights();
  payload["bone_names"] = data.bone_names;
  payload["bone_parents"] = data.bone_parents;
  std::vector<double> rotations;
  for (const Eigen::Quaterniond& rotation : data.rest_rotations) {
    rotations.insert(rotations.end(), rotation.coeffs().data(), rotation.coeffs().data() + 4);
  }
  payload["rest_rotations_xyzw"] = Blob(rotations.data(), rotations.size());
  payload["child_offsets"] = Blob(data.child_offsets.data(), data.child_offsets.size());
  payload["mean_bone_lengths_m"] = Blob(data.mean_bone_lengths_m.data(), num_bones);
  payload["mean_vertices_m"] = Blob(data.mean_vertices_m.data(), data.mean_vertices_m.size());
  payload["length_basis_f32"] = Blob(data.length_basis.data(), data.length_basis.size());
  payload["shape_basis_f32"] = Blob(data.shape_basis.data(), data.shape_basis.size());
  payload["shape_stddev"] = Blob(data.shape_stddev.data(), data.shape_stddev.size());
  if (data.length_components_m.cols() > 0) {
    payload["num_length_components"] = data.length_components_m.cols();
    payload["length_components_m"] = Blob(data.length_components_m.data(), data.length_components_m.size());
  }
  payload["weight_offsets_i32"] = Blob(data.weight_offsets.data(), data.weight_offsets.size());
  payload["weight_bones_i32"] = Blob(data.weight_bones.data(), data.weight_bones.size());
  payload["weight_values_f32"] = Blob(data.weight_values.data(), data.weight_values.size());
  WritePolygons(data.faces, "face", &payload);

  // Optional landmark regressors, compressed rows like the weights.
  if (!data.head_regressor.empty()) payload["head_regressor"] = SparseRowsPayload(data.head_regressor);
  if (!data.tail_regressor.empty()) payload["tail_regressor"] = SparseRowsPayload(data.tail_regressor);
  WriteContainer(path, kMagic, kBodyModelFormatVersion, payload);
}

BodyModel ReadBodyModel(const std::filesystem::path& path) {
  const std::string file = path.string();
  const nlohmann::json payload =
      ReadContainer(path, kMagic, kBodyModelFormatVersion, "mocap body model");
  const PayloadReader reader(payload, file);
  constexpr int64_t kMaxCount = int64_t{1} << 31;
  const size_t num_bones = reader.Count("num_bones", 1, 10000);
  const size_t num_vertices = reader.Count("num_vertices", 1, kMaxCount / 3);
  const size_t num_components = reader.Count("num_shape_components", 0, 10000);
  const size_t num_weights = reader.Count("num_weights", 1, kMaxCount);

  BodyModelData data;
  data.name = reader.String("name");
  if (reader.String("units") != "m") throw InputError(file + ": field 'units' must be \"m\"");
  try {
    const auto up = reader.Field("up").get<std::vector<double>>();
    if (up.size() != 3) throw InputError(file + ": field 'up' must hold 3 numbers");
    data.up_in_model = Eigen::Vector3d(up[0], up[1], up[2]);
    const auto forward = reader.Field("forward").get<std::vector<double>>();
    if (forward.size() != 3) throw InputError(file + ": field 'forward' must hold 3 numbers");
    data.forward_in_model = Eigen::Vector3d(forward[0], forward[1], forward[2]);
    data.bone_names = reader.Field("bone_names").get<std::vector<std::string>>();
    data.bone_parents = reader.Field("bone_parents").get<std::vector<int>>();
  } catch (const nlohmann::json::exception& error) {
    throw InputError(file + ": malformed skeleton fields (" + error.what() + ")");
  }
  if (data.bone_names.size() != num_bones || data.bone_parents.size() != num_bones) {
    throw InputError(file + ": bone names and parents must have num_bones entries");
  }
  const std::vector<double> rotations = reader.Vector<double>("rest_rotations_xyzw", 4 * num_bones);
  for (size_t bone = 0; bone < num_bones; ++bone) {
    data.rest_rotations.emplace_back(rotations[4 * bone + 3], rotations[4 * bone],
                                     rotations[4 * bone + 1], rotations[4 * bone + 2]);
  }
  data.child_offsets.resize(3, static_cast<Eigen::Index>(num_bones));
  reader.Array("child_offsets", 3 * num_bones, data.child_offsets.data());
  data.mean_bone_lengths_m.resize(static_cast<Eigen::Index>(num_bones));
  reader.Array("mean_bone_lengths_m", num_bones, data.mean_bone_lengths_m.data());
  data.mean_vertices_m.resize(3, static_cast<Eigen::Index>(num_vertices));
  reader.Array("mean_vertices_m", 3 * num_vertices, data.mean_vertices_m.data());
  data.length_basis.resize(static_cast<Eigen::Index>(3 * num_vertices),
                           static_cast<Eigen::Index>(num_bones));
  reader.Array("length_basis_f32", data.length_basis.size(), data.length_basis.data());
  data.shape_basis.resize(static_cast<Eigen::Index>(3 * num_vertices),
                          static_cast<Eigen::Index>(num_components));
  reader.Array("shape_basis_f32", data.shape_basis.size(), data.shape_basis.data());
  data.shape_stddev.resize(static_cast<Eigen::Index>(num_components));
  reader.Array("shape_stddev", num_components, data.shape_stddev.data());
  if (payload.contains("num_length_components")) {
    const size_t num_length_components = reader.Count("num_length_components", 0, static_cast<int64_t>(num_bones));
    data.length_components_m.resize(static_cast<Eigen::Index>(num_bones), static_cast<Eigen::Index>(num_length_components));
    reader.Array("length_components_m", num_bones * num_length_components, data.length_components_m.data());
  }
  data.weight_offsets = reader.Vector<int32_t>("weight_offsets_i32", num_vertices + 1);
  data.weight_bones = reader.Vector<int32_t>("weight_bones_i32", num_weights);
  data.weight_values = reader.Vector<float>("weight_values_f32", num_weights);
  data.faces = ReadPolygons(reader, "face");
  for (const auto& [key, regressor] : {std::make_pair(std::string("head_regressor"), &data.head_regressor),
                                       std::make_pair(std::string("tail_regressor"), &data.tail_regressor)}) {
    if (payload.contains(key)) *regressor = ReadSparseRows(PayloadReader(payload.at(key), file + ": " + key), num_bones);
  }
  try {
    return BodyModel(std::move(data));
  } catch (const std::invalid_argument& error) {
    throw InputError(file + ": " + error.what());
  }
}

}  // namespace mocap
