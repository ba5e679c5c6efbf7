#include "agents/common/augment.h"

#include <gtest/gtest.h>

#include <map>
#include <vector>

namespace eh::agents {
namespace {

using categories::Augmentation;

// Pixel (c, y, x) of sample i holds x in channel 0, y in channel 1 and i in channel 2, so an
// output pixel tells where it came from.
std::vector<uint8_t> Coordinates(const ImageShape& s) {
  std::vector<uint8_t> v(s.bytes());
  size_t k = 0;
  for (int i = 0; i < s.n; ++i)
    for (int c = 0; c < s.c; ++c)
      for (int y = 0; y < s.h; ++y)
        for (int x = 0; x < s.w; ++x) {
          v[k++] = static_cast<uint8_t>(c % 3 == 0 ? x : c % 3 == 1 ? y : i);
        }
  return v;
}

uint8_t At(const std::vector<uint8_t>& v, const ImageShape& s, int i, int c, int y, int x) {
  return v[((static_cast<size_t>(i) * s.c + c) * s.h + y) * s.w + x];
}

Augmenter Make(Augmentation kind) {
  AugmentSpec spec;
  spec.kind = kind;
  return Augmenter(spec);
}

TEST(Augment, CropIsRandomInTrainingAndCentredInEval) {
  const ImageShape in{1700, 3, 100, 100};
  const auto data = Coordinates(in);
  const Augmenter aug = Make(Augmentation::kCrop);
  ASSERT_TRUE(aug.Validate(in));
  const ImageShape out = aug.OutputShape(in);
  EXPECT_EQ(out.h, 84);
  EXPECT_EQ(out.w, 84);
  std::vector<uint8_t> res(out.bytes());
  std::mt19937_64 rng(1);
  aug.Train(data.data(), in, res.data(), &rng);
  std::map<int, int> ox_count;
  for (int i = 0; i < in.n; ++i) {
    const int ox = At(res, out, i, 0, 0, 0);
    const int oy = At(res, out, i, 1, 0, 0);
    ASSERT_LE(ox, 16);
    ASSERT_LE(oy, 16);
    ASSERT_EQ(At(res, out, i, 2, 5, 5), i % 256);  // samples stay in order
    ASSERT_EQ(At(res, out, i, 1, 83, 83), oy + 83);
    ++ox_count[ox];
  }
  // 17 offsets, uniform: each near 100 (a loose 5-sigma band).
  EXPECT_EQ(ox_count.size(), 17u);
  for (const auto& [ox, n] : ox_count) {
    EXPECT_GT(n, 50) << ox;
    EXPECT_LT(n, 150) << ox;
  }
  // All frames of a stack get the same window.
  const ImageShape stack{20, 9, 100, 100};
  const auto stacked = Coordinates(stack);
  std::vector<uint8_t> sres(aug.OutputShape(stack).bytes());
  aug.Train(stacked.data(), stack, sres.data(), &rng);
  for (int i = 0; i < stack.n; ++i) {
    ASSERT_EQ(At(sres, aug.OutputShape(stack), i, 3, 0, 0),
              At(sres, aug.OutputShape(stack), i, 6, 0, 0));
  }
  aug.Eval(data.data(), in, res.data());
  for (int i = 0; i < in.n; ++i) {
    ASSERT_EQ(At(res, out, i, 0, 0, 0), 8);
    ASSERT_EQ(At(res, out, i, 1, 0, 0), 8);
  }
}

TEST(Augment, CropLargerThanImageIsRejected) {
  EXPECT_FALSE(Make(Augmentation::kCrop).Validate(ImageShape{1, 9, 84, 64}));
  EXPECT_TRUE(Make(Augmentation::kFlip).Validate(ImageShape{1, 9, 84, 64}));
}

TEST(Augment, ShiftOffsetsAreUniformInPlusMinusPadWithReplicatedEdges) {
  const ImageShape in{4000, 3, 21, 21};
  const auto data = Coordinates(in);
  const Augmenter aug = Make(Augmentation::kShift);
  std::vector<uint8_t> res(in.bytes());
  std::mt19937_64 rng(2);
  aug.Train(data.data(), in, res.data(), &rng);
  std::map<int, int> dx_count;
  for (int i = 0; i < in.n; ++i) {
    // The centre pixel moved by the offset; edges clamp (replicate padding).
    const int dx = At(res, in, i, 0, 10, 10) - 10;
    const int dy = At(res, in, i, 1, 10, 10) - 10;
    ASSERT_GE(dx, -4);
    ASSERT_LE(dx, 4);
    ASSERT_GE(dy, -4);
    ASSERT_LE(dy, 4);
    ASSERT_EQ(At(res, in, i, 0, 10, 0), std::max(0, dx));
    ASSERT_EQ(At(res, in, i, 0, 10, 20), std::min(20, 20 + dx));
    ++dx_count[dx];
  }
  EXPECT_EQ(dx_count.size(), 9u);
  for (const auto& [dx, n] : dx_count) {
    EXPECT_GT(n, 4000 / 9 - 110) << dx;
    EXPECT_LT(n, 4000 / 9 + 110) << dx;
  }
}

TEST(Augment, FlipMirrorsAFifthOfTheSamplesAsRadDoes) {
  // RAD's random_flip (data_augs.py:117, p = .2), each sample on its own draw.
  const ImageShape in{2000, 6, 20, 30};
  const auto data = Coordinates(in);
  const Augmenter aug = Make(Augmentation::kFlip);
  std::vector<uint8_t> res(in.bytes());
  std::mt19937_64 rng(3);
  aug.Train(data.data(), in, res.data(), &rng);
  int flipped = 0;
  for (int i = 0; i < in.n; ++i) {
    const int x0 = At(res, in, i, 0, 3, 0);
    ASSERT_TRUE(x0 == 0 || x0 == 29);
    ASSERT_EQ(At(res, in, i, 3, 7, 0), x0);  // both frames alike
    ASSERT_EQ(At(res, in, i, 1, 7, 5), 7);   // rows are untouched
    flipped += x0 == 29;
  }
  // 2000 draws at p = 0.2: mean 400, standard deviation ~18.
  EXPECT_GT(flipped, 400 - 90);
  EXPECT_LT(flipped, 400 + 90);
}

TEST(Augment, IntensityScalesBySampleFactorsInTheDrqRange) {
  const ImageShape in{3000, 3, 8, 8};
  std::vector<uint8_t> data(in.bytes(), 200);
  const Augmenter aug = Make(Augmentation::kIntensity);
  std::vector<uint8_t> res(in.bytes());
  std::mt19937_64 rng(4);
  aug.Train(data.data(), in, res.data(), &rng);
  double sum = 0, sum2 = 0;
  for (int i = 0; i < in.n; ++i) {
    const int v = At(res, in, i, 0, 0, 0);
    ASSERT_GE(v, 180);                      // 200 × (1 − 0.05·2)
    ASSERT_LE(v, 220);                      // 200 × (1 + 0.05·2)
    ASSERT_EQ(At(res, in, i, 2, 7, 7), v);  // one factor per sample
    const double z = (v / 200.0 - 1.0) / 0.05;
    sum += z;
    sum2 += z * z;
  }
  // A clipped standard normal: mean 0, variance a little under 1.
  EXPECT_NEAR(sum / in.n, 0.0, 0.07);
  EXPECT_NEAR(sum2 / in.n, 0.92, 0.08);  // E[min(z², 4)] ≈ 0.92
  // Saturation: bright pixels never wrap around.
  std::vector<uint8_t> bright(in.bytes(), 250);
  aug.Train(bright.data(), in, res.data(), &rng);
  for (uint8_t v : res) ASSERT_GE(v, 225);
}

TEST(Augment, ShiftIntensityDoesBoth) {
  const ImageShape in{500, 3, 84, 84};
  const auto data = Coordinates(in);
  const Augmenter aug = Make(Augmentation::kShiftIntensity);
  std::vector<uint8_t> res(in.bytes());
  std::mt19937_64 rng(5);
  aug.Train(data.data(), in, res.data(), &rng);
  int moved = 0, scaled = 0;
  for (int i = 0; i < in.n; ++i) {
    const int v = At(res, in, i, 1, 42, 42);
    moved += std::abs(v - 42) > 0;
    scaled += std::abs(v - 42) > 4;  // beyond the shift alone
    ASSERT_LE(std::abs(v - 42), 4 + 5);
  }
  EXPECT_GT(moved, 350);
  EXPECT_GT(scaled, 0);
}

TEST(Augment, RotateTurnsThreeTenthsOfTheSamplesByQuarterTurnsAsRadDoes) {
  // RAD's random_rotation (data_augs.py, p = .3, torch.rot90 by 1, 2 or 3 quarters over h, w).
  const ImageShape in{3000, 6, 20, 20};
  const auto data = Coordinates(in);
  const Augmenter aug = Make(Augmentation::kRotate);
  std::vector<uint8_t> res(in.bytes());
  std::mt19937_64 rng(6);
  aug.Train(data.data(), in, res.data(), &rng);
  int counts[4] = {0, 0, 0, 0};
  for (int i = 0; i < in.n; ++i) {
    // Output (y, x) = (2, 5) shows input (y', x') read back from the x and y channels.
    const int sx = At(res, in, i, 0, 2, 5), sy = At(res, in, i, 1, 2, 5);
    int k = -1;
    if (sy == 2 && sx == 5) k = 0;            // untouched
    if (sy == 5 && sx == 19 - 2) k = 1;       // rot90 k=1: in(x, w-1-y)
    if (sy == 19 - 2 && sx == 19 - 5) k = 2;  // in(h-1-y, w-1-x)
    if (sy == 19 - 5 && sx == 2) k = 3;       // in(w-1-x, y)
    ASSERT_GE(k, 0) << "sample " << i << " is no quarter turn: (" << sy << ", " << sx << ")";
    ++counts[k];
    ASSERT_EQ(At(res, in, i, 3, 2, 5), sx);       // both stacked frames turn alike
    ASSERT_EQ(At(res, in, i, 2, 2, 5), i % 256);  // samples stay in place
  }
  // 3000 draws at p = .3: mean 900 turned (sd ~25), 300 per quarter count (sd ~17).
  EXPECT_NEAR(counts[1] + counts[2] + counts[3], 900, 110);
  for (int k = 1; k <= 3; ++k) EXPECT_NEAR(counts[k], 300, 80) << k;
  // Quarter turns need square images.
  EXPECT_FALSE(aug.Validate(ImageShape{1, 3, 20, 30}));
  EXPECT_TRUE(aug.Validate(ImageShape{1, 3, 84, 84}));
  EXPECT_EQ(aug.ToJson()["probability"], 0.3);
}

TEST(Augment, SameSeedSameBatchAndEvalIsIdentityBesidesCrop) {
  const ImageShape in{16, 9, 84, 84};
  const auto data = Coordinates(in);
  for (auto kind : {Augmentation::kShift, Augmentation::kFlip, Augmentation::kRotate,
                    Augmentation::kIntensity, Augmentation::kShiftIntensity, Augmentation::kNone}) {
    const Augmenter aug = Make(kind);
    std::vector<uint8_t> a(in.bytes()), b(in.bytes()), e(in.bytes());
    std::mt19937_64 r1(7), r2(7);
    aug.Train(data.data(), in, a.data(), &r1);
    aug.Train(data.data(), in, b.data(), &r2);
    EXPECT_EQ(a, b) << categories::ToString(kind);
    aug.Eval(data.data(), in, e.data());
    EXPECT_EQ(e, data) << categories::ToString(kind);
    EXPECT_EQ(aug.ToJson()["kind"], categories::ToString(kind));
  }
}

}  // namespace
}  // namespace eh::agents
