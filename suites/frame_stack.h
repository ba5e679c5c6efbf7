// The last k frames of an episode, handed out oldest first as one channels-first array.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace eh::suites {

/// A ring of k equally sized frames (each already channels-first, e.g. 3×H×W bytes). Frames are
/// written in place (no per-step allocation) and copied out stacked along channels.
class FrameStack {
 public:
  /// A stack of `k` >= 1 frames of `frame_bytes` bytes each, initially zero.
  FrameStack(int k, size_t frame_bytes);

  /// Number of frames kept.
  int size() const { return k_; }

  /// Bytes per frame.
  size_t frame_bytes() const { return frame_bytes_; }

  /// Bytes of the stacked output (k * frame_bytes).
  size_t stacked_bytes() const { return frames_.size(); }

  /// Storage for the next frame: the oldest frame's slot, which becomes the newest. The caller
  /// writes frame_bytes() bytes there before the next call on this stack.
  uint8_t* NextSlot();

  /// Copies the newest frame into every other slot: an episode starts with k copies of its first
  /// frame, as the pixel-benchmark wrappers do.
  void FillWithNewest();

  /// Appends a frame (copying it), evicting the oldest.
  void Push(const uint8_t* frame);

  /// Starts over with k copies of `frame`.
  void Reset(const uint8_t* frame);

  /// Writes the stacked frames, oldest first, to `out` (stacked_bytes() bytes).
  void CopyTo(uint8_t* out) const;

 private:
  int k_;
  size_t frame_bytes_;
  int newest_ = 0;  ///< slot index of the newest frame
  std::vector<uint8_t> frames_;
};

}  // namespace eh::suites
