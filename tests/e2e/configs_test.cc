// Every file in configs/ loads and passes its checks; a config without a loader fails here, so
// each new kind of config comes with one.
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "capture/sequence_silhouettes.h"
#include "core/config.h"
#include "core/error.h"
#include "model/rig.h"
#include "tracking/physics_options.h"
#include "tracking/tracker_options.h"
#include "tests/model/test_models.h"
#include "tests/scratch_folder.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;

// Writes `text` to `path` and loads it with `load`: the InputError's message, or "" when it loads.
template <typename Load>
std::string LoadError(const fs::path& path, const std::string& text, Load load) {
  fs::create_directories(path.parent_path());
  std::ofstream(path) << text;
  try {
    load(path);
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

TEST(ConfigsTest, EveryConfigLoads) {
  int loaded = 0;
  for (const auto& entry : fs::recursive_directory_iterator(fs::path(MOCAP_SOURCE_DIR) / "configs")) {
    if (!entry.is_regular_file()) continue;
    const fs::path& path = entry.path();
    SCOPED_TRACE(path.string());
    ASSERT_EQ(path.extension(), ".json") << "configs are JSON";
    if (path.parent_path().filename() == "rigs") {
      EXPECT_NO_THROW(Rig(testing::SmallBody(), ReadRigConfig(path)));
    } else if (path.filename() == "tracker.json") {
      EXPECT_NO_THROW(ReadTrackerOptions(path));
    } else if (path.filename() == "physics.json") {
      EXPECT_NO_THROW(ReadPhysicsOptions(path));
    } else if (path.filename() == "silhouettes.json") {
      EXPECT_NO_THROW(ReadSilhouetteOptions(path));
    } else {
      ADD_FAILURE() << "no loader for this config: add it to tests/e2e/configs_test.cc";
    }
    ++loaded;
  }
  EXPECT_GE(loaded, 1);
}

// The physics config is read strictly: an unknown key or a bad value names the file and key.
TEST(ConfigsTest, PhysicsConfigRejectsUnknownKeysAndBadValues) {
  const testing::ScratchFolder folder;
  const auto message_of = [&folder](const std::string& text) { return LoadError(folder / "physics.json", text, ReadPhysicsOptions); };
  const std::string unknown = message_of(R"({"inertia": {"density": 1000}})");
  EXPECT_NE(unknown.find("physics.json"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("density"), std::string::npos) << unknown;
  const std::string negative = message_of(R"({"inertia": {"density_kg_m3": -5}})");
  EXPECT_NE(negative.find("density_kg_m3"), std::string::npos) << negative;
  EXPECT_NE(message_of(R"({"inertia": {"voxel_size_m": "small"}})").find("voxel_size_m"), std::string::npos);
  EXPECT_EQ(message_of(R"({"inertia": {"density_kg_m3": 1000}})"), "");
  EXPECT_NE(message_of(R"({"prior": {"no_slip_weight": -1}})").find("prior: no_slip_weight"), std::string::npos);
  EXPECT_NE(message_of(R"({"contacts": {"release_speed_m_s": 0.1}})").find("release_speed_m_s"), std::string::npos);
  EXPECT_NE(message_of(R"({"contacts": {"difference_frames": 0}})").find("difference_frames"), std::string::npos);
  EXPECT_NE(message_of(R"({"contact": {}})").find("'contact'"), std::string::npos);
}

// The tracker config is read strictly too: an unknown key, a value of the wrong type or out of
// range names the file and the key.
TEST(ConfigsTest, TrackerConfigRejectsUnknownKeysAndBadValues) {
  const testing::ScratchFolder folder;
  const auto message_of = [&folder](const std::string& text) { return LoadError(folder / "tracker.json", text, ReadTrackerOptions); };
  const std::string unknown = message_of(R"({"arm_abduction_rad": [0.25]})");
  EXPECT_NE(unknown.find("tracker.json"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("arm_abduction_rad"), std::string::npos) << unknown;
  EXPECT_NE(message_of(R"({"arm_abductions_rad": 0.25})").find("arm_abductions_rad"), std::string::npos);
  EXPECT_NE(message_of(R"({"arm_abductions_rad": []})").find("tracker.json"), std::string::npos);
  EXPECT_NE(message_of(R"({"arm_abductions_rad": [0.25, 2.5]})").find("tracker.json"), std::string::npos);
  EXPECT_NE(message_of(R"({"twist_prior_weight": -1})").find("tracker.json"), std::string::npos);
  EXPECT_NE(message_of(R"({"bend_prior_weight": "strong"})").find("bend_prior_weight"), std::string::npos);
  EXPECT_NE(message_of(R"({"recheck_cost_ratio": 0.5})").find("tracker.json"), std::string::npos);
  EXPECT_NE(message_of(R"({"recheck_frames": 0})").find("tracker.json"), std::string::npos);
  EXPECT_NE(message_of(R"({"trust_region_radius": 0})").find("tracker.json"), std::string::npos);
  EXPECT_NE(message_of(R"({"model_points_per_bone": -1})").find("tracker.json"), std::string::npos);
  EXPECT_EQ(message_of(R"({"arm_abductions_rad": [0.25, 1.0], "twist_prior_weight": 0})"), "");
  EXPECT_EQ(message_of(R"({"recheck_cost_ratio": 1.3, "recheck_frames": 5})"), "");
  EXPECT_EQ(message_of(R"({"trust_region_radius": 1e4, "model_points_per_bone": 0})"), "");
}

// What a run records of its physics settings (summary.json) is the whole config: every section
// and key of the shipped file, with its values, and it reads back to the same options.
TEST(ConfigsTest, PhysicsSettingsAsRecordedReadBackTheSame) {
  const fs::path shipped = fs::path(MOCAP_SOURCE_DIR) / "configs" / "physics.json";
  nlohmann::json file = ReadJsonFile(shipped);
  file.erase("description");
  const nlohmann::json recorded = PhysicsOptionsJson(ReadPhysicsOptions(shipped));
  EXPECT_EQ(recorded, file) << recorded.dump(1);

  // Every value away from the shipped one still reads back (no key is left to its default).
  PhysicsOptions changed = ReadPhysicsOptions(shipped);
  changed.write_dynamics = !changed.write_dynamics;
  changed.inertia.density_kg_m3 += 1;
  changed.contacts.release_speed_m_s += 0.1;
  changed.contacts.hands = !changed.contacts.hands;
  changed.contacts.difference_frames += 1;
  changed.prior.dynamics_loss_scale += 1;
  changed.refine.window_frames += 1;
  changed.refine.joint_torque_units = !changed.refine.joint_torque_units;
  changed.refine.max_iterations += 1;
  const testing::ScratchFolder folder;
  std::ofstream(folder / "physics.json") << PhysicsOptionsJson(changed).dump(1);
  EXPECT_EQ(PhysicsOptionsJson(ReadPhysicsOptions(folder / "physics.json")), PhysicsOptionsJson(changed));
  EXPECT_NE(PhysicsOptionsJson(changed), recorded);
}

}  // namespace
}  // namespace mocap
