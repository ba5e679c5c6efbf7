#include "protocol/codec.h"

#include <fmt/format.h>

#include <cstring>

namespace eh::protocol {
namespace {

uint64_t ReadLe(const uint8_t* p, int bytes) {
  uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}

// Writes the low `bytes` bytes of `v`, least significant first, at `out`.
void WriteLe(uint64_t v, int bytes, uint8_t* out) {
  for (int i = 0; i < bytes; ++i) out[i] = static_cast<uint8_t>(v >> (8 * i));
}

// Shows the first bytes of unexpected input, so "the agent printed to the protocol stream"
// is recognisable in a failure reason.
std::string Printable(const uint8_t* p, size_t n) {
  std::string s;
  for (size_t i = 0; i < n; ++i) {
    const char c = static_cast<char>(p[i]);
    s += (c >= 32 && c < 127) ? std::string(1, c) : fmt::format("\\x{:02x}", p[i]);
  }
  return s;
}

}  // namespace

Result<uint32_t> DecodePrefix(const uint8_t* p, const Limits& limits) {
  if (std::memcmp(p, kMagic, sizeof(kMagic)) != 0) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("not a protocol frame (starts with \"{}\", expected \"EHP1\")",
                            Printable(p, kPrefixSize)));
  }
  const auto n = static_cast<uint32_t>(ReadLe(p + 4, 4));
  if (n == 0) return Fail(ErrorCode::kInvalidArgument, "frame with an empty header");
  if (n > limits.max_header) {
    return Fail(
        ErrorCode::kInvalidArgument,
        fmt::format("frame header of {} bytes exceeds the limit of {}", n, limits.max_header));
  }
  return n;
}

Result<nlohmann::json> DecodeHeader(const uint8_t* p, size_t n) {
  auto j = nlohmann::json::parse(p, p + n, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) {
    return Fail(ErrorCode::kInvalidArgument, fmt::format("frame header is not JSON: \"{}\"",
                                                         Printable(p, std::min<size_t>(n, 40))));
  }
  if (!j.is_object()) return Fail(ErrorCode::kInvalidArgument, "frame header is not a JSON object");
  if (!j.contains("type") || !j["type"].is_string() || j["type"].get<std::string>().empty()) {
    return Fail(ErrorCode::kInvalidArgument, "frame header has no \"type\" string");
  }
  return j;
}

Result<uint64_t> DecodePayloadLength(const uint8_t* p, const Limits& limits) {
  const uint64_t n = ReadLe(p, 8);
  if (n > limits.max_payload) {
    return Fail(
        ErrorCode::kInvalidArgument,
        fmt::format("frame payload of {} bytes exceeds the limit of {}", n, limits.max_payload));
  }
  return n;
}

Result<Message> Decode(const uint8_t* data, size_t size, const Limits& limits, size_t* consumed) {
  auto truncated = [&](const char* what) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("truncated frame: {} bytes end inside the {}", size, what));
  };
  if (size < kPrefixSize) return truncated("prefix");
  auto header_len = DecodePrefix(data, limits);
  EH_TRY(header_len);
  size_t at = kPrefixSize;
  if (size - at < *header_len) return truncated("header");
  auto header = DecodeHeader(data + at, *header_len);
  EH_TRY(header);
  at += *header_len;
  if (size - at < kPayloadLengthSize) return truncated("payload length");
  auto payload_len = DecodePayloadLength(data + at, limits);
  EH_TRY(payload_len);
  at += kPayloadLengthSize;
  if (size - at < *payload_len) return truncated("payload");
  Message m;
  m.header = std::move(*header);
  m.payload.assign(data + at, data + at + *payload_len);
  at += static_cast<size_t>(*payload_len);
  if (consumed) *consumed = at;
  return m;
}

std::vector<uint8_t> EncodeHead(const nlohmann::json& header, uint64_t payload_size) {
  const std::string h = header.dump();
  // Sized once and filled in place (GCC 12 misreads insert-after-reserve as an overflow).
  std::vector<uint8_t> out(kPrefixSize + h.size() + kPayloadLengthSize);
  uint8_t* at = out.data();
  std::memcpy(at, kMagic, sizeof(kMagic));
  WriteLe(h.size(), 4, at + sizeof(kMagic));
  std::memcpy(at + kPrefixSize, h.data(), h.size());
  WriteLe(payload_size, 8, at + kPrefixSize + h.size());
  return out;
}

std::vector<uint8_t> Encode(const nlohmann::json& header, const uint8_t* payload,
                            size_t payload_size) {
  std::vector<uint8_t> out = EncodeHead(header, payload_size);
  if (payload_size) out.insert(out.end(), payload, payload + payload_size);
  return out;
}

}  // namespace eh::protocol
