#include "protocol/channel.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>

namespace eh::protocol {
namespace {

double Now() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

// Milliseconds left until `deadline`, for poll(); at least 0.
int MillisLeft(double deadline) {
  const double left = deadline - Now();
  if (left <= 0) return 0;
  return static_cast<int>(std::min(left * 1000.0 + 1.0, 2.0e9));
}

// A malformed frame from the child is the child's failure.
Error Garbage(const Error& e) {
  return Error{ErrorCode::kAgent, "garbage from the child: " + e.message};
}

std::string Errno(const char* what) { return fmt::format("{}: {}", what, std::strerror(errno)); }

}  // namespace

Result<std::unique_ptr<Channel>> Channel::Spawn(const std::string& command,
                                                const std::vector<std::string>& extra_env,
                                                const Limits& limits, const std::string& log_path) {
  if (command.empty()) return Fail(ErrorCode::kInvalidArgument, "empty command");
  if (!log_path.empty()) {
    // Each start is headed, so a log that several attempts appended to says where each began.
    // O_NOFOLLOW, as the child's own opening: a link planted at the name is not written through.
    UniqueFd log(
        open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC | O_NOFOLLOW, 0644));
    const time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
    struct tm utc {};
    gmtime_r(&now, &utc);
    char when[32];
    std::strftime(when, sizeof(when), "%Y-%m-%dT%H:%M:%SZ", &utc);
    const std::string head = fmt::format("== evalharness {}: started {} ==\n", when, command);
    if (log.get() < 0 ||
        write(log.get(), head.data(), head.size()) != static_cast<ssize_t>(head.size())) {
      return Fail(ErrorCode::kWrite,
                  fmt::format("cannot write {}: {}", log_path, std::strerror(errno)));
    }
  }
  ChildSpec spec;
  spec.argv = {"/bin/sh", "-c", command};
  spec.env_remove = {kFdVariable};
  spec.env_add = {std::string(kFdVariable) + "=" + std::to_string(kChildFd)};
  spec.env_add.insert(spec.env_add.end(), extra_env.begin(), extra_env.end());
  // Its own process group, so a shell wrapper and everything it started die together; default
  // signal handling, since the harness may ignore signals the child should not.
  spec.own_process_group = true;
  spec.signals = ChildSignals::kAllDefault;
  spec.stdin_from = ChildInput::kNull;
  spec.stdout_to = ChildOutput::kCapture;
  spec.stderr_to = ChildOutput::kToStdout;
  spec.capture_path = log_path;
  spec.socket_fd = kChildFd;
  // Larger socket buffers let a whole pixel observation go out in one write.
  spec.socket_buffer_bytes = 1 << 20;
  auto child = eh::Spawn(spec);
  if (!child) {
    if (child.error().code == ErrorCode::kInternal) return tl::unexpected(child.error());
    return Fail(ErrorCode::kAgent,
                fmt::format("cannot start '{}': {}", command, child.error().message));
  }
  UniqueFd sock = child->TakeSocket();
  const int flags = fcntl(sock.get(), F_GETFL);
  fcntl(sock.get(), F_SETFL, flags | O_NONBLOCK);
  std::unique_ptr<Channel> c(new Channel(std::move(*child), std::move(sock)));
  c->limits_ = limits;
  return c;
}

Channel::~Channel() { Kill(); }

void Channel::Kill() {
  child_.Kill(SIGKILL);  // after reaping: whatever the shell left behind in the group
  child_.Reap();
  sock_.reset();
}

void Channel::WaitBriefly() {
  // Give a crashing child a moment to be reaped, so the reason names its exit status.
  child_.WaitFor(std::chrono::steady_clock::now() + std::chrono::milliseconds(200));
}

std::string Channel::Close(double grace_s) {
  sock_.reset();
  child_.WaitFor(std::chrono::steady_clock::now() +
                 std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                     std::chrono::duration<double>(std::max(grace_s, 0.0))));
  Kill();
  return ExitDescription();
}

std::string Channel::ExitDescription() {
  const auto status = child_.Poll();
  if (!status) return "still running";
  if (status->exited()) {
    const int code = status->code;
    // /bin/sh reports a command killed by signal N as status 128+N.
    if (code > 128 && code < 128 + NSIG) {
      return fmt::format("exited with status {}: its command was killed by signal {} ({})", code,
                         code - 128, strsignal(code - 128));
    }
    return fmt::format("exited with status {}", code);
  }
  return fmt::format("killed by signal {} ({})", status->signal, strsignal(status->signal));
}

std::string Channel::KillAndDescribeFailure(const std::string& who, const std::string& reason) {
  // How the child stood when it failed: exited by itself, or still running (we kill it).
  std::string how = ExitDescription();
  Kill();
  if (how == "still running") how = "still running: killed and reaped by the harness";
  std::string msg = fmt::format("{}: {} [{}]", who, reason, how);
  const std::string tail = OutputTail();
  msg += tail.empty() ? "; it wrote nothing to stdout/stderr" : "; last output:\n" + tail;
  return msg;
}

tl::unexpected<Error> StickyFailure::Break(Channel& channel, ErrorCode code, const std::string& who,
                                           const std::string& reason) {
  if (!failed_) {
    failed_ = true;
    error_ = Error{code, channel.KillAndDescribeFailure(who, reason)};
  }
  return tl::unexpected(error_);
}

nlohmann::json HelloHeader(const std::string& role) {
  return {{"type", "hello"},
          {"protocol", kProtocolVersion},
          {"protocol_minor", kProtocolMinorVersion},
          {"role", role}};
}

std::string ProtocolMismatch(const nlohmann::json& reply) {
  const auto v = reply.find("protocol");
  if (v != reply.end() && v->is_number_integer() && v->get<int>() == kProtocolVersion) return "";
  return fmt::format("speaks protocol version {}, this harness speaks {}",
                     v == reply.end() ? "(none)" : v->dump(), kProtocolVersion);
}

void EndSession(Channel& channel, const StickyFailure& failure, double grace_s) {
  // A close that cannot be sent in a second means the child is stuck; Close then kills it.
  if (!failure.failed()) (void)channel.Send({{"type", "close"}}, nullptr, 0, 1.0);
  channel.Close(grace_s);
}

std::string Channel::OutputTail(size_t max_bytes) const {
  std::string s = child_.Stdout(max_bytes);
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

Status Channel::Send(const nlohmann::json& header, const uint8_t* payload, size_t payload_size,
                     double timeout_s) {
  return Send(header, {Span{payload, payload_size}}, timeout_s);
}

Status Channel::Send(const nlohmann::json& header, std::initializer_list<Span> payload,
                     double timeout_s) {
  if (sock_.get() < 0) return Fail(ErrorCode::kAgent, "the connection is closed");
  if (payload.size() > kMaxSpans) return Fail(ErrorCode::kInternal, "too many payload pieces");
  size_t payload_size = 0;
  for (const auto& p : payload) payload_size += p.size;
  scratch_ = EncodeHead(header, payload_size);
  // The frame as pieces: head, then the payload's pieces, sent without copying them.
  Span pieces[kMaxSpans + 1];
  size_t n_pieces = 0;
  pieces[n_pieces++] = {scratch_.data(), scratch_.size()};
  for (const auto& p : payload) {
    if (p.size) pieces[n_pieces++] = p;
  }
  const double deadline = Now() + timeout_s;
  size_t first = 0;   // first piece not fully sent
  size_t offset = 0;  // bytes of it already sent
  while (first < n_pieces) {
    iovec iov[kMaxSpans + 1];
    size_t n_iov = 0;
    for (size_t i = first; i < n_pieces; ++i) {
      const size_t skip = i == first ? offset : 0;
      iov[n_iov++] = {const_cast<uint8_t*>(pieces[i].data) + skip, pieces[i].size - skip};
    }
    msghdr msg{};
    msg.msg_iov = iov;
    msg.msg_iovlen = n_iov;
    // MSG_NOSIGNAL: a dead child is an error value here, not a SIGPIPE for the whole process.
    const ssize_t n = sendmsg(sock_.get(), &msg, MSG_NOSIGNAL);
    if (n > 0) {
      auto left = static_cast<size_t>(n);
      while (left > 0 && first < n_pieces) {
        const size_t rest = pieces[first].size - offset;
        if (left >= rest) {
          left -= rest;
          ++first;
          offset = 0;
        } else {
          offset += left;
          left = 0;
        }
      }
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      pollfd p{sock_.get(), POLLOUT, 0};
      const int ms = MillisLeft(deadline);
      if (ms == 0) {
        // find, not json::value: the latter trips GCC 12's -Wnull-dereference.
        const auto type = header.find("type");
        return Fail(ErrorCode::kAgent,
                    fmt::format("timed out after {:g} s sending '{}' (the child stopped reading)",
                                timeout_s,
                                type != header.end() && type->is_string() ? type->get<std::string>()
                                                                          : std::string("?")));
      }
      const int r = poll(&p, 1, ms);
      if (r < 0 && errno != EINTR) return Fail(ErrorCode::kInternal, Errno("poll"));
      continue;
    }
    const int err = errno;
    WaitBriefly();
    return Fail(ErrorCode::kAgent, fmt::format("the child closed the connection ({}): {}",
                                               ExitDescription(), std::strerror(err)));
  }
  return {};
}

Status Channel::ReadExactly(uint8_t* p, size_t n, double deadline) {
  size_t got = 0;
  while (got < n) {
    const ssize_t r = recv(sock_.get(), p + got, n - got, 0);
    if (r > 0) {
      got += static_cast<size_t>(r);
      continue;
    }
    // End-of-file, or a reset because the child exited with our bytes unread: it is gone.
    if (r == 0 || (r < 0 && errno == ECONNRESET)) {
      WaitBriefly();
      return Fail(ErrorCode::kAgent,
                  fmt::format("the child closed the connection{} ({})",
                              got ? " in the middle of a frame" : "", ExitDescription()));
    }
    if (errno == EINTR) continue;
    if (errno != EAGAIN && errno != EWOULDBLOCK) {
      return Fail(ErrorCode::kAgent, fmt::format("connection error ({}): {}", ExitDescription(),
                                                 std::strerror(errno)));
    }
    const int ms = MillisLeft(deadline);
    if (ms == 0) return Fail(ErrorCode::kAgent, "timeout");
    pollfd pfd{sock_.get(), POLLIN, 0};
    const int pr = poll(&pfd, 1, ms);
    if (pr < 0 && errno != EINTR) return Fail(ErrorCode::kInternal, Errno("poll"));
  }
  return {};
}

Result<const Message*> Channel::Receive(double timeout_s) {
  if (sock_.get() < 0) return Fail(ErrorCode::kAgent, "the connection is closed");
  const double deadline = Now() + timeout_s;
  auto timed_out = [&](const Error& e) -> Error {
    if (e.message != "timeout") return e;
    return Error{ErrorCode::kAgent,
                 fmt::format("no reply within {:g} s (the child hangs or is too slow; {})",
                             timeout_s, ExitDescription())};
  };
  uint8_t prefix[kPrefixSize];
  if (auto st = ReadExactly(prefix, sizeof(prefix), deadline); !st) {
    return tl::unexpected(timed_out(st.error()));
  }
  auto header_len = DecodePrefix(prefix, limits_);
  if (!header_len) return tl::unexpected(Garbage(header_len.error()));
  scratch_.resize(*header_len + kPayloadLengthSize);
  if (auto st = ReadExactly(scratch_.data(), scratch_.size(), deadline); !st) {
    return tl::unexpected(timed_out(st.error()));
  }
  auto header = DecodeHeader(scratch_.data(), *header_len);
  if (!header) return tl::unexpected(Garbage(header.error()));
  auto payload_len = DecodePayloadLength(scratch_.data() + *header_len, limits_);
  if (!payload_len) return tl::unexpected(Garbage(payload_len.error()));
  message_.header = std::move(*header);
  // Every few hundred messages, the child's captured output is cut back to its tail: a chatty
  // agent over a long run once left 200 MiB in an unlinked file nothing else frees.
  if (++received_ % kTrimEvery == 0) child_.TrimCapturedOutput(kMaxCapturedBytes, kKeptBytes);
  // The buffer grows as the bytes arrive (doubling from 1 MiB), so a header that claims a huge
  // payload and sends nothing reserves nothing; a steady stream reuses the capacity it has.
  constexpr size_t kFirstChunk = size_t{1} << 20;
  const auto want = static_cast<size_t>(*payload_len);
  message_.payload.clear();
  while (message_.payload.size() < want) {
    const size_t have = message_.payload.size();
    const size_t next =
        std::min(want, std::max({have * 2, kFirstChunk, message_.payload.capacity()}));
    message_.payload.resize(next);
    if (auto st = ReadExactly(message_.payload.data() + have, next - have, deadline); !st) {
      return tl::unexpected(timed_out(st.error()));
    }
  }
  return &message_;
}

}  // namespace eh::protocol
