// A fresh folder under the system's temporary directory for one test, removed with everything in
// it when the object goes (also when an assertion ends the test early).
#ifndef RTTLOC_TESTS_CORE_TEMP_DIR_H_
#define RTTLOC_TESTS_CORE_TEMP_DIR_H_

#include <stdlib.h>

#include <filesystem>
#include <stdexcept>
#include <string>

namespace rttloc::test {

class TempDir {
 public:
  explicit TempDir(const std::string& prefix) {
    std::string pattern = (std::filesystem::temp_directory_path() / (prefix + "XXXXXX")).string();
    if (mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp " + pattern);
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace rttloc::test

#endif  // RTTLOC_TESTS_CORE_TEMP_DIR_H_
