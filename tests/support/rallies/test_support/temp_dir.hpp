#pragma once
// Temporary folders of the tests' own. ctest runs every test in its own process, several at once,
// and two runs of the suite may overlap on one machine: a folder named after the process and the
// running test is never shared.
#include <unistd.h>

#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <string_view>
#include <system_error>

#include <gtest/gtest.h>

namespace rallies::test_support {

/// `<tmp>/rallies_<tag>_<pid>`, followed by `_<suite>_<test>` when called inside a test (not in a
/// suite's set-up); characters other than letters, digits and '_' become '_'.
inline std::filesystem::path tempPath(std::string_view tag) {
  std::string name = "rallies_" + std::string(tag) + "_" + std::to_string(::getpid());
  if (const auto* info = ::testing::UnitTest::GetInstance()->current_test_info())
    name += std::string("_") + info->test_suite_name() + "_" + info->name();
  for (char& c : name)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_') c = '_';
  return std::filesystem::temp_directory_path() / name;
}

/// A fresh, empty folder at tempPath(tag), removed with all it holds when the object goes, unless
/// the environment sets RALLIES_KEEP_TEST_DATA (to look at what a test wrote).
class TempDir {
 public:
  explicit TempDir(std::string_view tag) : path_(tempPath(tag)) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    if (std::getenv("RALLIES_KEEP_TEST_DATA")) return;
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::filesystem::path& p) const { return path_ / p; }

 private:
  std::filesystem::path path_;
};

}  // namespace rallies::test_support
