#include "suites/pixel_stats.h"

#include <gtest/gtest.h>

namespace eh::suites {
namespace {

EnvOptions Options(categories::Distractor d, categories::Centring c) {
  EnvOptions o;
  o.state = false;
  o.pipeline.distractor = d;
  o.pipeline.centring = c;
  return o;
}

TEST(PixelStats, MeasuresDistractorShareAndRobotPlacement) {
  using categories::Centring;
  using categories::Distractor;
  auto video = MeasurePixelStats("dmc/walker-walk",
                                 Options(Distractor::kNaturalVideo, Centring::kCentred), 0, 1, 10);
  ASSERT_TRUE(video) << video.error().message;
  EXPECT_EQ(video->frames, 10);
  EXPECT_GT(video->background_fraction, 0.5);  // the video fills everything but the walker
  EXPECT_LT(video->background_fraction, 1.0);
  auto centred = MeasurePixelStats("dmc/walker-walk",
                                   Options(Distractor::kNone, Centring::kCentred), 0, 1, 10);
  auto off = MeasurePixelStats("dmc/walker-walk", Options(Distractor::kNone, Centring::kOffCentre),
                               0, 1, 10);
  auto zoomed = MeasurePixelStats("dmc/walker-walk",
                                  Options(Distractor::kNone, Centring::kZoomedOut), 0, 1, 10);
  ASSERT_TRUE(centred && off && zoomed);
  EXPECT_DOUBLE_EQ(centred->background_fraction, 0.0);  // no distractor, nothing composited
  EXPECT_LT(std::abs(centred->centroid_dx), 0.1);       // the tracking camera keeps it centred
  EXPECT_LT(off->centroid_dx, centred->centroid_dx - 0.15);
  EXPECT_LT(off->robot_area, centred->robot_area);
  EXPECT_LT(zoomed->robot_area, 0.4 * centred->robot_area);
  EXPECT_FALSE(MeasurePixelStats("dmc/walker-walk", Options(Distractor::kNone, Centring::kCentred),
                                 0, 0, 10));
}

}  // namespace
}  // namespace eh::suites
