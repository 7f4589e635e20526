// A test fixture with a fresh temporary directory per test, removed after it.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>

namespace planet::testing {

/// Every regular file under `root`, by path relative to `root`, with its
/// bytes; a single file `root` gives one entry named "". For byte-identity
/// checks of whole pyramids (directory or archive).
inline std::map<std::string, std::string> TreeContents(const std::filesystem::path& root) {
  std::map<std::string, std::string> files;
  auto read = [](const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  if (std::filesystem::is_regular_file(root)) {
    files[""] = read(root);
    return files;
  }
  for (const auto& e : std::filesystem::recursive_directory_iterator(root)) {
    if (e.is_regular_file()) {
      files[std::filesystem::relative(e.path(), root).string()] = read(e.path());
    }
  }
  return files;
}

class TempDirTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // One directory, not nested: parameterised tests' names hold '/'
    // ("Stores/AddTest", "Name/0"), which would leave parents behind.
    std::string name = "planet_test_" + std::to_string(getpid()) + "_" +
                       ::testing::UnitTest::GetInstance()->current_test_info()->test_suite_name() +
                       "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::replace(name.begin(), name.end(), '/', '_');
    dir_ = std::filesystem::temp_directory_path() / name;
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  /// `name` inside the test's directory.
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  std::filesystem::path dir_;
};

}  // namespace planet::testing
