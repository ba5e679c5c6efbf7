// Checkpoint files of the built-in learners: a header naming the agent and the run, tagged
// sections, and a trailer with the sections' size and CRC-32, so a truncated, damaged or foreign
// file is refused before anything is loaded from it. No torch dependency.
#pragma once

#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "common/status.h"

namespace eh::agents {

/// Whose state a checkpoint file holds: a file of another agent or another run is refused.
struct CheckpointIdentity {
  std::string agent;    ///< the agent's registry name, e.g. "baseline"
  std::string run_key;  ///< AgentContext::run_key: the run's settings hash and seed
};

/// The format version StateWriter writes; StateReader refuses any other.
inline constexpr uint32_t kStateFileVersion = 1;

/// Writes a checkpoint file: the header at Create, tagged sections, the trailer at Finish. The
/// file is complete only once Finish returned (fsync'ed); an interrupted write leaves a file
/// that StateReader refuses (no trailer).
class StateWriter {
 public:
  /// Creates (or truncates) `path` and writes the header; kWrite if it cannot.
  static Result<StateWriter> Create(const std::string& path, const CheckpointIdentity& identity);

  StateWriter(StateWriter&& other) noexcept;
  StateWriter& operator=(StateWriter&&) = delete;
  StateWriter(const StateWriter&) = delete;
  StateWriter& operator=(const StateWriter&) = delete;
  ~StateWriter();

  /// One section: `tag` (checked when read back) and `bytes` bytes at `data`.
  void Put(std::string_view tag, const void* data, size_t bytes);

  /// A trivially copyable value as a section.
  template <class T>
  void PutValue(std::string_view tag, const T& value) {
    static_assert(std::is_trivially_copyable_v<T>, "PutValue stores raw bytes");
    Put(tag, &value, sizeof(T));
  }

  /// A vector of trivially copyable values as a section.
  template <class T>
  void PutVector(std::string_view tag, const std::vector<T>& values) {
    static_assert(std::is_trivially_copyable_v<T>, "PutVector stores raw bytes");
    Put(tag, values.data(), values.size() * sizeof(T));
  }

  /// A string as a section.
  void PutString(std::string_view tag, const std::string& s) { Put(tag, s.data(), s.size()); }

  /// Writes the trailer, fsyncs and closes the file; returns its size in bytes. A failure of
  /// any earlier Put (full disk) is reported here, as kWrite.
  Result<int64_t> Finish();

 private:
  StateWriter(int fd, std::string path);
  void Raw(const void* data, size_t bytes);
  void Flush();

  int fd_ = -1;
  std::string path_;
  uint32_t crc_ = 0;
  uint64_t bytes_ = 0;
  std::string error_;  ///< the first write failure
  std::vector<unsigned char> buffer_;
};

/// Reads a checkpoint file StateWriter wrote, in the order it was written.
class StateReader {
 public:
  /// Reads `path` whole and checks its magic, version, trailer, CRC and identity before any
  /// section is handed out: kNotFound if it is missing, kInvalidArgument (with the reason) if it
  /// is truncated, damaged, of another format version, or of another agent or run.
  static Result<StateReader> Open(const std::string& path, const CheckpointIdentity& expected);

  /// The next section's bytes, which must carry `tag` (valid while the reader lives).
  Result<std::string_view> Get(std::string_view tag);

  /// The next section as a trivially copyable value of exactly its size.
  template <class T>
  Status GetValue(std::string_view tag, T* value) {
    static_assert(std::is_trivially_copyable_v<T>, "GetValue reads raw bytes");
    EH_ASSIGN_OR_RETURN(const std::string_view bytes, Get(tag));
    if (bytes.size() != sizeof(T)) return SizeMismatch(tag, bytes.size(), sizeof(T));
    std::memcpy(value, bytes.data(), sizeof(T));
    return {};
  }

  /// The next section as `count` values of T (count < 0: as many as it holds).
  template <class T>
  Status GetVector(std::string_view tag, std::vector<T>* values, int64_t count = -1) {
    static_assert(std::is_trivially_copyable_v<T>, "GetVector reads raw bytes");
    EH_ASSIGN_OR_RETURN(const std::string_view bytes, Get(tag));
    if (bytes.size() % sizeof(T) != 0 ||
        (count >= 0 && bytes.size() != static_cast<size_t>(count) * sizeof(T))) {
      return SizeMismatch(tag, bytes.size(),
                          count < 0 ? 0 : static_cast<size_t>(count) * sizeof(T));
    }
    values->resize(bytes.size() / sizeof(T));
    if (!bytes.empty()) std::memcpy(values->data(), bytes.data(), bytes.size());
    return {};
  }

  /// The next section as a string.
  Status GetString(std::string_view tag, std::string* s);

  /// kInvalidArgument unless every section has been read (a file with more state than this
  /// build knows is not this build's).
  Status Finish() const;

 private:
  StateReader(std::string path, std::string content, size_t pos, size_t end)
      : path_(std::move(path)), content_(std::move(content)), pos_(pos), end_(end) {}
  Status SizeMismatch(std::string_view tag, size_t have, size_t want) const;

  std::string path_;
  std::string content_;
  size_t pos_;  ///< the next section's offset
  size_t end_;  ///< where the sections end (the trailer's offset)
};

/// What every built-in learner agent checkpoints beside its replay and learner: its step count
/// (warm-up, schedules), whether a training episode is open, and its own generator.
struct AgentCounters {
  int64_t* steps;
  bool* episode_started;
  std::mt19937_64* rng;
};

/// Writes `c`'s values as three sections.
void PutAgentCounters(StateWriter& out, const AgentCounters& c);

/// Reads PutAgentCounters' sections into `c`.
Status GetAgentCounters(StateReader& in, const AgentCounters& c);

/// Writes `rng`'s state as a section (the standard's text form, which restores it exactly).
void PutRng(StateWriter& out, std::string_view tag, const std::mt19937_64& rng);

/// Reads a PutRng section into `rng`.
Status GetRng(StateReader& in, std::string_view tag, std::mt19937_64* rng);

}  // namespace eh::agents
