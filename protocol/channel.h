// A protocol peer living in a child process: started from a shell command line, connected by a
// private Unix socket pair (never a listening socket), its stdout and stderr kept in a temporary
// file whose tail goes into failure reasons. Every receive and send has a deadline; the child is
// killed (its whole process group) and reaped when the channel is destroyed.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <initializer_list>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "common/process.h"
#include "common/status.h"
#include "protocol/codec.h"

namespace eh::protocol {

/// The environment variable that tells the child which descriptor is its protocol socket.
inline constexpr const char* kFdVariable = "EVALHARNESS_PROTOCOL_FD";

/// The descriptor number the child's end of the socket gets.
inline constexpr int kChildFd = 3;

/// A piece of a payload (bytes that are sent without being copied first).
struct Span {
  const uint8_t* data = nullptr;
  size_t size = 0;
};

class Channel;

/// A peer's first failure, kept: once it has failed, every later call on it answers the same
/// error (its child was killed with it).
class StickyFailure {
 public:
  /// Whether the peer has failed.
  bool failed() const { return failed_; }
  /// The kept error (see Break).
  tl::unexpected<Error> error() const { return tl::unexpected(error_); }
  /// The kept error; the first call kills `channel`'s child and keeps `code` with Channel's
  /// description of `who` failing with `reason` (its exit and the tail of its output).
  tl::unexpected<Error> Break(Channel& channel, ErrorCode code, const std::string& who,
                              const std::string& reason);

 private:
  bool failed_ = false;
  Error error_;
};

/// The fields every hello begins with: its type, the protocol version this side speaks and the
/// role asked of the peer ("agent" or "environment"); each role adds its own fields.
nlohmann::json HelloHeader(const std::string& role);

/// Why a peer's hello reply `reply` is not this harness's protocol ("speaks protocol version …"),
/// or "" when it speaks it.
std::string ProtocolMismatch(const nlohmann::json& reply);

/// Ends a session with a peer: a `close` message unless it has failed (its child is gone
/// already), then the channel's Close, which waits `grace_s` before killing the child.
void EndSession(Channel& channel, const StickyFailure& failure, double grace_s = 2.0);

/// A running child speaking the protocol over its end of a socket pair.
class Channel {
 public:
  /// Starts `/bin/sh -c command` in its own process group with the socket on fd 3
  /// ($EVALHARNESS_PROTOCOL_FD=3), stdin from /dev/null and stdout+stderr to a temporary file,
  /// or appended to `log_path` (a line naming the command first) where one is given: a log
  /// that stays. `extra_env` entries ("K=V") are added to the inherited environment.
  static Result<std::unique_ptr<Channel>> Spawn(const std::string& command,
                                                const std::vector<std::string>& extra_env = {},
                                                const Limits& limits = {},
                                                const std::string& log_path = "");

  Channel(const Channel&) = delete;
  Channel& operator=(const Channel&) = delete;
  /// Kills the child's process group and reaps the child.
  ~Channel();

  /// Sends one frame; fails when the child stops reading for `timeout_s` or has gone away.
  Status Send(const nlohmann::json& header, const uint8_t* payload, size_t payload_size,
              double timeout_s);

  /// Sends one frame whose payload is the concatenation of up to kMaxSpans pieces.
  Status Send(const nlohmann::json& header, std::initializer_list<Span> payload, double timeout_s);

  /// The most payload pieces one Send takes.
  static constexpr size_t kMaxSpans = 4;

  /// Receives one frame within `timeout_s` seconds. The returned message's payload reuses an
  /// internal buffer: it stays valid until the next Receive.
  Result<const Message*> Receive(double timeout_s);

  /// Closes our end of the socket (the child sees end-of-file), waits up to `grace_s` for the
  /// child to exit, then kills it. Returns how it ended ("exited with status 0", ...).
  std::string Close(double grace_s);

  /// SIGKILLs the child's process group and reaps the child (idempotent).
  void Kill();

  /// The last `max_bytes` of what the child wrote to stdout/stderr ("" if nothing).
  std::string OutputTail(size_t max_bytes = 2000) const;

  /// "exited with status N", "killed by signal N", or "still running" (reaps if it ended).
  std::string ExitDescription();

  /// Kills the child and returns the failure reason a run records: "<who>: <reason> [how the
  /// child ended]" and the tail of its output.
  std::string KillAndDescribeFailure(const std::string& who, const std::string& reason);

  /// The child's process id (also its process group id).
  pid_t pid() const { return child_.pid(); }

 private:
  Channel(Child child, UniqueFd sock) : child_(std::move(child)), sock_(std::move(sock)) {}
  Status ReadExactly(uint8_t* p, size_t n, double deadline);
  void WaitBriefly();

  // The captured output's bound: past kMaxCapturedBytes it keeps its last kKeptBytes, checked
  // every kTrimEvery received messages (an fstat each time).
  static constexpr size_t kMaxCapturedBytes = size_t{16} << 20;
  static constexpr size_t kKeptBytes = size_t{1} << 20;
  static constexpr int64_t kTrimEvery = 256;

  Child child_;
  UniqueFd sock_;
  Limits limits_;
  Message message_;
  std::vector<uint8_t> scratch_;
  int64_t received_ = 0;  ///< messages received, for the output trim
};

}  // namespace eh::protocol
