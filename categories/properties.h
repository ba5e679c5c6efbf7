// The data-centric properties the paper evaluates by: task tags and a run's pipeline settings.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "common/enum_names.h"
#include "common/status.h"

namespace eh::categories {

/// Whether the agent picks from n actions or outputs a real vector.
enum class ActionType { kDiscrete, kContinuous };

/// Reward density as the paper uses it ("dense+" = Atari human-optimal ∪ score-exploit games).
enum class RewardDensity { kDense, kDensePlus, kSparse };

/// What replaces the background behind the robot.
enum class Distractor { kNone, kNaturalVideo };

/// Where the task-relevant object sits in the frame.
enum class Centring { kCentred, kOffCentre, kZoomedOut };

/// The augmentation the data gets (applied by the agent to sampled batches).
enum class Augmentation { kNone, kCrop, kFlip, kRotate, kShift, kIntensity, kShiftIntensity };

/// Text forms of action types. Each enum here has one such table, from which ToString, its parser
/// and the lists of valid names derive; its `kind` is the word in unknown-name messages.
inline constexpr auto kActionTypeNames = MakeEnumNames<ActionType>(
    "action type", {{ActionType::kDiscrete, "discrete"}, {ActionType::kContinuous, "continuous"}});
/// Text forms of reward densities ("dense+").
inline constexpr auto kRewardDensityNames =
    MakeEnumNames<RewardDensity>("reward density", {{RewardDensity::kDense, "dense"},
                                                    {RewardDensity::kDensePlus, "dense+"},
                                                    {RewardDensity::kSparse, "sparse"}});
/// Text forms of distractors ("natural-video").
inline constexpr auto kDistractorNames = MakeEnumNames<Distractor>(
    "distractor", {{Distractor::kNone, "none"}, {Distractor::kNaturalVideo, "natural-video"}});
/// Text forms of centrings ("off-centre").
inline constexpr auto kCentringNames =
    MakeEnumNames<Centring>("centring", {{Centring::kCentred, "centred"},
                                         {Centring::kOffCentre, "off-centre"},
                                         {Centring::kZoomedOut, "zoomed-out"}});
/// Text forms of augmentations ("shift+intensity").
inline constexpr auto kAugmentationNames = MakeEnumNames<Augmentation>(
    "augmentation", {{Augmentation::kNone, "none"},
                     {Augmentation::kCrop, "crop"},
                     {Augmentation::kFlip, "flip"},
                     {Augmentation::kRotate, "rotate"},
                     {Augmentation::kShift, "shift"},
                     {Augmentation::kIntensity, "intensity"},
                     {Augmentation::kShiftIntensity, "shift+intensity"}});

/// Stable text forms used in JSON, the database and the CLI ("natural-video", "shift+intensity").
std::string ToString(ActionType v);
std::string ToString(RewardDensity v);
std::string ToString(Distractor v);
std::string ToString(Centring v);
std::string ToString(Augmentation v);

/// Parsers for the text forms; unknown values get a "did you mean" error.
Result<ActionType> ParseActionType(const std::string& s);
Result<RewardDensity> ParseRewardDensity(const std::string& s);
Result<Distractor> ParseDistractor(const std::string& s);
Result<Centring> ParseCentring(const std::string& s);
Result<Augmentation> ParseAugmentation(const std::string& s);

/// The pipeline settings a run applies to a task; part of the run's identity.
struct Pipeline {
  Distractor distractor = Distractor::kNone;
  Centring centring = Centring::kCentred;
  Augmentation augmentation = Augmentation::kNone;

  bool operator==(const Pipeline& o) const {
    return distractor == o.distractor && centring == o.centring && augmentation == o.augmentation;
  }
};

/// How a task's raw episode return becomes a normalised score: (x − random)/(reference − random).
struct Normalisation {
  double random = 0.0;
  double reference = 1.0;
  std::string source;  ///< where the two numbers come from, recorded in reports

  /// The normalised score of one return.
  double Apply(double raw) const { return (raw - random) / (reference - random); }
};

/// A task's fixed properties: the tags categories select on.
struct TaskInfo {
  std::string name;   ///< "dmc/cartpole-swingup", "ale/Alien"
  std::string suite;  ///< "dmc", "ale"
  ActionType action_type = ActionType::kContinuous;
  RewardDensity reward_density = RewardDensity::kDense;
  std::vector<std::string> groups;  ///< finer labels, e.g. Atari taxonomy "human-optimal"
  Normalisation normalisation;
  /// Registered by a user (`tasks register`) rather than compiled in; such a task in a suite a
  /// cell has no instance of is matched by the cell's instances' task predicates.
  bool registered = false;
};

/// The properties of one run that decide its category membership.
struct RunProperties {
  const TaskInfo* task = nullptr;
  Pipeline pipeline;
};

}  // namespace eh::categories
