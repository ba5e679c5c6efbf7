#include "common/files.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace eh {

Status WriteFileAtomically(const std::string& path, const std::string& text, mode_t mode,
                           FolderPolicy folder, int fail_with) {
  auto fail = [&](const std::string& what, int err) {
    return Fail(ErrorCode::kWrite,
                fmt::format("cannot write {}: {} ({})", path, what, std::strerror(err)));
  };
  std::error_code ec;
  const auto dir = std::filesystem::path(path).parent_path();
  if (!dir.empty() && folder == FolderPolicy::kMustExist) {
    if (!std::filesystem::is_directory(dir, ec)) {
      return Fail(ErrorCode::kWrite,
                  fmt::format("cannot write {}: folder {} does not exist", path, dir.string()));
    }
  } else if (!dir.empty()) {
    std::filesystem::create_directories(dir, ec);
    if (ec) {
      return Fail(ErrorCode::kWrite, fmt::format("cannot write {}: cannot create its folder ({})",
                                                 path, ec.message()));
    }
  }
  // mkostemp makes a new file under an unpredictable name (O_EXCL: never an existing file, nor
  // a link planted at the name), so nothing can redirect the write to another file.
  std::string tmp = path + ".tmp.XXXXXX";
  const int fd = mkostemp(tmp.data(), O_CLOEXEC);
  if (fd < 0) return fail("cannot create a temporary file beside it", errno);
  size_t done = 0;
  // An injected failure stops at half the text, then fails as a real one does.
  const size_t end = fail_with != 0 ? text.size() / 2 : text.size();
  while (done < end) {
    const ssize_t n = write(fd, text.data() + done, end - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : ENOSPC;
      close(fd);
      unlink(tmp.c_str());
      return fail("writing " + tmp, err);
    }
    done += static_cast<size_t>(n);
  }
  if (fail_with != 0) {
    close(fd);
    unlink(tmp.c_str());
    return fail("writing " + tmp, fail_with);
  }
  // fchmod as well: the umask may have narrowed `mode` at open (scripts need their x bits).
  // fsync before the rename, so a crash leaves the old file or the whole new one, never half.
  if (fchmod(fd, mode) != 0 || fsync(fd) != 0) {
    const int err = errno;
    close(fd);
    unlink(tmp.c_str());
    return fail("flushing " + tmp, err);
  }
  if (close(fd) != 0) {
    const int err = errno;
    unlink(tmp.c_str());
    return fail("closing " + tmp, err);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    unlink(tmp.c_str());
    return fail("renaming " + tmp, err);
  }
  return {};
}

Result<std::string> ReadWholeFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Fail(ErrorCode::kNotFound, "cannot read " + path);
  std::stringstream buf;
  buf << in.rdbuf();
  return buf.str();
}

std::string ConfigFilePath(const char* env_var, const std::string& file_name) {
  if (const char* p = std::getenv(env_var); p && *p) return p;
  if (const char* x = std::getenv("XDG_CONFIG_HOME"); x && *x) {
    return std::string(x) + "/evalharness/" + file_name;
  }
  const char* home = std::getenv("HOME");
  return std::string(home && *home ? home : ".") + "/.config/evalharness/" + file_name;
}

}  // namespace eh
