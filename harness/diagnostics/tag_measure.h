// Measured tags: task properties computed from random-policy rollouts, to check declared tags.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "categories/properties.h"
#include "common/status.h"
#include "results_db/records.h"
#include "suites/arcade/planner.h"
#include "suites/external/task_registrations.h"

namespace eh::harness {

/// Rewards at or below this count as zero when measuring density (float noise on dense tasks).
inline constexpr double kNonZeroReward = 1e-6;

/// Reward density of a task under uniform-random actions, per control step (action repeat 1):
/// "nonzero_reward_fraction" and "mean_step_reward".
/// `tasks` builds the environment (a registered task's command is started for it).
Result<std::vector<db::MeasuredTag>> MeasureRewardDensity(const suites::TaskCatalogue& tasks,
                                                          const std::string& task, int episodes,
                                                          uint64_t seed);

/// The arcade reference score: the mean return of suites::arcade::RolloutPlanner with `config`
/// over `episodes` episodes seeded like the random measurement, stored as "planner_return" with
/// the config in its settings. kInvalidArgument for tasks outside the arcade suite.
Result<std::vector<db::MeasuredTag>> MeasurePlannerReturn(
    const std::string& task, int episodes, uint64_t seed,
    const suites::arcade::PlannerConfig& config = {});

/// Pixel tags of a task from random-policy rollouts: "distractor_pixel_fraction" (natural-video
/// background share of the frame) and, per centring setting C, "robot_area/C" and
/// "robot_centroid_dx/C" (centroid offset from the image centre in image widths).
Result<std::vector<db::MeasuredTag>> MeasurePixelTags(const std::string& task, int episodes,
                                                      int max_agent_steps, uint64_t seed);

/// A warning when a declared reward density disagrees with its measurement, else empty:
/// dense or dense+ tasks should reward at least 10% of random-policy steps, sparse ones at most
/// half. Arcade games score a point every few hundred frames at best, so there dense means at
/// least 0.2% of frames rewarded and sparse at most 0.2% (Freeway: about 0.02%).
std::string DensityDisagreement(const std::string& task, categories::RewardDensity declared,
                                double nonzero_fraction);

}  // namespace eh::harness
