// A temporary folder for one test: made fresh under a random name, removed with everything in it
// when the object goes (also when the test failed part-way), so tests leave nothing behind.
#pragma once

#include <stdlib.h>

#include <cerrno>
#include <filesystem>
#include <string>
#include <system_error>

namespace eh::testing {

/// An RAII temporary folder: `parent`/`prefix`XXXXXX made with mkdtemp (mode 0700, a name no
/// other process holds), removed recursively by the destructor, which never throws.
class TempFolder {
 public:
  /// Makes the folder under std::filesystem::temp_directory_path() ($TMPDIR when set, else
  /// /tmp); throws std::system_error if it cannot, which fails the test.
  explicit TempFolder(const std::string& prefix)
      : TempFolder(prefix, std::filesystem::temp_directory_path()) {}
  /// Makes the folder under `parent`.
  TempFolder(const std::string& prefix, const std::filesystem::path& parent) {
    std::string pattern = (parent / (prefix + "XXXXXX")).string();
    if (mkdtemp(pattern.data()) == nullptr) {
      const int error = errno;
      throw std::system_error(error, std::generic_category(), "mkdtemp " + pattern);
    }
    path_ = pattern;
  }
  ~TempFolder() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempFolder(const TempFolder&) = delete;
  TempFolder& operator=(const TempFolder&) = delete;
  TempFolder(TempFolder&&) = delete;
  TempFolder& operator=(TempFolder&&) = delete;

  /// The folder (absolute when `parent` is).
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace eh::testing
