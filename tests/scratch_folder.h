// A fresh folder for a test's files, removed when the test is done with it.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>

namespace mocap::testing {

// An empty folder under the system's temporary folder, made by the constructor and removed with
// everything in it by the destructor. Removing at the end of the test body leaves the folder
// behind whenever an ASSERT returns early; a destructor runs either way. ctest runs the cases in
// parallel, each in its own process, so the name holds the running test's suite and name and the
// process id: mocap_<suite>_<test>[_<tag>]_<pid>. Set MOCAP_KEEP_TEST_FOLDERS to keep the
// folders for a look after the run.
class ScratchFolder {
 public:
  // `tag` tells apart folders one test holds at once; outside a test (a static built before the
  // first one) it is the whole name: mocap_<tag>_<pid>. A leftover of that name, from an earlier
  // process with the same id, is removed first.
  explicit ScratchFolder(const std::string& tag = "") {
    const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = "mocap_";
    if (info != nullptr) name += std::string(info->test_suite_name()) + "_" + info->name();
    if (!tag.empty()) name += (info != nullptr ? "_" : "") + tag;
    if (info == nullptr && tag.empty()) name += "scratch";
    name += "_" + std::to_string(::getpid());
    // Parameterized tests are named suite/test/param.
    for (char& character : name) {
      if (character == '/') character = '_';
    }
    path_ = std::filesystem::temp_directory_path() / name;
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }

  ~ScratchFolder() {
    if (std::getenv("MOCAP_KEEP_TEST_FOLDERS") != nullptr) {
      std::fprintf(stderr, "MOCAP_KEEP_TEST_FOLDERS is set: keeping %s\n", path_.c_str());
      return;
    }
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }

  ScratchFolder(const ScratchFolder&) = delete;
  ScratchFolder& operator=(const ScratchFolder&) = delete;

  // The folder itself, for calls that take a path.
  const std::filesystem::path& Path() const { return path_; }

  // A path inside the folder: Path() / relative.
  std::filesystem::path operator/(const std::filesystem::path& relative) const { return path_ / relative; }

 private:
  std::filesystem::path path_;
};

}  // namespace mocap::testing
