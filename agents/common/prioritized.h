// Proportional prioritised replay (Schaul et al. 2016) over the frame-once ReplayBuffer: one
// sum-tree leaf per ring slot holds the priority^ω of the transition that starts there.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "agents/common/replay.h"
#include "agents/common/state_file.h"
#include "agents/common/sum_tree.h"
#include "common/status.h"

namespace eh::agents {

/// Samples ReplayBuffer ids in proportion to priority^exponent, with importance weights.
class PrioritySampler {
 public:
  /// A sampler for a buffer of `capacity` slots; `exponent` is ω (0 = uniform).
  PrioritySampler(int64_t capacity, double exponent);

  /// Call after ReplayBuffer::BeginEpisode: the slot just written no longer starts the
  /// transition it held, so that transition leaves the tree.
  void OnBeginEpisode(const ReplayBuffer& replay);

  /// Call after ReplayBuffer::Append: the newest slot's old transition leaves the tree and the
  /// transition that just became complete enters at the largest priority seen so far (so every
  /// transition is replayed at least about once, as in Schaul et al.).
  void OnAppend(const ReplayBuffer& replay);

  /// Draws `batch` valid ids, one from each of `batch` equal slices of the total priority
  /// (stratified), and their importance weights (N·P(i))^−β divided by the batch's largest.
  /// kUnavailable while nothing valid is stored.
  Status Sample(const ReplayBuffer& replay, int batch, double beta, std::mt19937_64* rng,
                std::vector<int64_t>* ids, std::vector<float>* weights) const;

  /// Sets the priorities of sampled `ids` (raw, before the exponent; e.g. their losses). Ids
  /// whose slot has been overwritten since they were sampled are skipped.
  void Update(const ReplayBuffer& replay, const std::vector<int64_t>& ids,
              const std::vector<float>& priorities);

  /// The stored priority^ω of the transition starting at sample id `id` (0 if none).
  double Weight(const ReplayBuffer& replay, int64_t id) const;

  /// The largest raw priority given so far (new transitions enter with it); starts at 1.
  double max_priority() const { return max_priority_; }

  /// Writes the priorities (the whole tree) and the largest priority into a checkpoint.
  void Save(StateWriter& out) const;

  /// Reads what Save wrote into a sampler of the same capacity (kInvalidArgument otherwise).
  Status Load(StateReader& in);

 private:
  int64_t SlotOf(const ReplayBuffer& replay, int64_t id) const {
    return id % replay.options().capacity;
  }

  SumTree tree_;
  double exponent_;
  double max_priority_ = 1.0;
};

}  // namespace eh::agents
