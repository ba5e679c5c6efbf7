// A run's checkpoint files: written beside the database under a temporary name, synced, renamed
// and recorded (SaveCheckpoint); split from runner.cc, which plays the run.
#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include "agents/external/external_agent.h"
#include "categories/tasks.h"
#include "harness/run/runner.h"
#include "harness/run/seeds.h"
#include "results_db/episode_journal.h"
#include "suites/external/task_registrations.h"
#include "suites/registry.h"

namespace eh::harness {

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// Bytes of a checkpoint: a file's size, or a folder's files' sizes summed (external agents may
// write either).
int64_t BytesOnDisk(const fs::path& path) {
  std::error_code ec;
  if (fs::is_regular_file(path, ec)) return static_cast<int64_t>(fs::file_size(path, ec));
  int64_t total = 0;
  for (fs::recursive_directory_iterator it(path, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->is_regular_file(ec)) total += static_cast<int64_t>(it->file_size(ec));
  }
  return total;
}

// fsync of a folder, so a rename in it survives a power cut.
void SyncFolder(const fs::path& folder) {
  const int fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return;
  (void)::fsync(fd);
  ::close(fd);
}

// A killed writer's half-written checkpoint (the agent's ".partial") is cut to half its size
// here, as a crash in the middle of the write would leave it.
void CutInHalf(const fs::path& path) {
  std::error_code ec;
  if (fs::is_regular_file(path, ec)) fs::resize_file(path, fs::file_size(path, ec) / 2, ec);
}

}  // namespace

Status SaveCheckpoint(db::Database& db, const std::string& db_path, const db::RunLease& lease,
                      const CheckpointPoint& at, agents::Checkpointing& agent, FaultPlan* faults) {
  const int64_t run_id = lease.run_id;
  const std::string path = db::CheckpointPath(db_path, run_id, at.env_steps);
  if (path.empty()) return {};  // an in-memory database has no folder to put them next to
  const fs::path final_path(path);
  const fs::path partial(path + ".partial");
  if (auto made = db::MakeOwnedFolder(db_path, final_path.parent_path()); !made) {
    return Fail(ErrorCode::kWrite,
                fmt::format("cannot write checkpoint {}: {}", path, made.error().message));
  }
  EH_TRY(db::RemoveOwned(db_path, partial));  // a dead writer's leftover
  // Whatever fails from here on leaves no partial file behind: on a full disk it is what
  // fills it, and the next attempt would hit the same wall.
  const auto failed = [&](const std::string& why) {
    (void)db::RemoveOwned(db_path, partial);
    return Fail(ErrorCode::kWrite, fmt::format("cannot write checkpoint {}: {}", path, why));
  };
  const auto start = Clock::now();
  auto saved = agent.Checkpoint(partial.string());
  if (!saved) {
    if (saved.error().code == ErrorCode::kWrite) return failed(saved.error().message);
    (void)db::RemoveOwned(db_path, partial);
    return tl::unexpected(saved.error());
  }
  if (!*saved) {  // the agent declined this one: allowed, nothing recorded
    EH_TRY(db::RemoveOwned(db_path, partial));
    return {};
  }
  const double write_s = std::chrono::duration<double>(Clock::now() - start).count();
  if (faults && faults->Hit(FaultPoint::kCheckpointWrite)) {
    if (faults->error() != 0) {
      return failed(FaultPlan::Injected(faults->error()));
    }
    CutInHalf(partial);
    FaultPlan::Kill();
  }
  // Checked again just before the file takes its place: a process that stalled while it wrote
  // and was taken over meanwhile must not replace its successor's checkpoint of the same step.
  if (auto held = db.CheckLease(lease); !held) {
    (void)db::RemoveOwned(db_path, partial);
    return tl::unexpected(held.error());
  }
  std::error_code ec;
  if (fs::is_directory(fs::symlink_status(final_path, ec))) {
    EH_TRY(db::RemoveOwned(db_path, path));  // rename needs it gone
  }
  fs::rename(partial, final_path, ec);
  if (ec) return failed("moving it into place: " + ec.message());
  SyncFolder(final_path.parent_path());
  db::CheckpointRecord record;
  record.run_id = run_id;
  record.env_steps = at.env_steps;
  record.path = path;
  record.train_episodes = at.train_episodes;
  record.eval_episodes = at.eval_episodes;
  record.bytes = BytesOnDisk(final_path);
  record.write_s = write_s;
  auto dropped = db.RecordCheckpoint(lease, record);
  EH_TRY(dropped);
  // The older checkpoints' files are named from the layout, not from their rows (a row is
  // informative only); failing to delete one only costs disk.
  for (const int64_t steps : *dropped) {
    (void)db::RemoveOwned(db_path, db::CheckpointPath(db_path, run_id, steps));
  }
  return {};
}

}  // namespace eh::harness
