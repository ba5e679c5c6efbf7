#include "agents/common/replay.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstring>
#include <string_view>

namespace eh::agents {

int64_t AgentSteps(int64_t env_steps, int action_repeat) {
  const int64_t repeat = std::max(1, action_repeat);
  return env_steps > 0 ? (env_steps + repeat - 1) / repeat : 0;
}

int64_t SlotsFor(int64_t transitions, int64_t episode_steps) {
  return transitions + transitions / std::max<int64_t>(1, episode_steps) + 2;
}

Result<ReplayBuffer> ReplayBuffer::Create(const ReplayOptions& o) {
  const bool pixels = o.height > 0 || o.width > 0;
  if (o.capacity < 2 || o.frame_stack < 1 || o.frame_channels < 1 || o.action_dim < 1 ||
      o.state_dim < 0 || (pixels && (o.height < 1 || o.width < 1)) ||
      (!pixels && o.state_dim == 0) || (o.mask && !pixels)) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("replay: bad options (capacity {}, stack {}, {}x{}x{}, state {}, "
                            "action {})",
                            o.capacity, o.frame_stack, o.frame_channels, o.height, o.width,
                            o.state_dim, o.action_dim));
  }
  return ReplayBuffer(o);
}

ReplayBuffer::ReplayBuffer(const ReplayOptions& o) : opt_(o) {
  const auto cap = static_cast<size_t>(o.capacity);
  frame_bytes_ = static_cast<size_t>(o.frame_channels) * static_cast<size_t>(o.height) *
                 static_cast<size_t>(o.width);
  frames_.resize(cap * frame_bytes_);
  if (o.mask) mask_bytes_ = static_cast<size_t>(o.height) * static_cast<size_t>(o.width);
  masks_.resize(cap * mask_bytes_);
  states_.resize(cap * static_cast<size_t>(o.state_dim));
  actions_.resize(cap * static_cast<size_t>(o.action_dim));
  rewards_.resize(cap);
  discounts_.resize(cap);
  first_.resize(cap);
}

size_t ReplayBuffer::MemoryBytes() const {
  return frames_.capacity() + masks_.capacity() + first_.capacity() +
         sizeof(float) * (states_.capacity() + actions_.capacity() + rewards_.capacity() +
                          discounts_.capacity());
}

void ReplayBuffer::Store(const suites::Observation& obs, bool first) {
  const auto slot = static_cast<size_t>(Slot(written_));
  if (frame_bytes_ > 0) {
    // The newest frame is the last frame_bytes of the stack (oldest first).
    std::memcpy(frames_.data() + slot * frame_bytes_,
                obs.pixels.data() + obs.pixels.size() - frame_bytes_, frame_bytes_);
  }
  if (mask_bytes_ > 0 && obs.mask.size() >= mask_bytes_) {
    std::memcpy(masks_.data() + slot * mask_bytes_, obs.mask.data() + obs.mask.size() - mask_bytes_,
                mask_bytes_);
  }
  for (int i = 0; i < opt_.state_dim; ++i) {
    states_[slot * static_cast<size_t>(opt_.state_dim) + static_cast<size_t>(i)] =
        static_cast<float>(obs.state[static_cast<size_t>(i)]);
  }
  first_[slot] = first ? 1 : 0;
  ++written_;
  count_ = std::min<int64_t>(count_ + 1, opt_.capacity);
}

void ReplayBuffer::BeginEpisode(const suites::Observation& first) {
  Store(first, true);
  const auto slot = static_cast<size_t>(Slot(written_ - 1));
  rewards_[slot] = 0;
  discounts_[slot] = 1;
}

void ReplayBuffer::Append(const float* action, float reward, float discount,
                          const suites::Observation& next) {
  const auto slot = static_cast<size_t>(Slot(written_));
  std::memcpy(actions_.data() + slot * static_cast<size_t>(opt_.action_dim), action,
              sizeof(float) * static_cast<size_t>(opt_.action_dim));
  rewards_[slot] = reward;
  discounts_[slot] = discount;
  Store(next, false);
}

// A sample id is the slot of the transition's first observation; the transition needs the next
// slot (same episode) and, for pixels, frame_stack-1 older frames of the same episode unless the
// episode starts within them (then its first frame repeats, as the environment's stack does).
// A sequence of `horizon` steps needs the slots id + 1 .. id + horizon, none starting an episode.
bool ReplayBuffer::Valid(int64_t id, int horizon) const {
  const int64_t oldest = written_ - count_;
  if (id < oldest || id + horizon >= written_) return false;
  for (int64_t j = 1; j <= horizon; ++j) {
    if (first_[static_cast<size_t>(Slot(id + j))]) return false;
  }
  if (frame_bytes_ == 0) return true;
  for (int64_t back = 0; back < opt_.frame_stack - 1; ++back) {
    if (first_[static_cast<size_t>(Slot(id - back))]) return true;
    if (id - back - 1 < oldest) return false;
  }
  return true;
}

Result<std::vector<int64_t>> ReplayBuffer::SampleIds(int batch, std::mt19937_64* rng,
                                                     int horizon) const {
  horizon = std::max(horizon, 1);
  if (count_ < horizon + 1)
    return Fail(ErrorCode::kUnavailable, "replay: no transition stored yet");
  std::uniform_int_distribution<int64_t> pick(written_ - count_, written_ - 1 - horizon);
  std::vector<int64_t> ids;
  ids.reserve(static_cast<size_t>(batch));
  // Invalid ids (episode ends, overwritten stacks) are a small fraction: rejection is cheap.
  int64_t tries = 0;
  while (static_cast<int>(ids.size()) < batch) {
    const int64_t id = pick(*rng);
    if (Valid(id, horizon)) ids.push_back(id);
    if (++tries > 1000 * static_cast<int64_t>(batch) + 1000) {
      return Fail(ErrorCode::kUnavailable, "replay: no valid transition stored yet");
    }
  }
  return ids;
}

void ReplayBuffer::StackInto(int64_t id, const std::vector<uint8_t>& ring, size_t bytes,
                             uint8_t* out) const {
  // Oldest frame first; frames before the episode start repeat its first frame.
  int64_t src = id;
  for (int k = opt_.frame_stack - 1; k >= 0; --k) {
    std::memcpy(out + static_cast<size_t>(k) * bytes,
                ring.data() + static_cast<size_t>(Slot(src)) * bytes, bytes);
    if (!first_[static_cast<size_t>(Slot(src))]) --src;
  }
}

void ReplayBuffer::Gather(const std::vector<int64_t>& ids, int n_step, double gamma,
                          ReplayBatch* out) const {
  const auto n = ids.size();
  const size_t stack_bytes = frame_bytes_ * static_cast<size_t>(opt_.frame_stack);
  const auto sd = static_cast<size_t>(opt_.state_dim);
  const auto ad = static_cast<size_t>(opt_.action_dim);
  out->size = static_cast<int>(n);
  out->obs.resize(n * stack_bytes);
  out->next_obs.resize(n * stack_bytes);
  out->state.resize(n * sd);
  out->next_state.resize(n * sd);
  out->action.resize(n * ad);
  out->reward.resize(n);
  out->discount.resize(n);
  out->index = ids;
  const size_t mask_stack = mask_bytes_ * static_cast<size_t>(opt_.frame_stack);
  out->next_mask.resize(n * mask_stack);
  for (size_t i = 0; i < n; ++i) {
    const int64_t id = ids[i];
    // Walk up to n steps within the episode, stopping at a termination or the newest slot.
    int64_t end = id;
    double ret = 0;
    double disc = 1;
    for (int m = 0; m < n_step; ++m) {
      const int64_t next = end + 1;
      if (next >= written_ || first_[static_cast<size_t>(Slot(next))]) break;
      ret += disc * rewards_[static_cast<size_t>(Slot(next))];
      disc *= gamma * discounts_[static_cast<size_t>(Slot(next))];
      end = next;
      if (disc == 0) break;
    }
    out->reward[i] = static_cast<float>(ret);
    out->discount[i] = static_cast<float>(disc);
    std::memcpy(out->action.data() + i * ad,
                actions_.data() + static_cast<size_t>(Slot(id + 1)) * ad, sizeof(float) * ad);
    if (sd > 0) {
      std::memcpy(out->state.data() + i * sd, states_.data() + static_cast<size_t>(Slot(id)) * sd,
                  sizeof(float) * sd);
      std::memcpy(out->next_state.data() + i * sd,
                  states_.data() + static_cast<size_t>(Slot(end)) * sd, sizeof(float) * sd);
    }
    if (frame_bytes_ > 0) {
      StackInto(id, out->obs.data() + i * stack_bytes);
      StackInto(end, out->next_obs.data() + i * stack_bytes);
    }
    if (mask_bytes_ > 0)
      StackInto(end, masks_, mask_bytes_, out->next_mask.data() + i * mask_stack);
  }
}

void ReplayBuffer::GatherSequence(const std::vector<int64_t>& ids, int horizon,
                                  ReplayBatch* out) const {
  const auto n = ids.size();
  const auto k = static_cast<size_t>(horizon);
  const size_t stack_bytes = frame_bytes_ * static_cast<size_t>(opt_.frame_stack);
  const auto sd = static_cast<size_t>(opt_.state_dim);
  const auto ad = static_cast<size_t>(opt_.action_dim);
  out->horizon = horizon;
  out->seq_obs.resize(k * n * stack_bytes);
  out->seq_state.resize(k * n * sd);
  out->seq_action.resize(k * n * ad);
  out->seq_reward.resize(k * n);
  out->seq_discount.resize(k * n);
  out->seq_mask.assign(k * n, 1.0f);
  for (size_t i = 0; i < n; ++i) {
    // Step j of sample i led from slot id + j into slot id + j + 1, which holds its action,
    // its reward and the observation after it; past an episode start or the newest slot, the
    // sample keeps its last step that is in the episode.
    int64_t step = ids[i];
    bool in_episode = true;
    for (size_t j = 0; j < k; ++j) {
      const int64_t next = ids[i] + static_cast<int64_t>(j) + 1;
      in_episode = in_episode && next < written_ && !first_[static_cast<size_t>(Slot(next))];
      if (in_episode) {
        step = next;
      } else {
        out->seq_mask[j * n + i] = 0.0f;
      }
      const auto slot = static_cast<size_t>(Slot(step));
      const size_t row = j * n + i;
      std::memcpy(out->seq_action.data() + row * ad, actions_.data() + slot * ad,
                  sizeof(float) * ad);
      out->seq_reward[row] = rewards_[slot];
      out->seq_discount[row] = discounts_[slot];
      if (sd > 0) {
        std::memcpy(out->seq_state.data() + row * sd, states_.data() + slot * sd,
                    sizeof(float) * sd);
      }
      if (frame_bytes_ > 0) StackInto(step, out->seq_obs.data() + row * stack_bytes);
    }
  }
}

Status ReplayBuffer::Sample(int batch, int n_step, double gamma, std::mt19937_64* rng,
                            ReplayBatch* out) const {
  auto ids = SampleIds(batch, rng);
  EH_TRY(ids);
  Gather(*ids, n_step, gamma, out);
  return {};
}

namespace {

// The options that shape the ring, as one comparable record.
struct RingShape {
  int64_t capacity;
  int32_t frame_stack, frame_channels, height, width, state_dim, action_dim;
};

RingShape ShapeOf(const ReplayOptions& o) {
  return {o.capacity, o.frame_stack, o.frame_channels, o.height,
          o.width,    o.state_dim,   o.action_dim};
}

}  // namespace

void ReplayBuffer::Save(StateWriter& out) const {
  out.PutValue("replay.shape", ShapeOf(opt_));
  out.PutValue("replay.written", written_);
  out.PutValue("replay.count", count_);
  // Slots fill from 0 up before the ring wraps: min(written, capacity) of them hold data.
  const int64_t used = std::min(written_, opt_.capacity);
  const auto n = static_cast<size_t>(used);
  out.Put("replay.frames", frames_.data(), n * frame_bytes_);
  out.Put("replay.states", states_.data(), n * static_cast<size_t>(opt_.state_dim) * sizeof(float));
  out.Put("replay.actions", actions_.data(),
          n * static_cast<size_t>(opt_.action_dim) * sizeof(float));
  out.Put("replay.rewards", rewards_.data(), n * sizeof(float));
  out.Put("replay.discounts", discounts_.data(), n * sizeof(float));
  out.Put("replay.first", first_.data(), n);
  // Only mask-storing buffers write this section, so other checkpoints keep their layout.
  if (mask_bytes_ > 0) out.Put("replay.masks", masks_.data(), n * mask_bytes_);
}

Status ReplayBuffer::Load(StateReader& in) {
  RingShape shape{};
  EH_TRY(in.GetValue("replay.shape", &shape));
  const RingShape mine = ShapeOf(opt_);
  if (std::memcmp(&shape, &mine, sizeof(shape)) != 0) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("replay: the checkpoint's buffer has capacity {} and frames {}x{}x{}, "
                            "this one {} and {}x{}x{}",
                            shape.capacity, shape.frame_channels, shape.height, shape.width,
                            mine.capacity, mine.frame_channels, mine.height, mine.width));
  }
  int64_t written = 0, count = 0;
  EH_TRY(in.GetValue("replay.written", &written));
  EH_TRY(in.GetValue("replay.count", &count));
  if (written < 0 || count < 0 || count > written || count > opt_.capacity) {
    return Fail(ErrorCode::kInvalidArgument, "replay: the checkpoint's counters are inconsistent");
  }
  const int64_t used = std::min(written, opt_.capacity);
  // Every section is checked before any is copied in: a bad one leaves the buffer as made.
  struct Section {
    const char* tag;
    void* dst;
    size_t bytes;
    std::string_view src;
  };
  const auto n = static_cast<size_t>(used);
  Section sections[] = {
      {"replay.frames", frames_.data(), n * frame_bytes_, {}},
      {"replay.states",
       states_.data(),
       n * static_cast<size_t>(opt_.state_dim) * sizeof(float),
       {}},
      {"replay.actions",
       actions_.data(),
       n * static_cast<size_t>(opt_.action_dim) * sizeof(float),
       {}},
      {"replay.rewards", rewards_.data(), n * sizeof(float), {}},
      {"replay.discounts", discounts_.data(), n * sizeof(float), {}},
      {"replay.first", first_.data(), n, {}},
      {mask_bytes_ > 0 ? "replay.masks" : nullptr, masks_.data(), n * mask_bytes_, {}},
  };
  for (Section& sec : sections) {
    if (sec.tag == nullptr) continue;
    EH_ASSIGN_OR_RETURN(sec.src, in.Get(sec.tag));
    if (sec.src.size() != sec.bytes) {
      return Fail(ErrorCode::kInvalidArgument,
                  fmt::format("replay: section {} holds {} bytes, expected {}", sec.tag,
                              sec.src.size(), sec.bytes));
    }
  }
  for (const Section& sec : sections) {
    if (sec.tag != nullptr && sec.bytes > 0) std::memcpy(sec.dst, sec.src.data(), sec.bytes);
  }
  written_ = written;
  count_ = count;
  return {};
}

}  // namespace eh::agents
