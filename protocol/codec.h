// The protocol's frame codec: pure functions from bytes to messages and back. No I/O, no global
// state; every entry point returns an error on malformed input instead of crashing, and no
// allocation exceeds the limits, so the decoder can be fuzzed directly.
#pragma once

#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <vector>

#include "common/status.h"

namespace eh::protocol {

/// Protocol version spoken by this build; sent in the hello and checked against the peer's.
inline constexpr int kProtocolVersion = 1;

/// The minor version (1.1 added the runner's `checkpoint` requests; 1.2 the `restore` request,
/// sent only to agents whose hello reply asks for it, and the hello's "run_key"; 1.3 the agent's
/// `log` messages of scalars, which may come before any reply): backward compatible, sent in the
/// harness's hello as "protocol_minor" and never required of the other side.
inline constexpr int kProtocolMinorVersion = 3;

/// The most scalars one `log` message may carry.
inline constexpr size_t kMaxLogScalars = 64;

/// The four bytes every frame starts with ("EHP" + the frame format version 1).
inline constexpr uint8_t kMagic[4] = {'E', 'H', 'P', '1'};

/// Bytes before the JSON header: magic + little-endian u32 header length.
inline constexpr size_t kPrefixSize = 8;

/// Bytes between the header and the payload: little-endian u64 payload length.
inline constexpr size_t kPayloadLengthSize = 8;

/// Upper bounds on what a peer may make us allocate.
struct Limits {
  uint32_t max_header = 1u << 20;     ///< JSON header bytes
  uint64_t max_payload = 256u << 20;  ///< raw payload bytes
};

/// One decoded frame: a JSON object header (with a string "type") and raw payload bytes.
struct Message {
  nlohmann::json header;
  std::vector<uint8_t> payload;

  /// The header's "type" (Decode guarantees it is a string).
  std::string type() const { return header.at("type").get<std::string>(); }
};

/// Checks the 8-byte prefix at `p` and returns the header length it announces.
Result<uint32_t> DecodePrefix(const uint8_t* p, const Limits& limits);

/// Parses `n` header bytes: a JSON object whose "type" is a non-empty string.
Result<nlohmann::json> DecodeHeader(const uint8_t* p, size_t n);

/// Reads the 8-byte payload length at `p`, bounded by the limits.
Result<uint64_t> DecodePayloadLength(const uint8_t* p, const Limits& limits);

/// Decodes one whole frame from the start of `data`; `*consumed` (optional) gets its size.
/// Truncated, oversized or malformed input is an error (kInvalidArgument), never a crash.
Result<Message> Decode(const uint8_t* data, size_t size, const Limits& limits = {},
                       size_t* consumed = nullptr);

/// Everything of a frame but the payload bytes: prefix, header and payload length. Sending
/// this followed by the payload avoids copying large observations.
std::vector<uint8_t> EncodeHead(const nlohmann::json& header, uint64_t payload_size);

/// A whole frame in one buffer.
std::vector<uint8_t> Encode(const nlohmann::json& header, const uint8_t* payload,
                            size_t payload_size);

}  // namespace eh::protocol
