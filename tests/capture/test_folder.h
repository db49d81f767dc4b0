// A test fixture with a fresh folder per test case and process (ctest runs cases in parallel).
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "tests/scratch_folder.h"

namespace mocap::testing {

class TestFolderTest : public ::testing::Test {
 protected:
  // Writes `text` to folder_/relative (creating its folders) and returns the path.
  std::filesystem::path Write(const std::string& relative, const std::string& text) const {
    const std::filesystem::path path = folder_ / relative;
    std::filesystem::create_directories(path.parent_path());
    std::ofstream(path) << text;
    return path;
  }

  // Made before the test body, removed after TearDown (see ScratchFolder).
  const ScratchFolder scratch_;
  const std::filesystem::path folder_ = scratch_.Path();
};

}  // namespace mocap::testing
