// The frame stack: filled with the first frame on reset, oldest first afterwards.
#include "suites/frame_stack.h"

#include <gtest/gtest.h>

#include <vector>

namespace eh::suites {
namespace {

std::vector<uint8_t> Frame(uint8_t value, size_t bytes) {
  return std::vector<uint8_t>(bytes, value);
}

std::vector<uint8_t> Stacked(const FrameStack& stack) {
  std::vector<uint8_t> out(stack.stacked_bytes());
  stack.CopyTo(out.data());
  return out;
}

TEST(FrameStack, ResetFillsWithTheFirstFrame) {
  FrameStack stack(3, 4);
  stack.Reset(Frame(7, 4).data());
  EXPECT_EQ(Stacked(stack), std::vector<uint8_t>(12, 7));
}

TEST(FrameStack, PushKeepsTheLastKOldestFirst) {
  FrameStack stack(3, 2);
  stack.Reset(Frame(1, 2).data());
  stack.Push(Frame(2, 2).data());
  EXPECT_EQ(Stacked(stack), (std::vector<uint8_t>{1, 1, 1, 1, 2, 2}));
  stack.Push(Frame(3, 2).data());
  stack.Push(Frame(4, 2).data());
  EXPECT_EQ(Stacked(stack), (std::vector<uint8_t>{2, 2, 3, 3, 4, 4}));
  stack.Push(Frame(5, 2).data());
  EXPECT_EQ(Stacked(stack), (std::vector<uint8_t>{3, 3, 4, 4, 5, 5}));
  // A new episode forgets the old frames.
  stack.Reset(Frame(9, 2).data());
  EXPECT_EQ(Stacked(stack), std::vector<uint8_t>(6, 9));
}

TEST(FrameStack, NextSlotWritesInPlace) {
  FrameStack stack(2, 3);
  uint8_t* slot = stack.NextSlot();
  slot[0] = 1, slot[1] = 2, slot[2] = 3;
  stack.FillWithNewest();
  EXPECT_EQ(Stacked(stack), (std::vector<uint8_t>{1, 2, 3, 1, 2, 3}));
  slot = stack.NextSlot();
  slot[0] = 4, slot[1] = 5, slot[2] = 6;
  EXPECT_EQ(Stacked(stack), (std::vector<uint8_t>{1, 2, 3, 4, 5, 6}));
}

TEST(FrameStack, SingleFrame) {
  FrameStack stack(1, 2);
  stack.Reset(Frame(1, 2).data());
  stack.Push(Frame(2, 2).data());
  EXPECT_EQ(Stacked(stack), (std::vector<uint8_t>{2, 2}));
  EXPECT_EQ(stack.size(), 1);
}

}  // namespace
}  // namespace eh::suites
