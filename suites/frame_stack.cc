#include "suites/frame_stack.h"

#include <algorithm>
#include <cassert>
#include <cstring>

namespace eh::suites {

FrameStack::FrameStack(int k, size_t frame_bytes)
    : k_(std::max(k, 1)),
      frame_bytes_(frame_bytes),
      frames_(static_cast<size_t>(k_) * frame_bytes, 0) {
  assert(k >= 1);
  // Slot k-1 is "newest", so the first NextSlot() returns slot 0.
  newest_ = k_ - 1;
}

uint8_t* FrameStack::NextSlot() {
  newest_ = (newest_ + 1) % k_;
  return frames_.data() + static_cast<size_t>(newest_) * frame_bytes_;
}

void FrameStack::FillWithNewest() {
  const uint8_t* newest = frames_.data() + static_cast<size_t>(newest_) * frame_bytes_;
  for (int i = 0; i < k_; ++i) {
    if (i == newest_) continue;
    std::memcpy(frames_.data() + static_cast<size_t>(i) * frame_bytes_, newest, frame_bytes_);
  }
}

void FrameStack::Push(const uint8_t* frame) { std::memcpy(NextSlot(), frame, frame_bytes_); }

void FrameStack::Reset(const uint8_t* frame) {
  Push(frame);
  FillWithNewest();
}

void FrameStack::CopyTo(uint8_t* out) const {
  // Oldest is the slot after the newest; two contiguous runs cover the ring in order.
  const size_t split = static_cast<size_t>((newest_ + 1) % k_) * frame_bytes_;
  const size_t tail = frames_.size() - split;
  std::memcpy(out, frames_.data() + split, tail);
  std::memcpy(out + tail, frames_.data(), split);
}

}  // namespace eh::suites
