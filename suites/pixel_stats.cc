#include "suites/pixel_stats.h"

#include <random>
#include <vector>

#include "suites/dmc/dmc_task.h"
#include "suites/registry.h"

namespace eh::suites {

Result<PixelStats> MeasurePixelStats(const std::string& task, const EnvOptions& options,
                                     uint64_t seed, int episodes, int max_agent_steps) {
  if (episodes < 1 || max_agent_steps < 1) {
    return Fail(ErrorCode::kInvalidArgument, "pixel stats need at least one episode and step");
  }
  EnvOptions o = options;
  o.pixels = true;
  auto env = MakeEnvironment(task, o);
  EH_TRY(env);
  auto* dmc = dynamic_cast<dmc::DmcTask*>(env->get());
  if (dmc == nullptr) {
    return Fail(ErrorCode::kUnavailable, "pixel stats are measured for control-suite tasks only");
  }
  const auto& spec = dmc->spec();
  const int w = spec.observation.width, h = spec.observation.height;
  const bool video = o.pipeline.distractor == categories::Distractor::kNaturalVideo;
  std::vector<int> ids;
  PixelStats stats;
  double bg = 0, area = 0, dx = 0, dy = 0;
  int robot_frames = 0;
  // Accumulates one frame: the current state of the environment.
  auto measure = [&]() -> Status {
    if (auto st = dmc->RenderSegmentationMask(&ids); !st) return st;
    const mjModel& m = dmc->model();
    double sx = 0, sy = 0;
    int count = 0;
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const int id =
            ids[static_cast<size_t>(y) * static_cast<size_t>(w) + static_cast<size_t>(x)];
        if (id < 0 || m.geom_bodyid[id] == 0) continue;
        sx += x + 0.5;
        sy += y + 0.5;
        ++count;
      }
    }
    const double n = static_cast<double>(w) * h;
    area += count / n;
    if (count > 0) {
      dx += sx / count / w - 0.5;
      dy += sy / count / h - 0.5;
      ++robot_frames;
    }
    if (video) {
      int background = 0;
      for (uint8_t b : dmc->background_mask()) background += b != 0;
      bg += background / n;
    }
    ++stats.frames;
    return {};
  };
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  TimeStep ts;
  Action action;
  action.continuous.resize(static_cast<size_t>(spec.action.dim));
  for (int e = 0; e < episodes; ++e) {
    EH_TRY(dmc->Reset(seed + static_cast<uint64_t>(e), &ts));
    for (int t = 0; t < max_agent_steps && !ts.last(); ++t) {
      for (auto& a : action.continuous) a = u(rng);
      EH_TRY(dmc->Step(action, &ts));
      EH_TRY(measure());
    }
  }
  stats.background_fraction = bg / stats.frames;
  stats.robot_area = area / stats.frames;
  if (robot_frames > 0) {
    stats.centroid_dx = dx / robot_frames;
    stats.centroid_dy = dy / robot_frames;
  }
  return stats;
}

}  // namespace eh::suites
