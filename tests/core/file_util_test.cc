#include "core/file_util.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/scratch_folder.h"

namespace mocap {
namespace {

namespace fs = std::filesystem;

TEST(FileUtilTest, WritesAtomicallyAndReadsBack) {
  const testing::ScratchFolder dir;
  const fs::path path = dir / "sub" / "out.txt";
  WriteFileAtomically(path, "first");
  WriteFileAtomically(path, "second version");
  EXPECT_EQ(ReadFileToString(path), "second version");
  // No temporary files are left behind.
  int entries = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(dir / "sub")) ++entries;
  EXPECT_EQ(entries, 1);
}

TEST(FileUtilTest, FailedWriteLeavesTheOldFile) {
  const testing::ScratchFolder dir;
  const fs::path path = dir / "out.txt";
  WriteFileAtomically(path, "kept");
  // A folder in place of the parent makes the write fail; a folder as target makes rename fail.
  const fs::path blocked = dir / "folder";
  fs::create_directories(blocked / "inner");
  EXPECT_THROW(WriteFileAtomically(blocked, "x"), InputError);
  EXPECT_TRUE(fs::is_directory(blocked));
  EXPECT_EQ(ReadFileToString(path), "kept");
}

TEST(FileUtilTest, MissingFileNamesThePath) {
  try {
    ReadFileToString("/nonexistent/file.json");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("/nonexistent/file.json"), std::string::npos);
  }
}

}  // namespace
}  // namespace mocap
