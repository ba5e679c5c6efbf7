#include "agents/common/state_file.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <limits>
#include <sstream>

namespace eh::agents {
namespace {

// Layout: magic, u32 version, identity (agent, run key: u32 length + bytes each), sections
// (u32 tag length, tag, u64 size, bytes), then the trailer: end magic, u64 offset of the trailer,
// u32 CRC-32 of every byte before the trailer. Integers are in the machine's byte order: a
// checkpoint resumes a run on the machine type that wrote it.
constexpr char kMagic[8] = {'E', 'H', 'S', 'T', 'A', 'T', 'E', '\n'};
constexpr char kEndMagic[8] = {'E', 'H', 'S', 'T', 'E', 'N', 'D', '\n'};
constexpr size_t kTrailerBytes = sizeof(kEndMagic) + sizeof(uint64_t) + sizeof(uint32_t);
constexpr size_t kBufferBytes = size_t{1} << 20;

uint32_t Crc(uint32_t crc, const void* data, size_t bytes) {
  // zlib's crc32 takes a uInt length: feed large blocks in pieces.
  const auto* p = static_cast<const Bytef*>(data);
  while (bytes > 0) {
    const size_t n = std::min<size_t>(bytes, std::numeric_limits<uInt>::max() / 2);
    crc = static_cast<uint32_t>(crc32(crc, p, static_cast<uInt>(n)));
    p += n;
    bytes -= n;
  }
  return crc;
}

// The whole file in one allocation (checkpoints hold replay buffers of gigabytes).
Result<std::string> ReadBinary(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    return Fail(ErrorCode::kNotFound,
                fmt::format("checkpoint {} cannot be read: {}", path, std::strerror(errno)));
  }
  std::string out;
  struct stat st {};
  if (::fstat(fd, &st) == 0 && st.st_size > 0) out.reserve(static_cast<size_t>(st.st_size));
  char chunk[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, chunk, sizeof(chunk));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int err = errno;
      ::close(fd);
      return Fail(ErrorCode::kNotFound,
                  fmt::format("checkpoint {} cannot be read: {}", path, std::strerror(err)));
    }
    if (n == 0) break;
    out.append(chunk, static_cast<size_t>(n));
  }
  ::close(fd);
  return out;
}

Error Damaged(const std::string& path, const std::string& why) {
  return Error{ErrorCode::kInvalidArgument, fmt::format("checkpoint {}: {}", path, why)};
}

}  // namespace

Result<StateWriter> StateWriter::Create(const std::string& path,
                                        const CheckpointIdentity& identity) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    return Fail(ErrorCode::kWrite,
                fmt::format("cannot create checkpoint {}: {}", path, std::strerror(errno)));
  }
  StateWriter w(fd, path);
  w.Raw(kMagic, sizeof(kMagic));
  w.Raw(&kStateFileVersion, sizeof(kStateFileVersion));
  for (const std::string* s : {&identity.agent, &identity.run_key}) {
    const auto n = static_cast<uint32_t>(s->size());
    w.Raw(&n, sizeof(n));
    w.Raw(s->data(), s->size());
  }
  return w;
}

StateWriter::StateWriter(int fd, std::string path)
    : fd_(fd), path_(std::move(path)), crc_(Crc(0, nullptr, 0)) {
  buffer_.reserve(kBufferBytes);
}

StateWriter::StateWriter(StateWriter&& o) noexcept
    : fd_(o.fd_),
      path_(std::move(o.path_)),
      crc_(o.crc_),
      bytes_(o.bytes_),
      error_(std::move(o.error_)),
      buffer_(std::move(o.buffer_)) {
  o.fd_ = -1;
}

StateWriter::~StateWriter() {
  if (fd_ >= 0) ::close(fd_);  // unfinished: the file has no trailer and is refused on reading
}

void StateWriter::Flush() {
  size_t done = 0;
  while (error_.empty() && done < buffer_.size()) {
    const ssize_t n = ::write(fd_, buffer_.data() + done, buffer_.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      error_ = fmt::format("cannot write checkpoint {}: {}", path_, std::strerror(errno));
      break;
    }
    done += static_cast<size_t>(n);
  }
  buffer_.clear();
}

void StateWriter::Raw(const void* data, size_t bytes) {
  crc_ = Crc(crc_, data, bytes);
  bytes_ += bytes;
  const auto* p = static_cast<const unsigned char*>(data);
  while (bytes > 0) {
    const size_t n = std::min(bytes, kBufferBytes - buffer_.size());
    buffer_.insert(buffer_.end(), p, p + n);
    p += n;
    bytes -= n;
    if (buffer_.size() == kBufferBytes) Flush();
  }
}

void StateWriter::Put(std::string_view tag, const void* data, size_t bytes) {
  const auto tag_bytes = static_cast<uint32_t>(tag.size());
  const auto size = static_cast<uint64_t>(bytes);
  Raw(&tag_bytes, sizeof(tag_bytes));
  Raw(tag.data(), tag.size());
  Raw(&size, sizeof(size));
  if (bytes > 0) Raw(data, bytes);
}

Result<int64_t> StateWriter::Finish() {
  const uint64_t offset = bytes_;
  const uint32_t crc = crc_;
  Raw(kEndMagic, sizeof(kEndMagic));
  Raw(&offset, sizeof(offset));
  Raw(&crc, sizeof(crc));
  Flush();
  if (error_.empty() && ::fsync(fd_) != 0) {
    error_ = fmt::format("cannot sync checkpoint {}: {}", path_, std::strerror(errno));
  }
  if (::close(fd_) != 0 && error_.empty()) {
    error_ = fmt::format("cannot close checkpoint {}: {}", path_, std::strerror(errno));
  }
  fd_ = -1;
  if (!error_.empty()) return Fail(ErrorCode::kWrite, error_);
  return static_cast<int64_t>(bytes_);
}

Result<StateReader> StateReader::Open(const std::string& path, const CheckpointIdentity& expected) {
  auto content = ReadBinary(path);
  EH_TRY(content);
  const std::string& c = *content;
  if (c.size() < sizeof(kMagic) || c.compare(0, sizeof(kMagic), kMagic, sizeof(kMagic)) != 0) {
    return tl::unexpected(Damaged(path, "not an evalharness checkpoint (no magic)"));
  }
  if (c.size() < sizeof(kMagic) + sizeof(uint32_t) + kTrailerBytes) {
    return tl::unexpected(Damaged(path, "truncated"));
  }
  const size_t trailer = c.size() - kTrailerBytes;
  uint64_t offset = 0;
  uint32_t crc = 0;
  std::memcpy(&offset, c.data() + trailer + sizeof(kEndMagic), sizeof(offset));
  std::memcpy(&crc, c.data() + trailer + sizeof(kEndMagic) + sizeof(offset), sizeof(crc));
  if (c.compare(trailer, sizeof(kEndMagic), kEndMagic, sizeof(kEndMagic)) != 0 ||
      offset != trailer) {
    return tl::unexpected(Damaged(path, "truncated (no complete trailer)"));
  }
  if (Crc(Crc(0, nullptr, 0), c.data(), trailer) != crc) {
    return tl::unexpected(Damaged(path, "checksum mismatch (damaged)"));
  }
  size_t pos = sizeof(kMagic);
  uint32_t version = 0;
  std::memcpy(&version, c.data() + pos, sizeof(version));
  pos += sizeof(version);
  if (version != kStateFileVersion) {
    return tl::unexpected(Damaged(
        path, fmt::format("format version {}, this build reads {}", version, kStateFileVersion)));
  }
  std::string identity[2];
  for (std::string& s : identity) {
    uint32_t n = 0;
    if (pos + sizeof(n) > trailer) return tl::unexpected(Damaged(path, "truncated header"));
    std::memcpy(&n, c.data() + pos, sizeof(n));
    pos += sizeof(n);
    if (n > trailer - pos) return tl::unexpected(Damaged(path, "truncated header"));
    s.assign(c.data() + pos, n);
    pos += n;
  }
  if (identity[0] != expected.agent) {
    return tl::unexpected(
        Damaged(path, fmt::format("written by agent '{}', not '{}'", identity[0], expected.agent)));
  }
  if (identity[1] != expected.run_key) {
    return tl::unexpected(Damaged(path, fmt::format("written for run '{}', not '{}' (other "
                                                    "settings, seed or agent version)",
                                                    identity[1], expected.run_key)));
  }
  return StateReader(path, std::move(*content), pos, trailer);
}

Result<std::string_view> StateReader::Get(std::string_view tag) {
  uint32_t tag_bytes = 0;
  uint64_t size = 0;
  if (pos_ + sizeof(tag_bytes) > end_) {
    return tl::unexpected(Damaged(path_, fmt::format("section '{}' missing", tag)));
  }
  std::memcpy(&tag_bytes, content_.data() + pos_, sizeof(tag_bytes));
  const size_t tag_at = pos_ + sizeof(tag_bytes);
  if (tag_bytes > end_ - tag_at || sizeof(size) > end_ - tag_at - tag_bytes) {
    return tl::unexpected(Damaged(path_, fmt::format("section '{}' truncated", tag)));
  }
  const std::string_view have(content_.data() + tag_at, tag_bytes);
  if (have != tag) {
    return tl::unexpected(
        Damaged(path_, fmt::format("expected section '{}', found '{}'", tag, have)));
  }
  const size_t size_at = tag_at + tag_bytes;
  std::memcpy(&size, content_.data() + size_at, sizeof(size));
  const size_t data_at = size_at + sizeof(size);
  if (size > end_ - data_at) {
    return tl::unexpected(Damaged(path_, fmt::format("section '{}' truncated", tag)));
  }
  pos_ = data_at + static_cast<size_t>(size);
  return std::string_view(content_.data() + data_at, static_cast<size_t>(size));
}

Status StateReader::GetString(std::string_view tag, std::string* s) {
  EH_ASSIGN_OR_RETURN(const std::string_view bytes, Get(tag));
  s->assign(bytes.data(), bytes.size());
  return {};
}

Status StateReader::Finish() const {
  if (pos_ != end_)
    return tl::unexpected(Damaged(path_, "holds sections this build does not read"));
  return {};
}

Status StateReader::SizeMismatch(std::string_view tag, size_t have, size_t want) const {
  return tl::unexpected(
      Damaged(path_, fmt::format("section '{}' holds {} bytes, expected {}", tag, have, want)));
}

void PutRng(StateWriter& out, std::string_view tag, const std::mt19937_64& rng) {
  std::ostringstream text;
  text << rng;
  out.PutString(tag, text.str());
}

Status GetRng(StateReader& in, std::string_view tag, std::mt19937_64* rng) {
  std::string text;
  EH_TRY(in.GetString(tag, &text));
  std::istringstream parse(text);
  std::mt19937_64 restored;
  parse >> restored;
  if (parse.fail()) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("checkpoint: section '{}' is not a random generator's state", tag));
  }
  *rng = restored;
  return {};
}

void PutAgentCounters(StateWriter& out, const AgentCounters& c) {
  out.PutValue("agent.steps", *c.steps);
  out.PutValue("agent.episode_started", static_cast<uint8_t>(*c.episode_started));
  PutRng(out, "agent.rng", *c.rng);
}

Status GetAgentCounters(StateReader& in, const AgentCounters& c) {
  int64_t steps = 0;
  uint8_t started = 0;
  std::mt19937_64 rng;
  EH_TRY(in.GetValue("agent.steps", &steps));
  EH_TRY(in.GetValue("agent.episode_started", &started));
  EH_TRY(GetRng(in, "agent.rng", &rng));
  *c.steps = steps;
  *c.episode_started = started != 0;
  *c.rng = rng;
  return {};
}

}  // namespace eh::agents
