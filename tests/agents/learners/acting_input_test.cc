// LayoutInput and ActingInput: the observation layout, the observation check and the acting tensor
// shared by the libtorch agents.
#include "agents/learners/common/acting_input.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

namespace eh::agents {
namespace {

suites::ObservationSpec PixelSpec(int side) {
  suites::ObservationSpec o;
  o.channels = 3;
  o.frame_stack = 1;
  o.height = side;
  o.width = side;
  return o;
}

TEST(ActingInput, CropTakesTheCentreAndKeepsTheBytes) {
  AugmentSpec spec;
  spec.kind = categories::Augmentation::kCrop;
  spec.crop_size = 4;
  const Augmenter aug(spec);
  const auto o = PixelSpec(6);
  ActingInput input("sac", o, /*pixels=*/true, 0, aug);
  suites::Observation obs;
  obs.pixels.resize(3 * 6 * 6);
  for (size_t i = 0; i < obs.pixels.size(); ++i) obs.pixels[i] = static_cast<uint8_t>(i);
  ASSERT_TRUE(input.Check(obs));
  const torch::Tensor t = input.Tensor(obs, aug);
  EXPECT_EQ(t.sizes(), (std::vector<int64_t>{1, 3, 4, 4}));
  EXPECT_EQ(t.scalar_type(), torch::kUInt8);
  // Centre crop of a 6×6 plane to 4×4 starts at (1, 1): channel c, row y, col x of the output
  // is byte c·36 + (y+1)·6 + (x+1) of the input.
  for (int c = 0; c < 3; ++c) {
    for (int y = 0; y < 4; ++y) {
      for (int x = 0; x < 4; ++x) {
        EXPECT_EQ(t[0][c][y][x].item<int>(), c * 36 + (y + 1) * 6 + (x + 1));
      }
    }
  }
}

TEST(ActingInput, StateBecomesAFloatRow) {
  const Augmenter aug(AugmentSpec{});
  suites::ObservationSpec o;
  o.has_pixels = false;
  o.state_dim = 3;
  ActingInput input("der", o, /*pixels=*/false, 3, aug);
  suites::Observation obs;
  obs.state = {0.5, -1.25, 2.0};
  ASSERT_TRUE(input.Check(obs));
  const torch::Tensor t = input.Tensor(obs, aug);
  EXPECT_EQ(t.sizes(), (std::vector<int64_t>{1, 3}));
  EXPECT_EQ(t.scalar_type(), torch::kFloat);
  EXPECT_FLOAT_EQ(t[0][1].item<float>(), -1.25f);
}

TEST(ActingInput, AWrongSizedObservationIsAnAgentErrorNamingTheAgent) {
  const Augmenter aug(AugmentSpec{});
  const auto o = PixelSpec(5);
  ActingInput input("baseline", o, /*pixels=*/true, 0, aug);
  suites::Observation obs;
  obs.pixels.resize(3 * 5 * 5 - 1);
  const auto st = input.Check(obs);
  ASSERT_FALSE(st);
  EXPECT_EQ(st.error().code, ErrorCode::kAgent);
  EXPECT_NE(st.error().message.find("baseline"), std::string::npos) << st.error().message;
  EXPECT_NE(st.error().message.find("75 expected"), std::string::npos) << st.error().message;
}

TEST(LayoutInput, PixelsTakeTheAugmentedShapeAndFillTheReplay) {
  AugmentSpec spec;
  spec.kind = categories::Augmentation::kCrop;
  spec.crop_size = 4;
  suites::ObservationSpec o;
  o.channels = 6;
  o.frame_stack = 2;
  o.height = 6;
  o.width = 6;
  ReplayOptions replay;
  auto layout = LayoutInput("sac", o, Augmenter(spec), &replay);
  ASSERT_TRUE(layout) << layout.error().message;
  EXPECT_TRUE(layout->pixels);
  EXPECT_EQ(layout->channels, 6);
  EXPECT_EQ(layout->height, 4);
  EXPECT_EQ(layout->width, 4);
  EXPECT_EQ(replay.frame_stack, 2);
  EXPECT_EQ(replay.frame_channels, 3);
  EXPECT_EQ(replay.height, 6);  // the replay stores the raw frames
  EXPECT_EQ(replay.state_dim, 0);
}

TEST(LayoutInput, StateModeRefusesImageAugmentationsAndBadSpecsAreNamed) {
  suites::ObservationSpec state;
  state.has_pixels = false;
  state.state_dim = 5;
  ReplayOptions replay;
  auto ok = LayoutInput("der", state, Augmenter(AugmentSpec{}), &replay);
  ASSERT_TRUE(ok) << ok.error().message;
  EXPECT_FALSE(ok->pixels);
  EXPECT_EQ(replay.state_dim, 5);
  AugmentSpec crop;
  crop.kind = categories::Augmentation::kCrop;
  auto aug = LayoutInput("der", state, Augmenter(crop), &replay);
  ASSERT_FALSE(aug);
  EXPECT_EQ(aug.error().message, "der: image augmentations need pixel observations");
  suites::ObservationSpec stack = PixelSpec(5);
  stack.frame_stack = 2;  // 3 channels do not split into 2 frames
  auto bad = LayoutInput("sac", stack, Augmenter(AugmentSpec{}), &replay);
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().message, "sac: channels are not a multiple of the stack");
  suites::ObservationSpec nothing;
  nothing.has_pixels = false;
  EXPECT_FALSE(LayoutInput("sac", nothing, Augmenter(AugmentSpec{}), &replay));
}

}  // namespace
}  // namespace eh::agents
