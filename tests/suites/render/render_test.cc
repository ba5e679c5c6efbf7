// Offscreen rendering: both GL settings give real images, rows top-down, contexts interleave.
#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <cmath>
#include <vector>

#include "suites/dmc/cartpole.h"
#include "suites/mujoco/model.h"
#include "suites/render/gl_settings.h"
#include "suites/render/renderer.h"

namespace eh::suites::render {
namespace {

constexpr int kSize = 48;

double Variance(const std::vector<uint8_t>& pixels) {
  double sum = 0.0, sum_sq = 0.0;
  for (uint8_t p : pixels) {
    sum += p;
    sum_sq += static_cast<double>(p) * p;
  }
  const double n = static_cast<double>(pixels.size());
  return sum_sq / n - (sum / n) * (sum / n);
}

double MeanAbsDifference(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b) {
  double total = 0.0;
  for (size_t i = 0; i < a.size(); ++i) total += std::abs(int{a[i]} - int{b[i]});
  return total / static_cast<double>(a.size());
}

// A cartpole model and data plus a renderer, with the pole at a chosen angle.
struct Scene {
  mujoco::ModelPtr model;
  mujoco::DataPtr data;
  std::unique_ptr<Renderer> renderer;

  static Scene Make(const std::string& setting, int width, int height) {
    Scene s;
    auto model = mujoco::LoadModelFromString(dmc::MakeCartpoleSwingup()->ModelXml(), "c.xml");
    EXPECT_TRUE(model);
    s.model = std::move(*model);
    s.data = std::move(*mujoco::MakeData(*s.model));
    auto settings = LookupGlSettings(setting);
    EXPECT_TRUE(settings);
    auto renderer = Renderer::Create(s.model.get(), *settings, width, height);
    EXPECT_TRUE(renderer) << renderer.error().message;
    s.renderer = std::move(*renderer);
    return s;
  }

  std::vector<uint8_t> Render(double hinge, ImageLayout layout = ImageLayout::kHwc) {
    data->qpos[0] = 0.0;
    data->qpos[1] = hinge;
    mj_forward(model.get(), data.get());
    std::vector<uint8_t> out(renderer->frame_bytes());
    auto status = renderer->Render(*model, data.get(), layout, out.data());
    EXPECT_TRUE(status) << status.error().message;
    return out;
  }
};

// Pixels of the cart/pole material (.7 .5 .3: red well above blue); sky, floor and rails are
// all bluish.
bool IsSelfMaterial(const uint8_t* rgb) { return rgb[0] > rgb[2] + 40; }

// Counts self-material pixels in the top and bottom halves of an HWC frame.
std::pair<int, int> SelfPixelsTopBottom(const std::vector<uint8_t>& hwc, int width, int height) {
  int top = 0, bottom = 0;
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      if (!IsSelfMaterial(&hwc[(static_cast<size_t>(y) * width + x) * 3])) continue;
      (y < height / 2 ? top : bottom) += 1;
    }
  }
  return {top, bottom};
}

TEST(GlSettings, KnownAndUnknownNames) {
  auto dmc = LookupGlSettings("dmc");
  ASSERT_TRUE(dmc);
  EXPECT_EQ(dmc->offsamples, 4);
  EXPECT_TRUE(dmc->shadow && dmc->reflection && dmc->skybox);
  auto fast = LookupGlSettings("fast");
  ASSERT_TRUE(fast);
  EXPECT_EQ(fast->offsamples, 0);
  EXPECT_FALSE(fast->shadow || fast->reflection);
  EXPECT_TRUE(fast->skybox);
  auto typo = LookupGlSettings("fats");
  ASSERT_FALSE(typo);
  EXPECT_EQ(typo.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(typo.error().message.find("did you mean 'fast'"), std::string::npos)
      << typo.error().message;
}

TEST(Renderer, FastFramesAreNonBlankAndUpright) {
  Scene s = Scene::Make("fast", kSize, kSize);
  const auto up = s.Render(0.0);
  EXPECT_GT(Variance(up), 100.0);
  // The pole points up from the cart (image centre): with rows flipped to top-down, its pixels
  // are in the upper half; hanging down they are in the lower half.
  const auto [up_top, up_bottom] = SelfPixelsTopBottom(up, kSize, kSize);
  EXPECT_GT(up_top, up_bottom + 5) << up_top << " vs " << up_bottom;
  const auto down = s.Render(3.14159265358979);
  const auto [down_top, down_bottom] = SelfPixelsTopBottom(down, kSize, kSize);
  EXPECT_GT(down_bottom, down_top + 5) << down_top << " vs " << down_bottom;
}

TEST(Renderer, FramesChangeWhenThePoleMoves) {
  Scene s = Scene::Make("fast", kSize, kSize);
  const auto a = s.Render(0.0);
  const auto b = s.Render(1.0);
  EXPECT_GT(MeanAbsDifference(a, b), 0.5);
  // Same state, same pixels.
  EXPECT_EQ(s.Render(0.0), a);
}

TEST(Renderer, ChwIsHwcWithChannelsAsPlanes) {
  Scene s = Scene::Make("fast", 32, 24);
  const auto hwc = s.Render(0.5, ImageLayout::kHwc);
  const auto chw = s.Render(0.5, ImageLayout::kChw);
  const size_t plane = 32 * 24;
  for (size_t i = 0; i < plane; ++i) {
    for (size_t c = 0; c < 3; ++c) ASSERT_EQ(chw[c * plane + i], hwc[3 * i + c]) << i;
  }
}

TEST(Renderer, DmcSettingRendersAndDiffersFromFast) {
  Scene dmc = Scene::Make("dmc", kSize, kSize);
  Scene fast = Scene::Make("fast", kSize, kSize);
  const auto a = dmc.Render(0.3);
  const auto b = fast.Render(0.3);
  EXPECT_GT(Variance(a), 100.0);
  // Shadows, reflection and anti-aliasing change the image but not what it shows.
  const double diff = MeanAbsDifference(a, b);
  EXPECT_GT(diff, 0.1);
  EXPECT_LT(diff, 40.0);
}

TEST(Renderer, InterleavedContextsOnOneThread) {
  Scene a = Scene::Make("fast", kSize, kSize);
  const auto first = a.Render(0.2);
  Scene b = Scene::Make("fast", 32, 32);
  const auto other = b.Render(1.2);
  EXPECT_EQ(other.size(), 32u * 32u * 3u);
  EXPECT_EQ(a.Render(0.2), first);
}

TEST(Renderer, ModelWithoutCameraIsRejected) {
  auto model = mujoco::LoadModelFromString(
      "<mujoco><worldbody><geom type='sphere' size='1'/></worldbody></mujoco>", "nocam.xml");
  ASSERT_TRUE(model);
  auto renderer = Renderer::Create(model->get(), *LookupGlSettings("fast"), 32, 32);
  ASSERT_FALSE(renderer);
  EXPECT_EQ(renderer.error().code, ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace eh::suites::render
