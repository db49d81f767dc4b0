// Every file in configs/ loads and passes its checks; a config without a loader fails here, so
// each new kind of config comes with one.
#include <filesystem>

#include <gtest/gtest.h>

#include "capture/sequence_silhouettes.h"
#include "model/rig.h"
#include "tracking/tracker_options.h"
#include "tests/model/test_models.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;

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
    } else if (path.filename() == "silhouettes.json") {
      EXPECT_NO_THROW(ReadSilhouetteOptions(path));
    } else {
      ADD_FAILURE() << "no loader for this config: add it to tests/e2e/configs_test.cc";
    }
    ++loaded;
  }
  EXPECT_GE(loaded, 1);
}

}  // namespace
}  // namespace mocap
