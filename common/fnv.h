// FNV-1a, 64 bits: the one hash behind run keys, agent-file fingerprints and agent colours.
#pragma once

#include <cstdint>
#include <string_view>

namespace eh {

/// FNV-1a's 64-bit offset basis: the hash of nothing, and where an incremental hash starts.
inline constexpr uint64_t kFnv1aOffset = 1469598103934665603ULL;

/// Folds `bytes` into the FNV-1a hash `h` (start with kFnv1aOffset; feed pieces in order).
constexpr uint64_t Fnv1a(std::string_view bytes, uint64_t h = kFnv1aOffset) {
  for (const char c : bytes) {
    h ^= static_cast<unsigned char>(c);
    h *= 1099511628211ULL;
  }
  return h;
}

}  // namespace eh
