// Experience replay that stores each frame once: frame stacks and n-step returns are assembled
// when a batch is sampled, so memory is about capacity × one frame's bytes.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "agents/common/state_file.h"
#include "common/status.h"
#include "suites/environment.h"

namespace eh::agents {

/// Sizes of what the buffer stores per environment step.
struct ReplayOptions {
  int64_t capacity = 100000;  ///< slots: one per stored frame (one per step, one per episode start)
  int frame_stack = 3;        ///< frames per observation (pixels only)
  int frame_channels = 3;     ///< channels of one frame
  int height = 0;             ///< 0 with width 0 = no pixels stored
  int width = 0;
  int state_dim = 0;   ///< low-dimensional state length (0 = none stored)
  int action_dim = 1;  ///< floats per action (1 for a discrete action index)
  /// Also store each frame's relevance mask (height × width bytes; pixels only), for learners
  /// that weight their losses by it.
  bool mask = false;
};

/// The agent steps (decisions) a budget of `env_steps` environment steps allows when each
/// decision is repeated `action_repeat` times, rounded up; 0 (no budget) stays 0.
int64_t AgentSteps(int64_t env_steps, int action_repeat);

/// Ring slots that hold `transitions` transitions without overwriting any when every episode
/// lasts at least `episode_steps` agent steps: one per transition, one per episode start, two
/// spare.
int64_t SlotsFor(int64_t transitions, int64_t episode_steps);

/// A sampled batch, laid out for direct use as tensors (row-major, batch first).
struct ReplayBatch {
  int size = 0;
  std::vector<uint8_t> obs;       ///< [size, frame_stack*channels, h, w]
  std::vector<uint8_t> next_obs;  ///< same shape: the observation n steps later
  std::vector<float> state;       ///< [size, state_dim]
  std::vector<float> next_state;  ///< [size, state_dim]
  std::vector<float> action;      ///< [size, action_dim]
  std::vector<float> reward;      ///< n-step discounted reward sum
  std::vector<float> discount;    ///< bootstrap factor: γ^m × env discounts (0 after termination)
  std::vector<int64_t> index;     ///< sample ids, for priority updates (prioritised replay)
  std::vector<uint8_t> next_mask;  ///< with ReplayOptions::mask: [size, frame_stack, h, w]
  /// GatherSequence's steps: the k-step latent rollouts of the multi-step learners read the
  /// observations, actions and rewards of the horizon steps after each sample (0: none).
  int horizon = 0;
  std::vector<uint8_t> seq_obs;     ///< [horizon, size, frame_stack*channels, h, w]: o_{t+1..t+K}
  std::vector<float> seq_state;     ///< [horizon, size, state_dim]: s_{t+1..t+K}
  std::vector<float> seq_action;    ///< [horizon, size, action_dim]: a_t..a_{t+K-1}
  std::vector<float> seq_reward;    ///< [horizon, size]: r_t..r_{t+K-1}
  std::vector<float> seq_discount;  ///< [horizon, size]: the env discounts of those steps
  /// [horizon, size]: 1 where step k is in the sample's episode and stored; 0 where the episode
  /// (or the buffer) ended first, and that step repeats the last one that was (SPR's
  /// same-trajectory mask).
  std::vector<float> seq_mask;
};

/// Ring of frames with per-step action, reward, discount and episode-start flags.
class ReplayBuffer {
 public:
  /// Validates `options` and allocates the whole ring up front (so its size is known).
  static Result<ReplayBuffer> Create(const ReplayOptions& options);

  /// Starts an episode at its first observation (its newest frame and state are stored).
  void BeginEpisode(const suites::Observation& first);

  /// Appends the step that took `action` (action_dim floats) and led to `next`.
  void Append(const float* action, float reward, float discount, const suites::Observation& next);

  /// Number of stored slots (frames).
  int64_t size() const { return count_; }

  /// Slots ever written: sample ids run from written() - size() to written() - 1.
  int64_t written() const { return written_; }

  /// Bytes allocated for the ring and its per-step arrays.
  size_t MemoryBytes() const;

  /// Whether a transition starting at sample id `id`, followed by horizon − 1 more steps of the
  /// same episode, can be sampled now.
  bool Valid(int64_t id, int horizon = 1) const;

  /// Draws `batch` sample ids uniformly among those Valid for `horizon`; kUnavailable while
  /// there are none.
  Result<std::vector<int64_t>> SampleIds(int batch, std::mt19937_64* rng, int horizon = 1) const;

  /// Assembles the n-step transitions starting at sample ids `ids` into `out`.
  void Gather(const std::vector<int64_t>& ids, int n_step, double gamma, ReplayBatch* out) const;

  /// The `horizon` steps after each of `ids` into out's seq_ fields: the observations after each
  /// step, the actions taken and the rewards received. Ids need only be Valid for one step: a
  /// step past the end of its episode (or of what is stored) repeats the sample's last step
  /// that is not, with seq_mask 0.
  void GatherSequence(const std::vector<int64_t>& ids, int horizon, ReplayBatch* out) const;

  /// SampleIds then Gather.
  Status Sample(int batch, int n_step, double gamma, std::mt19937_64* rng, ReplayBatch* out) const;

  /// The options the buffer was made with.
  const ReplayOptions& options() const { return opt_; }

  /// Bytes of one stored frame.
  size_t frame_bytes() const { return frame_bytes_; }

  /// Writes the buffer's contents into a checkpoint: the slots written so far (not the untouched
  /// rest of the ring), each frame once, as stored.
  void Save(StateWriter& out) const;

  /// Reads what Save wrote into a buffer made with the same options (kInvalidArgument if they
  /// differ: another budget or observation layout), leaving it as the saved one was.
  Status Load(StateReader& in);

 private:
  explicit ReplayBuffer(const ReplayOptions& options);

  int64_t Slot(int64_t id) const { return id % opt_.capacity; }
  void Store(const suites::Observation& obs, bool first);
  /// The frame_stack frames (of `bytes` each, from `ring`) that make the observation at slot
  /// id, oldest first.
  void StackInto(int64_t id, const std::vector<uint8_t>& ring, size_t bytes, uint8_t* out) const;
  void StackInto(int64_t id, uint8_t* out) const { StackInto(id, frames_, frame_bytes_, out); }

  ReplayOptions opt_;
  size_t frame_bytes_ = 0;
  int64_t written_ = 0;  ///< slots ever written; slot ids are 0..written_-1, the last count_ kept
  int64_t count_ = 0;
  std::vector<uint8_t> frames_;   ///< [capacity, channels, h, w]
  size_t mask_bytes_ = 0;         ///< h × w with ReplayOptions::mask, else 0
  std::vector<uint8_t> masks_;    ///< [capacity, h, w]
  std::vector<float> states_;     ///< [capacity, state_dim]
  std::vector<float> actions_;    ///< [capacity, action_dim]: the action that led into the slot
  std::vector<float> rewards_;    ///< reward of the step that led into the slot
  std::vector<float> discounts_;  ///< discount of the step that led into the slot
  std::vector<uint8_t> first_;    ///< 1 if the slot starts an episode
};

}  // namespace eh::agents
