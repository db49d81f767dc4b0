#include "core/config.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace mocap {
namespace {

using ::testing::HasSubstr;

enum class Mode { kFast, kExact };

struct TestOptions {
  double loss_scale_px = 3.0;
  int num_samples = 600;
  bool enabled = false;
  std::string name = "x";
  Mode mode = Mode::kFast;
};

TestOptions Load(const std::string& text) {
  const nlohmann::json json = ParseJson(text, "tracker.json");
  JsonObjectReader reader(json, "tracker.json");
  TestOptions options;
  reader.Read("loss_scale_px", &options.loss_scale_px);
  reader.Read("num_samples", &options.num_samples);
  reader.Read("enabled", &options.enabled);
  reader.Read("name", &options.name);
  reader.ReadEnum<Mode>("mode", {{"fast", Mode::kFast}, {"exact", Mode::kExact}}, &options.mode);
  reader.Finish();
  return options;
}

std::string ErrorOf(const std::string& text) {
  try {
    Load(text);
  } catch (const InputError& error) {
    return error.what();
  }
  return "";
}

TEST(ConfigTest, ReadsKnownKeysAndKeepsDefaults) {
  const TestOptions options = Load(R"({"loss_scale_px": 2.5, "mode": "exact"})");
  EXPECT_EQ(options.loss_scale_px, 2.5);
  EXPECT_EQ(options.num_samples, 600);
  EXPECT_EQ(options.mode, Mode::kExact);
}

TEST(ConfigTest, NamesFileAndKeyOfEveryError) {
  EXPECT_THAT(ErrorOf(R"({"loss_scale": 2})"), HasSubstr("tracker.json: unknown key 'loss_scale'"));
  EXPECT_THAT(ErrorOf(R"({"loss_scale_px": "three"})"),
              HasSubstr("tracker.json: loss_scale_px: expected a number"));
  EXPECT_THAT(ErrorOf(R"({"num_samples": 1.5})"),
              HasSubstr("tracker.json: num_samples: expected a whole number"));
  EXPECT_THAT(ErrorOf(R"({"enabled": 1})"), HasSubstr("enabled: expected true or false"));
  EXPECT_THAT(ErrorOf(R"({"mode": "quick"})"),
              HasSubstr("mode: unknown value \"quick\", expected one of fast, exact"));
  EXPECT_THAT(ErrorOf("[1, 2]"), HasSubstr("tracker.json: expected a JSON object"));
}

TEST(ConfigTest, SyntaxErrorsGiveLineAndColumn) {
  EXPECT_THAT(ErrorOf("{\n  \"loss_scale_px\": 2,\n  oops\n}"), HasSubstr("tracker.json:3:"));
}

TEST(ConfigTest, NestedObjectsNameTheirPath) {
  const nlohmann::json json = ParseJson(R"({"silhouette": {"scale": 1, "typo": 2}})", "a.json");
  JsonObjectReader reader(json, "a.json");
  JsonObjectReader child = reader.Child("silhouette");
  double scale = 0;
  child.Read("scale", &scale);
  try {
    child.Finish();
    FAIL() << "unknown nested key accepted";
  } catch (const InputError& error) {
    EXPECT_THAT(error.what(), HasSubstr("a.json: silhouette: unknown key 'typo'"));
  }
}

}  // namespace
}  // namespace mocap
