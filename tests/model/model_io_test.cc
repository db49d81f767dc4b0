#include "model/model_io.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/file_util.h"
#include "tests/scratch_folder.h"
#include "tests/model/test_models.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

std::string ReadError(const fs::path& path) {
  try {
    ReadBodyModel(path);
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

TEST(ModelIoTest, RoundTripIsExact) {
  const BodyModel& model = testing::SmallBody();
  const testing::ScratchFolder folder;
  const fs::path path = folder / "round_trip.mbm";
  WriteBodyModel(model, path);
  const BodyModel loaded = ReadBodyModel(path);
  const BodyModelData& a = model.Data();
  const BodyModelData& b = loaded.Data();
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.up_in_model, b.up_in_model);
  EXPECT_EQ(a.forward_in_model, b.forward_in_model);
  EXPECT_EQ(a.bone_names, b.bone_names);
  EXPECT_EQ(a.bone_parents, b.bone_parents);
  for (size_t i = 0; i < a.rest_rotations.size(); ++i) {
    EXPECT_EQ(a.rest_rotations[i].coeffs(), b.rest_rotations[i].coeffs());
  }
  EXPECT_EQ(a.child_offsets, b.child_offsets);
  EXPECT_EQ(a.mean_bone_lengths_m, b.mean_bone_lengths_m);
  EXPECT_EQ(a.mean_vertices_m, b.mean_vertices_m);
  EXPECT_EQ(a.length_basis, b.length_basis);
  EXPECT_EQ(a.shape_basis, b.shape_basis);
  EXPECT_EQ(a.shape_stddev, b.shape_stddev);
  EXPECT_EQ(a.weight_offsets, b.weight_offsets);
  EXPECT_EQ(a.weight_bones, b.weight_bones);
  EXPECT_EQ(a.weight_values, b.weight_values);
  EXPECT_EQ(a.faces, b.faces);
  EXPECT_EQ(b.length_components_m.cols(), 0);  // the small body has none
}

TEST(ModelIoTest, DamagedFilesGiveClearErrors) {
  const testing::ScratchFolder folder;
  const fs::path good = folder / "good.mbm";
  WriteBodyModel(testing::SmallBody(), good);
  const std::string bytes = ReadFileToString(good);

  const fs::path truncated = folder / "truncated.mbm";
  WriteFileAtomically(truncated, bytes.substr(0, bytes.size() / 2));
  EXPECT_THAT(ReadError(truncated), HasSubstr("truncated.mbm: truncated"));

  std::string flipped = bytes;
  flipped[bytes.size() / 2] = static_cast<char>(flipped[bytes.size() / 2] ^ 0x10);
  const fs::path corrupt = folder / "corrupt.mbm";
  WriteFileAtomically(corrupt, flipped);
  EXPECT_THAT(ReadError(corrupt), HasSubstr("corrupt.mbm: corrupt (checksum mismatch)"));

  std::string future = bytes;
  future[8] = 9;  // format version 9
  const fs::path version = folder / "version.mbm";
  WriteFileAtomically(version, future);
  EXPECT_THAT(ReadError(version), HasSubstr("format version 9, this build reads version 1"));

  const fs::path other = folder / "other.mbm";
  WriteFileAtomically(other, "ply\nformat ascii 1.0\n");
  EXPECT_THAT(ReadError(other), HasSubstr("other.mbm: not a mocap body model file"));

  EXPECT_THAT(ReadError(folder / "missing.mbm"), HasSubstr("missing.mbm: cannot open"));
}

// Re-encodes a model file with one payload field changed, with a valid header and checksum
// (the layout of docs/model_format.md), so that only the model's own checks can catch it.
std::string WithField(const std::string& file_bytes, const std::string& key, const nlohmann::json& value) {
  nlohmann::json payload = nlohmann::json::from_cbor(file_bytes.begin() + 32, file_bytes.end());
  payload[key] = value;
  const std::vector<uint8_t> cbor = nlohmann::json::to_cbor(payload);
  uint64_t hash = 1469598103934665603ull;
  for (uint8_t byte : cbor) hash = (hash ^ byte) * 1099511628211ull;
  std::string bytes = file_bytes.substr(0, 16);
  for (int i = 0; i < 8; ++i) bytes.push_back(static_cast<char>((uint64_t{cbor.size()} >> (8 * i)) & 0xff));
  for (int i = 0; i < 8; ++i) bytes.push_back(static_cast<char>((hash >> (8 * i)) & 0xff));
  bytes.append(cbor.begin(), cbor.end());
  return bytes;
}

TEST(ModelIoTest, ContentsFailingTheModelChecksAreRejected) {
  const testing::ScratchFolder folder;
  const fs::path good = folder / "good2.mbm";
  WriteBodyModel(testing::SmallBody(), good);
  const std::string bytes = ReadFileToString(good);
  const BodyModelData& data = testing::SmallBody().Data();

  // The same file re-encoded reads back: the helper itself is sound.
  const fs::path same = folder / "same.mbm";
  WriteFileAtomically(same, WithField(bytes, "name", data.name));
  EXPECT_NO_THROW(ReadBodyModel(same));

  std::vector<float> weights = data.weight_values;
  weights[0] *= 0.5f;
  const auto* weight_bytes = reinterpret_cast<const uint8_t*>(weights.data());
  const fs::path bad_weights = folder / "bad_weights.mbm";
  WriteFileAtomically(bad_weights, WithField(bytes, "weight_values_f32",
                                             nlohmann::json::binary(std::vector<uint8_t>(
                                                 weight_bytes, weight_bytes + 4 * weights.size()))));
  EXPECT_THAT(ReadError(bad_weights), HasSubstr("bad_weights.mbm: BodyModel: weights of vertex 0 sum to"));

  std::vector<int32_t> bones = data.weight_bones;
  bones[3] = 99;
  const auto* bone_bytes = reinterpret_cast<const uint8_t*>(bones.data());
  const fs::path bad_bones = folder / "bad_bones.mbm";
  WriteFileAtomically(bad_bones, WithField(bytes, "weight_bones_i32",
                                           nlohmann::json::binary(std::vector<uint8_t>(
                                               bone_bytes, bone_bytes + 4 * bones.size()))));
  EXPECT_THAT(ReadError(bad_bones), HasSubstr("bone index 99 out of range"));

  const fs::path short_array = folder / "short.mbm";
  WriteFileAtomically(short_array, WithField(bytes, "mean_vertices_m", nlohmann::json::binary({1, 2, 3})));
  EXPECT_THAT(ReadError(short_array), HasSubstr("field 'mean_vertices_m' holds 3 bytes, expected"));

  const fs::path missing = folder / "missing_field.mbm";
  nlohmann::json payload = nlohmann::json::from_cbor(bytes.begin() + 32, bytes.end());
  WriteFileAtomically(missing, WithField(bytes, "num_bones", "thirty-one"));
  EXPECT_THAT(ReadError(missing), HasSubstr("field 'num_bones' is not an integer"));
}

// The subjects' length components (optional) come back exactly; a truncated array is named.
TEST(ModelIoTest, LengthComponentsRoundTrip) {
  BodyModelData data = testing::SmallBody().Data();
  data.length_components_m = Eigen::MatrixXd::Random(static_cast<Eigen::Index>(data.bone_names.size()), 3) * 0.05;
  const testing::ScratchFolder folder;
  const fs::path path = folder / "components.mbm";
  WriteBodyModel(BodyModel(data), path);
  EXPECT_EQ(ReadBodyModel(path).LengthComponents(), data.length_components_m);

  const std::string bytes = ReadFileToString(path);
  const fs::path short_array = folder / "short_components.mbm";
  WriteFileAtomically(short_array, WithField(bytes, "length_components_m", nlohmann::json::binary({1, 2, 3})));
  EXPECT_THAT(ReadError(short_array), HasSubstr("short_components.mbm: field 'length_components_m' holds 3 bytes"));

  data.length_components_m(0, 1) = std::nan("");
  EXPECT_THROW(BodyModel{data}, std::invalid_argument);
}

}  // namespace
}  // namespace mocap
