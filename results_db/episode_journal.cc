#include "results_db/episode_journal.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <filesystem>

#include "results_db/database.h"
#include "results_db/layout.h"

namespace eh::db {
namespace {

// One record: magic, phase, run id, index, eval step, env steps, return, length, wall time
// (8 bytes each but the first two, 4 each), then an FNV-1a checksum of those 64 bytes. Fields
// are little-endian whatever the host, so a run taken over on another machine reads it.
constexpr uint32_t kMagic = 0x314a4845;  // "EHJ1"
constexpr size_t kBody = 64;
constexpr size_t kRecord = kBody + 8;
using Bytes = std::array<unsigned char, kRecord>;

void Put(unsigned char* at, uint64_t v, int n) {
  for (int i = 0; i < n; ++i) at[i] = static_cast<unsigned char>(v >> (8 * i));
}
uint64_t Get(const unsigned char* at, int n) {
  uint64_t v = 0;
  for (int i = 0; i < n; ++i) v |= static_cast<uint64_t>(at[i]) << (8 * i);
  return v;
}
uint64_t Bits(double d) {
  uint64_t u;
  std::memcpy(&u, &d, sizeof u);
  return u;
}
double Real(uint64_t u) {
  double d;
  std::memcpy(&d, &u, sizeof d);
  return d;
}
uint64_t Fnv1a(const unsigned char* p, size_t n) {
  uint64_t h = 0xcbf29ce484222325ull;
  for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 0x100000001b3ull;
  return h;
}

Bytes Encode(const EpisodeRecord& e, int64_t run_id) {
  Bytes b{};
  Put(b.data(), kMagic, 4);
  Put(&b[4], e.phase == Phase::kEval ? 1 : 0, 4);
  Put(&b[8], static_cast<uint64_t>(run_id), 8);
  Put(&b[16], static_cast<uint64_t>(e.index), 8);
  Put(&b[24], static_cast<uint64_t>(e.eval_step), 8);
  Put(&b[32], static_cast<uint64_t>(e.env_steps), 8);
  Put(&b[40], Bits(e.episode_return), 8);
  Put(&b[48], static_cast<uint64_t>(e.length), 8);
  Put(&b[56], Bits(e.wall_s), 8);
  Put(&b[kBody], Fnv1a(b.data(), kBody), 8);
  return b;
}

Error NoSpaceAware(const std::string& what, const std::string& path, int err) {
  std::string message =
      fmt::format("cannot {} episode journal {}: {}", what, path, std::strerror(err));
  if (err == ENOSPC || err == EDQUOT) message += " (no space left on the file system holding it)";
  return Error{ErrorCode::kWrite, message};
}

}  // namespace

Result<EpisodeJournal> EpisodeJournal::Open(const std::string& db_path, int64_t run_id) {
  const std::string path = JournalPath(db_path, run_id);
  // Another run's owner may remove the shared folder between our mkdir and open (RemoveJournal
  // takes it with the last journal): then make it again.
  for (int attempt = 0;; ++attempt) {
    if (auto made = MakeOwnedFolder(db_path, std::filesystem::path(path).parent_path()); !made) {
      return tl::unexpected(Error{ErrorCode::kWrite, "episode journal: " + made.error().message});
    }
    // No O_NOFOLLOW-less open: a link planted at the journal's name must not be appended to.
    const int fd = OpenForAppendNoFollow(path);
    if (fd >= 0) return EpisodeJournal(fd, path, run_id);
    if (errno != ENOENT || attempt == 10) return tl::unexpected(NoSpaceAware("open", path, errno));
  }
}

EpisodeJournal::EpisodeJournal(EpisodeJournal&& other) noexcept
    : fd_(other.fd_), path_(std::move(other.path_)), run_id_(other.run_id_) {
  other.fd_ = -1;
}

EpisodeJournal& EpisodeJournal::operator=(EpisodeJournal&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) close(fd_);
    fd_ = other.fd_;
    path_ = std::move(other.path_);
    run_id_ = other.run_id_;
    other.fd_ = -1;
  }
  return *this;
}

EpisodeJournal::~EpisodeJournal() {
  if (fd_ >= 0) close(fd_);
}

Status EpisodeJournal::Append(const EpisodeRecord& e) {
  const Bytes b = Encode(e, run_id_);
  for (;;) {
    const ssize_t n = write(fd_, b.data(), b.size());
    if (n == static_cast<ssize_t>(b.size())) return {};
    if (n < 0 && errno == EINTR) continue;
    // A short write leaves a partial record, which a reader drops as the episode in flight;
    // with O_APPEND nothing else can be written after it by this process.
    return tl::unexpected(NoSpaceAware("append to", path_, n < 0 ? errno : ENOSPC));
  }
}

Result<std::vector<EpisodeRecord>> ReadJournal(const std::string& path, int64_t run_id) {
  std::vector<EpisodeRecord> out;
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
  if (fd < 0) {
    if (errno == ENOENT) return out;
    return Fail(ErrorCode::kDatabase,
                fmt::format("cannot read episode journal {}: {}", path, std::strerror(errno)));
  }
  std::string bytes;
  char buf[1 << 16];
  for (;;) {
    const ssize_t n = read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int err = errno;
      close(fd);
      return Fail(ErrorCode::kDatabase,
                  fmt::format("cannot read episode journal {}: {}", path, std::strerror(err)));
    }
    if (n == 0) break;
    bytes.append(buf, static_cast<size_t>(n));
  }
  close(fd);
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
  const size_t whole = bytes.size() / kRecord * kRecord;  // the rest is the cut last write
  out.reserve(whole / kRecord);
  for (size_t at = 0; at < whole; at += kRecord) {
    const unsigned char* r = p + at;
    const bool intact =
        Get(r, 4) == kMagic && Get(r + kBody, 8) == Fnv1a(r, kBody) && Get(r + 4, 4) <= 1;
    if (!intact || static_cast<int64_t>(Get(r + 8, 8)) != run_id) {
      return Fail(ErrorCode::kDatabase,
                  fmt::format("episode journal {} is damaged at byte {} ({}); move it away to run "
                              "without the episodes it holds",
                              path, at, intact ? "a record of another run" : "bad checksum"));
    }
    EpisodeRecord e;
    e.run_id = run_id;
    e.phase = Get(r + 4, 4) == 1 ? Phase::kEval : Phase::kTrain;
    e.index = static_cast<int64_t>(Get(r + 16, 8));
    e.eval_step = static_cast<int64_t>(Get(r + 24, 8));
    e.env_steps = static_cast<int64_t>(Get(r + 32, 8));
    e.episode_return = Real(Get(r + 40, 8));
    e.length = static_cast<int64_t>(Get(r + 48, 8));
    e.wall_s = Real(Get(r + 56, 8));
    out.push_back(std::move(e));
  }
  return out;
}

Result<int64_t> FoldJournal(Database& db, const std::string& db_path, const RunLease& lease) {
  const std::string path = JournalPath(db_path, lease.run_id);
  if (path.empty()) return 0;
  auto records = ReadJournal(path, lease.run_id);
  EH_TRY(records);
  if (!records->empty()) {
    EH_TRY(db.AppendEpisodes(lease, *records));
  }
  return static_cast<int64_t>(records->size());
}

Status RemoveJournal(const std::string& db_path, int64_t run_id) {
  const std::string path = JournalPath(db_path, run_id);
  if (path.empty()) return {};
  if (unlink(path.c_str()) != 0 && errno != ENOENT) {
    return Fail(ErrorCode::kWrite,
                fmt::format("cannot remove episode journal {}: {}", path, std::strerror(errno)));
  }
  // The folder goes with its last journal; another run's journal keeps it (rmdir fails).
  (void)rmdir(std::filesystem::path(path).parent_path().c_str());
  return {};
}

}  // namespace eh::db
