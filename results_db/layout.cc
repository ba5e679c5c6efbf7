#include "results_db/layout.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <filesystem>

#include "results_db/database.h"

namespace eh::db {
namespace {

namespace fs = std::filesystem;

// The suffixes of the folders a database owns beside itself.
constexpr std::array<const char*, 5> kOwnedSuffixes = {".journal", ".checkpoints", ".losses",
                                                       ".logs", ".shards"};

// The database's path, absolute and normal, as the folders beside it are named from it.
fs::path AbsoluteDbPath(const std::string& db_path) {
  std::error_code ec;
  fs::path db = fs::absolute(db_path, ec);
  if (ec) db = db_path;
  return db.lexically_normal();
}

// The folder `path` lies in among the database's own folders (`<db>.checkpoints`, ...), or an
// empty path when it lies in none of them (or is one of them: deleting a whole root is not
// asked for by anything, and refusing it keeps a mistake small).
fs::path OwnedRootOf(const std::string& db_path, const fs::path& path, bool allow_root) {
  const fs::path db = AbsoluteDbPath(db_path);
  for (const char* suffix : kOwnedSuffixes) {
    fs::path root = db.string() + suffix;
    const fs::path rel = path.lexically_relative(root);
    if (rel.empty() || *rel.begin() == "..") continue;
    if (rel == "." && !allow_root) continue;
    return root;
  }
  return {};
}

// Checks that `folder` is a real folder (lstat: not a link) owned by this user.
Status CheckOwnedFolder(const fs::path& folder) {
  struct stat st {};
  if (lstat(folder.c_str(), &st) != 0) {
    return Fail(ErrorCode::kWrite,
                fmt::format("cannot use folder {}: {}", folder.string(), std::strerror(errno)));
  }
  if (S_ISLNK(st.st_mode)) {
    return Fail(ErrorCode::kWrite,
                fmt::format("{} is a symbolic link; the harness writes beside a database only "
                            "into folders it made (remove the link)",
                            folder.string()));
  }
  if (!S_ISDIR(st.st_mode)) {
    return Fail(ErrorCode::kWrite, fmt::format("{} is not a folder", folder.string()));
  }
  if (st.st_uid != geteuid()) {
    return Fail(ErrorCode::kWrite,
                fmt::format("{} belongs to another user (uid {}); the harness writes beside a "
                            "database only into folders it made",
                            folder.string(), st.st_uid));
  }
  return {};
}

}  // namespace

std::string JournalPath(const std::string& db_path, int64_t run_id) {
  if (InMemoryDatabase(db_path)) return "";
  return fmt::format("{}.journal/run-{}", AbsoluteDbPath(db_path).string(), run_id);
}

std::string RunCheckpointFolder(const std::string& db_path, int64_t run_id) {
  if (InMemoryDatabase(db_path)) return "";
  return fmt::format("{}.checkpoints/run-{}", AbsoluteDbPath(db_path).string(), run_id);
}

std::string CheckpointPath(const std::string& db_path, int64_t run_id, int64_t env_steps) {
  if (InMemoryDatabase(db_path)) return "";
  return fmt::format("{}/step-{}", RunCheckpointFolder(db_path, run_id), env_steps);
}

std::string LossLogPath(const std::string& db_path, int64_t run_id) {
  if (InMemoryDatabase(db_path)) return "";
  return fmt::format("{}.losses/run-{}.jsonl", AbsoluteDbPath(db_path).string(), run_id);
}

std::string AgentLogPath(const std::string& db_path, int64_t run_id) {
  if (InMemoryDatabase(db_path)) return "";
  return fmt::format("{}.logs/run-{}.log", AbsoluteDbPath(db_path).string(), run_id);
}

std::string DefaultShardDir(const std::string& db_path) { return db_path + ".shards"; }

Status MakeOwnedFolder(const std::string& db_path, const std::string& folder) {
  std::error_code ec;
  const fs::path target = fs::absolute(folder, ec).lexically_normal();
  const fs::path root = OwnedRootOf(db_path, target, /*allow_root=*/true);
  if (root.empty()) {
    return Fail(ErrorCode::kInternal,
                fmt::format("{} is not a folder of database {}", target.string(), db_path));
  }
  // From the root down: each folder is made if missing, then checked, so a link planted
  // anywhere on the way stops the write before anything is written through it.
  fs::path at = root;
  const fs::path rel = target.lexically_relative(root);
  for (auto it = rel.begin();; ++it) {
    if (mkdir(at.c_str(), 0755) != 0 && errno != EEXIST) {
      std::string message =
          fmt::format("cannot create folder {}: {}", at.string(), std::strerror(errno));
      if (errno == ENOSPC || errno == EDQUOT) message += " (no space left on its file system)";
      return Fail(ErrorCode::kWrite, message);
    }
    EH_TRY(CheckOwnedFolder(at));
    if (it == rel.end()) break;
    if (*it != ".") at /= *it;
  }
  return {};
}

Status RemoveOwned(const std::string& db_path, const std::string& path) {
  std::error_code ec;
  const fs::path target = fs::absolute(path, ec).lexically_normal();
  const fs::path root = OwnedRootOf(db_path, target, /*allow_root=*/false);
  if (root.empty()) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("refusing to delete {}: it is not inside the folders of database {}",
                            target.string(), db_path));
  }
  // Every folder from the root down to the target's own must be real: a link on the way would
  // make remove_all delete inside the link's target.
  fs::path at = root;
  const fs::path rel = target.parent_path().lexically_relative(root);
  for (auto it = rel.begin();; ++it) {
    struct stat st {};
    if (lstat(at.c_str(), &st) != 0) {
      if (errno == ENOENT) return {};  // nothing there to delete
      return Fail(ErrorCode::kWrite,
                  fmt::format("cannot delete {}: {}", target.string(), std::strerror(errno)));
    }
    if (!S_ISDIR(st.st_mode)) {
      return Fail(ErrorCode::kInvalidArgument,
                  fmt::format("refusing to delete {}: {} is a symbolic link or not a folder",
                              target.string(), at.string()));
    }
    if (it == rel.end()) break;
    if (*it != ".") at /= *it;
  }
  fs::remove_all(target, ec);
  if (ec) {
    return Fail(ErrorCode::kWrite,
                fmt::format("cannot delete {}: {}", target.string(), ec.message()));
  }
  return {};
}

int OpenForAppendNoFollow(const std::string& path) {
  return open(path.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0644);
}

}  // namespace eh::db
