// The episode journal: what a run has played since its last database transaction.
//
// A SQLite transaction costs tens of microseconds (file locks, WAL frames), several times a
// short episode (a random breakout episode is ~10 µs), so one transaction per episode made the
// harness the bottleneck. Instead the runner appends each finished episode to the run's journal
// with a single write(2) and stores the journal's new records in one transaction every fraction
// of a second. A write(2) that returned survives the process being killed, as a committed WAL
// transaction with synchronous=NORMAL does, so a crash still loses at most the episode in
// flight: whoever takes the run over next folds the journal into the database first.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/status.h"
#include "results_db/layout.h"
#include "results_db/records.h"

namespace eh::db {

class Database;

/// An open journal, appended to by the run's owner. Move-only; closes its file.
class EpisodeJournal {
 public:
  /// Opens run `run_id`'s journal beside database `db_path` (JournalPath) for appending,
  /// creating its folder and the file (0644), never through a symbolic link. A failure to
  /// create either (read-only folder, full disk, a planted link) is kWrite.
  static Result<EpisodeJournal> Open(const std::string& db_path, int64_t run_id);

  EpisodeJournal(EpisodeJournal&& other) noexcept;
  EpisodeJournal& operator=(EpisodeJournal&& other) noexcept;
  EpisodeJournal(const EpisodeJournal&) = delete;
  EpisodeJournal& operator=(const EpisodeJournal&) = delete;
  ~EpisodeJournal();

  /// Appends one fixed-size record with one write(2); kWrite on failure (e.g. no space left).
  Status Append(const EpisodeRecord& e);

  /// The file's path.
  const std::string& path() const { return path_; }

 private:
  EpisodeJournal(int fd, std::string path, int64_t run_id)
      : fd_(fd), path_(std::move(path)), run_id_(run_id) {}
  int fd_ = -1;
  std::string path_;
  int64_t run_id_ = 0;
};

/// Every complete record of run `run_id` in the journal at `path`, in file order; none if the
/// file does not exist. A short record at the end (a write cut by a power loss) is dropped: it is
/// the episode in flight. A record whose checksum, magic or run id is wrong is kDatabase with the
/// byte offset: the file is damaged, and nothing of it is trusted.
Result<std::vector<EpisodeRecord>> ReadJournal(const std::string& path, int64_t run_id);

/// Stores every record of the lease's run's journal in `db` in one transaction, under the lease
/// (episodes already stored are left as they are, so folding twice is harmless), and returns
/// how many it read.
Result<int64_t> FoldJournal(Database& db, const std::string& db_path, const RunLease& lease);

/// Deletes run `run_id`'s journal (its episodes are stored, or were discarded); a missing file
/// is not an error, a file that cannot be removed is kWrite.
Status RemoveJournal(const std::string& db_path, int64_t run_id);

}  // namespace eh::db
