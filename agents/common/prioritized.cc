#include "agents/common/prioritized.h"

#include <algorithm>
#include <cmath>

namespace eh::agents {

PrioritySampler::PrioritySampler(int64_t capacity, double exponent)
    : tree_(capacity), exponent_(exponent) {}

void PrioritySampler::OnBeginEpisode(const ReplayBuffer& replay) {
  tree_.Set(SlotOf(replay, replay.written() - 1), 0.0);
}

void PrioritySampler::OnAppend(const ReplayBuffer& replay) {
  const int64_t newest = replay.written() - 1;
  tree_.Set(SlotOf(replay, newest), 0.0);
  // The transition starting one slot back now has its next observation (Append never follows
  // an episode's last slot without a BeginEpisode in between, so it is the same episode).
  tree_.Set(SlotOf(replay, newest - 1), std::pow(max_priority_, exponent_));
}

double PrioritySampler::Weight(const ReplayBuffer& replay, int64_t id) const {
  if (id < replay.written() - replay.size() || id >= replay.written()) return 0.0;
  return tree_.Get(SlotOf(replay, id));
}

Status PrioritySampler::Sample(const ReplayBuffer& replay, int batch, double beta,
                               std::mt19937_64* rng, std::vector<int64_t>* ids,
                               std::vector<float>* weights) const {
  const double total = tree_.Total();
  if (total <= 0 || batch < 1) return Fail(ErrorCode::kUnavailable, "replay: nothing to sample");
  const int64_t cap = replay.options().capacity;
  const int64_t newest = replay.written() - 1;
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  ids->clear();
  weights->clear();
  const double slice = total / batch;
  double max_w = 0;
  std::vector<double> probs;
  for (int i = 0; i < batch; ++i) {
    // A leaf's slot maps to the newest id stored there. Rare invalid picks (a pixel stack whose
    // older frames were overwritten at the ring's oldest end) are redrawn, first in the same
    // slice, then anywhere.
    int64_t id = -1;
    for (int tries = 0; tries < 64 && id < 0; ++tries) {
      const double mass =
          std::min(tries < 16 ? (i + unit(*rng)) * slice : unit(*rng) * total, total * (1 - 1e-12));
      const int64_t slot = tree_.Find(mass);
      if (slot >= cap || tree_.Get(slot) <= 0) continue;
      const int64_t candidate = slot + cap * ((newest - slot) / cap);
      if (replay.Valid(candidate)) id = candidate;
    }
    if (id < 0) return Fail(ErrorCode::kUnavailable, "replay: no valid transition stored yet");
    const double p = tree_.Get(SlotOf(replay, id)) / total;
    ids->push_back(id);
    probs.push_back(p);
  }
  const double n = static_cast<double>(replay.size());
  for (double p : probs) max_w = std::max(max_w, std::pow(n * p, -beta));
  for (double p : probs) weights->push_back(static_cast<float>(std::pow(n * p, -beta) / max_w));
  return {};
}

void PrioritySampler::Update(const ReplayBuffer& replay, const std::vector<int64_t>& ids,
                             const std::vector<float>& priorities) {
  const int64_t oldest = replay.written() - replay.size();
  for (size_t i = 0; i < ids.size() && i < priorities.size(); ++i) {
    if (ids[i] < oldest || ids[i] >= replay.written()) continue;
    const int64_t slot = SlotOf(replay, ids[i]);
    if (tree_.Get(slot) <= 0) continue;  // left the tree (e.g. overwritten and not yet complete)
    const double p = std::max(static_cast<double>(priorities[i]), 1e-8);
    max_priority_ = std::max(max_priority_, p);
    tree_.Set(slot, std::pow(p, exponent_));
  }
}

void PrioritySampler::Save(StateWriter& out) const {
  out.PutVector("priorities.tree", tree_.nodes());
  out.PutValue("priorities.max", max_priority_);
}

Status PrioritySampler::Load(StateReader& in) {
  std::vector<double> nodes;
  EH_TRY(in.GetVector("priorities.tree", &nodes, static_cast<int64_t>(tree_.nodes().size())));
  double max_priority = 0;
  EH_TRY(in.GetValue("priorities.max", &max_priority));
  if (!tree_.SetNodes(nodes)) {
    return Fail(ErrorCode::kInvalidArgument, "priorities: the checkpoint's tree has another size");
  }
  max_priority_ = max_priority;
  return {};
}

}  // namespace eh::agents
