// Pixel-level properties of a task under a pipeline, measured from random-policy rollouts:
// how much of the frame is distractor and where the robot sits. Used by `tags --measure`.
#pragma once

#include <cstdint>
#include <string>

#include "common/status.h"
#include "suites/environment.h"

namespace eh::suites {

/// Averages over every measured frame.
struct PixelStats {
  int frames = 0;
  double background_fraction = 0.0;  ///< pixels showing the video (natural-video only, else 0)
  double robot_area = 0.0;           ///< fraction of the frame covered by robot geoms
  double centroid_dx = 0.0;          ///< robot centroid minus image centre, in image widths
  double centroid_dy = 0.0;          ///< same, in image heights (positive = down)
};

/// Plays `episodes` episodes of at most `max_agent_steps` uniform-random agent steps and
/// measures every frame. Robot pixels are those of geoms on a body other than the world,
/// from a segmentation render of the same camera. Control-suite tasks only.
Result<PixelStats> MeasurePixelStats(const std::string& task, const EnvOptions& options,
                                     uint64_t seed, int episodes, int max_agent_steps);

}  // namespace eh::suites
