// Camera centring: where the robot lands in the frame and how large, measured on segmentation
// renders, for cartpole's fixed camera and for a tracking (trackcom) camera.
#include "suites/camera/centring.h"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "suites/dmc/cartpole.h"
#include "suites/dmc/dmc_task.h"
#include "suites/mujoco/model.h"
#include "suites/render/renderer.h"

namespace eh::suites::camera {
namespace {

using categories::Centring;

// Larger than the 84 px observations: at 84 px the pole is about one pixel wide and a few pixels
// of rasterisation would dominate the area ratios being checked.
constexpr int kSize = 160;

// Robot pixels of one segmentation render: geoms on any body but the world.
struct Footprint {
  double centroid_x = 0.0;  ///< fraction of the width from the left
  double area = 0.0;        ///< fraction of the frame
  bool inside = false;      ///< no robot pixel on the left or right border column
};

Footprint Measure(const mjModel& m, const std::vector<int>& ids, int width, int height) {
  Footprint f;
  double sum_x = 0.0;
  int count = 0;
  bool border = false;
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const int id = ids[static_cast<size_t>(y) * width + x];
      if (id < 0 || m.geom_bodyid[id] == 0) continue;
      sum_x += x + 0.5;
      ++count;
      border = border || x == 0 || x == width - 1;
    }
  }
  if (count == 0) return f;
  f.centroid_x = sum_x / count / width;
  f.area = static_cast<double>(count) / (static_cast<double>(width) * height);
  f.inside = !border;
  return f;
}

// A cartpole model copy with camera 0 moved for `centring`, its data and a renderer.
struct CentringView {
  mujoco::ModelPtr model;
  mujoco::DataPtr data;
  std::unique_ptr<render::Renderer> renderer;

  static CentringView Make(Centring centring) {
    CentringView v;
    auto model = mujoco::LoadModelFromString(dmc::MakeCartpoleSwingup()->ModelXml(), "c.xml");
    EXPECT_TRUE(model);
    v.model = std::move(*model);
    EXPECT_TRUE(ApplyCentring(centring, kSize, kSize, v.model.get()));
    v.data = std::move(*mujoco::MakeData(*v.model));
    auto renderer =
        render::Renderer::Create(v.model.get(), *render::LookupGlSettings("fast"), kSize, kSize);
    EXPECT_TRUE(renderer) << renderer.error().message;
    v.renderer = std::move(*renderer);
    return v;
  }

  // The robot's footprint in the state of `source`.
  Footprint Measure(const mjData& source, std::vector<int>* ids) {
    std::copy(source.qpos, source.qpos + model->nq, data->qpos);
    mj_forward(model.get(), data.get());
    ids->resize(static_cast<size_t>(kSize) * kSize);
    EXPECT_TRUE(renderer->RenderSegmentation(*model, data.get(), ids->data()));
    return camera::Measure(*model, *ids, kSize, kSize);
  }
};

TEST(Centring, DocumentedParameters) {
  EXPECT_EQ(CentringParameters(Centring::kCentred).distance_scale, 1.0);
  EXPECT_EQ(CentringParameters(Centring::kOffCentre).distance_scale, 1.25);
  EXPECT_EQ(CentringParameters(Centring::kOffCentre).subject_x_fraction, 0.27);
  EXPECT_EQ(CentringParameters(Centring::kZoomedOut).distance_scale, 2.0);
  EXPECT_EQ(CentringParameters(Centring::kZoomedOut).subject_x_fraction, 0.5);
}

// 200 agent steps of a fixed action script through all three settings at once; per step the
// off-centre and zoomed-out footprints follow from the centred one by the documented transform:
// x' = 0.5 + (x − 0.5)/scale − (0.5 − subject_x), area' = area / scale². Zoomed out, the 9 cm
// pole is about 2 px wide even at 160 px, and rasterisation loses a larger share of it: the
// measured area ratio is ~0.22 against the ideal 0.25, hence the wider tolerance there.
TEST(Centring, CartpoleFootprintFollowsTheDocumentedTransform) {
  // The trajectory comes from a state-only environment; each setting renders its segmentation.
  EnvOptions state_only;
  state_only.pixels = false;
  state_only.action_repeat = 2;
  auto env = dmc::DmcTask::Create(dmc::MakeCartpoleSwingup(), state_only);
  ASSERT_TRUE(env) << env.error().message;
  CentringView centred = CentringView::Make(Centring::kCentred);
  CentringView off = CentringView::Make(Centring::kOffCentre);
  CentringView zoomed = CentringView::Make(Centring::kZoomedOut);
  TimeStep ts;
  ASSERT_TRUE((*env)->Reset(4, &ts));
  std::vector<int> ids;
  double sum_centred_x = 0.0;
  int compared_off = 0, compared_zoomed = 0;
  double sum_off_ratio = 0.0, sum_off_shift = 0.0, sum_zoomed_ratio = 0.0;
  const int steps = 200;
  for (int t = 0; t < steps; ++t) {
    Action a;
    a.continuous = {0.8 * std::sin(0.1 * t)};
    ASSERT_TRUE((*env)->Step(a, &ts));
    const mjData& d = (*env)->data();
    const Footprint c = centred.Measure(d, &ids);
    const Footprint o = off.Measure(d, &ids);
    const Footprint z = zoomed.Measure(d, &ids);
    // Centred: the robot sits where the cart is, the image centre for cart x = 0 (camera 4 m
    // away, half-width 4·tan(22.5°) m); the pole trailing a moving cart pulls the centroid back
    // by up to ~0.07 of the width.
    const double cart_x = ts.observation.state[0];
    const double half_width = 4.0 * std::tan(3.14159265358979 / 8);
    if (c.inside) {
      EXPECT_NEAR(c.centroid_x, 0.5 + 0.5 * cart_x / half_width, 0.1) << t;
    }
    sum_centred_x += c.centroid_x - 0.5 * cart_x / half_width;
    if (!c.inside) continue;
    if (o.inside) {
      ++compared_off;
      EXPECT_NEAR(o.centroid_x, 0.5 + (c.centroid_x - 0.5) / 1.25 - 0.23, 0.03) << t;
      EXPECT_NEAR(o.area / c.area, 0.64, 0.08) << t;
      sum_off_ratio += o.area / c.area;
      sum_off_shift += o.centroid_x - (0.5 + (c.centroid_x - 0.5) / 1.25);
    }
    if (z.inside) {
      ++compared_zoomed;
      EXPECT_NEAR(z.centroid_x, 0.5 + (c.centroid_x - 0.5) / 2.0, 0.03) << t;
      EXPECT_NEAR(z.area / c.area, 0.25, 0.05) << t;
      sum_zoomed_ratio += z.area / c.area;
    }
  }
  EXPECT_NEAR(sum_centred_x / steps, 0.5, 0.03);
  ASSERT_GT(compared_off, steps / 2);
  ASSERT_GT(compared_zoomed, steps / 2);
  std::printf(
      "centring over %d steps: off-centre area ratio %.3f, extra shift %.3f (%d steps); "
      "zoomed-out area ratio %.3f (%d steps)\n",
      steps, sum_off_ratio / compared_off, sum_off_shift / compared_off, compared_off,
      sum_zoomed_ratio / compared_zoomed, compared_zoomed);
}

// DmcTask applies the same transform to its own model copy when it renders pixels.
TEST(Centring, EnvironmentMovesItsOwnCamera) {
  for (Centring centring : {Centring::kOffCentre, Centring::kZoomedOut}) {
    EnvOptions o;
    o.render = {"fast", kSize, kSize};
    o.pipeline.centring = centring;
    auto env = dmc::DmcTask::Create(dmc::MakeCartpoleSwingup(), o);
    ASSERT_TRUE(env) << env.error().message;
    auto model = mujoco::LoadModelFromString(dmc::MakeCartpoleSwingup()->ModelXml(), "c.xml");
    ASSERT_TRUE(model);
    ASSERT_TRUE(ApplyCentring(centring, kSize, kSize, model->get()));
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ((*env)->model().cam_pos[i], (*model)->cam_pos[i]);
      EXPECT_EQ((*env)->model().cam_pos0[i], (*model)->cam_pos0[i]);
    }
    // Camera 4 m in front of the cart: off-centre 5 m, zoomed-out 8 m (y is the view axis).
    EXPECT_NEAR((*env)->model().cam_pos[1], centring == Centring::kOffCentre ? -5.0 : -8.0, 0.06);
  }
}

// A ball on a slide joint followed by a trackcom camera: off-centre keeps it at the documented
// place wherever it goes, i.e. tracking still works after the transform.
TEST(Centring, TrackingCameraKeepsTrackingOffCentre) {
  constexpr const char* kXml = R"(
    <mujoco>
      <worldbody>
        <light pos="0 0 5"/>
        <body name="ball" pos="0 0 1">
          <joint name="x" type="slide" axis="1 0 0"/>
          <geom type="sphere" size=".15"/>
          <camera name="side" mode="trackcom" pos="0 -3 0" xyaxes="1 0 0 0 0 1"/>
        </body>
      </worldbody>
    </mujoco>)";
  for (Centring centring : {Centring::kCentred, Centring::kOffCentre, Centring::kZoomedOut}) {
    auto model = mujoco::LoadModelFromString(kXml, "track.xml");
    ASSERT_TRUE(model) << model.error().message;
    ASSERT_TRUE(ApplyCentring(centring, kSize, kSize, model->get()));
    auto data = mujoco::MakeData(**model);
    ASSERT_TRUE(data);
    auto renderer =
        render::Renderer::Create(model->get(), *render::LookupGlSettings("fast"), kSize, kSize);
    ASSERT_TRUE(renderer) << renderer.error().message;
    std::vector<int> ids(kSize * kSize);
    std::vector<double> areas;
    const double expected_x = CentringParameters(centring).subject_x_fraction;
    for (double x : {0.0, 2.0, -3.0}) {
      (*data)->qpos[0] = x;
      mj_forward(model->get(), data->get());
      ASSERT_TRUE((*renderer)->RenderSegmentation(**model, data->get(), ids.data()));
      const Footprint f = Measure(**model, ids, kSize, kSize);
      EXPECT_NEAR(f.centroid_x, expected_x, 0.02) << categories::ToString(centring) << " " << x;
      areas.push_back(f.area);
    }
    EXPECT_NEAR(areas[1], areas[0], 1e-9);  // tracking: same view wherever the ball is
    const double scale = CentringParameters(centring).distance_scale;
    // Area of the ball's disc: π r² f² / D², with f = 1/tan(22.5°) in half-heights.
    const double expected_area = 3.14159265358979 * 0.15 * 0.15 /
                                 std::pow(2 * std::tan(3.14159265358979 / 8) * 3 * scale, 2);
    EXPECT_NEAR(areas[0] / expected_area, 1.0, 0.15) << categories::ToString(centring);
  }
}

TEST(Centring, TargetBodyCamerasAreRejected) {
  auto model = mujoco::LoadModelFromString(R"(
    <mujoco><worldbody>
      <body name="b"><geom type="sphere" size=".1"/></body>
      <camera mode="targetbody" target="b" pos="0 -2 0"/>
    </worldbody></mujoco>)",
                                           "target.xml");
  ASSERT_TRUE(model) << model.error().message;
  auto status = ApplyCentring(Centring::kZoomedOut, 32, 32, model->get());
  ASSERT_FALSE(status);
  EXPECT_EQ(status.error().code, ErrorCode::kUnavailable);
  EXPECT_TRUE(ApplyCentring(Centring::kCentred, 32, 32, model->get()));
}

}  // namespace
}  // namespace eh::suites::camera
