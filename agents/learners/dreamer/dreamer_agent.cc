#include "agents/learners/dreamer/dreamer_agent.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstring>
#include <random>
#include <string_view>
#include <vector>

#include "agents/common/augment.h"
#include "agents/common/loss_means.h"
#include "agents/common/replay.h"
#include "agents/common/state_file.h"
#include "agents/learners/common/acting_input.h"
#include "agents/learners/common/agent_state.h"
#include "agents/learners/common/learner_agent.h"
#include "agents/learners/common/torch_setup.h"
#include "agents/learners/dreamer/dreamer_learner.h"

namespace eh::agents {
namespace {

class DreamerAgent final : public LearnerAgent<dreamer::Learner>, public ModelViews {
 public:
  DreamerAgent(const AgentContext& ctx, DreamerFlavour flavour, const dreamer::Hyper& h,
               const dreamer::Shapes& shapes, torch::Device device, ReplayBuffer replay,
               const Augmenter& augmenter)
      : LearnerAgent(kDreamerFlavourNames.ToString(flavour), kDreamerFlavourNames.ToString(flavour),
                     ctx),
        spec_(ctx.env),
        h_(h),
        shapes_(shapes),
        device_(device),
        repeat_(std::max(1, ctx.env.action_repeat)),
        learner_(shapes, flavour, h, device, ctx.seed),
        replay_(std::move(replay)),
        augmenter_(augmenter),
        input_(label_, ctx.env.observation, true, 0, augmenter) {
    const auto& o = spec_.observation;
    raw_frame_ = ImageShape{1, o.channels, o.height, o.width};
    action_buf_.resize(static_cast<size_t>(shapes_.discrete ? 1 : shapes_.action_dim));
    ResetLatent();
  }

  Status BeginEpisode(uint64_t seed, Mode mode) override {
    // The recurrent state starts from zeros in every episode (dreamer.py resets it with the
    // environment); learning state spans episodes.
    ResetLatent();
    return LearnerAgent::BeginEpisode(seed, mode);
  }

  Status Act(const suites::Observation& obs, Mode mode, suites::Action* action) override {
    return GuardTorch(label_, "act", [&]() -> Status {
      EH_TRY(input_.Check(obs));
      const bool explore = mode == Mode::kExplore;
      if (explore && steps_ * repeat_ < h_.prefill) return RandomAction(action);
      auto a = learner_.Act(input_.Tensor(obs, augmenter_), prev_action_, explore, &latent_);
      if (explore) a = learner_.Explore(a, dreamer::ExplorationAmount(h_, steps_ * repeat_));
      prev_action_ = a.detach().to(torch::kCPU).contiguous();
      WriteAction(prev_action_, action);
      return {};
    });
  }

  Status Observe(const Transition& t) override {
    return GuardTorch(label_, "observe", [&]() -> Status {
      if (!episode_started_) {
        EH_TRY(input_.Check(t.observation));
        replay_.BeginEpisode(t.observation);
        episode_started_ = true;
      }
      EH_TRY(input_.Check(t.next_observation));
      EH_TRY(StoredAction(t.action, action_buf_.data()));
      replay_.Append(action_buf_.data(), static_cast<float>(t.reward),
                     static_cast<float>(t.discount), t.next_observation);
      if (t.last) episode_started_ = false;
      ++steps_;
      return MaybeTrain();
    });
  }

  // The frames through the acting view (the centre crop under crop), the actions as the replay
  // stores them (one-hot for discrete ones), and the learner's decoded rows.
  Result<std::vector<ModelView>> Views(const std::vector<suites::Observation>& frames,
                                       const std::vector<suites::Action>& actions) override {
    std::vector<ModelView> rows;
    Status made = GuardTorch(label_, "views", [&]() -> Status {
      if (frames.empty() || actions.size() != frames.size()) {
        return Fail(ErrorCode::kInvalidArgument,
                    fmt::format("{}: views need one action per frame ({} frames, {} actions)",
                                label_, frames.size(), actions.size()));
      }
      const auto t = static_cast<int64_t>(frames.size());
      const int64_t side = shapes_.size;
      const auto stored_dim = static_cast<int64_t>(action_buf_.size());
      auto obs = torch::empty({t, 1, shapes_.channels, side, side}, torch::kUInt8);
      // As the replay stores them; the first frame's (none led to it) stays zero.
      std::vector<float> stored(static_cast<size_t>(t * stored_dim), 0.0F);
      for (int64_t i = 0; i < t; ++i) {
        const auto k = static_cast<size_t>(i);
        EH_TRY(input_.Check(frames[k]));
        obs[i].copy_(input_.Tensor(frames[k], augmenter_));
        if (i > 0) EH_TRY(StoredAction(actions[k], stored.data() + i * stored_dim));
      }
      auto act = ModelActions(torch::from_blob(stored.data(), {t, 1, stored_dim}, torch::kFloat));
      // The first frame's action is zeros for discrete actions too (the reset's, as dreamer.py's).
      act[0].zero_();
      for (const auto& [name, images] : learner_.Views(obs, act)) {
        ModelView row{name,
                      static_cast<int>(images.size(1)),
                      static_cast<int>(images.size(2)),
                      static_cast<int>(images.size(3)),
                      {}};
        const auto bytes = static_cast<size_t>(images[0].numel());
        for (int64_t i = 0; i < t; ++i) {
          const auto* p = images[i].contiguous().data_ptr<uint8_t>();
          row.images.emplace_back(p, p + bytes);
        }
        rows.push_back(std::move(row));
      }
      return {};
    });
    EH_TRY(made);
    return rows;
  }

 private:
  // Everything the next episode depends on: the step counters, the replay buffer, the agent's
  // generator and the learner; the training-round counters are the family's own sections, after
  // the replay. The recurrent acting state is reset at every episode start, and checkpoints are
  // taken between episodes.
  AgentState<dreamer::Learner> State() override {
    return {Counters(), &replay_, &learner_,
            [this](StateWriter& out) {
              out.PutValue("rounds", rounds_);
              out.PutValue("last_train", last_train_);
            },
            [this](StateReader& in) -> Status {
              EH_TRY(in.GetValue("rounds", &rounds_));
              return in.GetValue("last_train", &last_train_);
            }};
  }

  // `a` as the replay stores it: the action's index for discrete actions, else each component
  // scaled to [-1, 1] from the spec's box.
  Status StoredAction(const suites::Action& a, float* out) const {
    if (shapes_.discrete) {
      if (a.discrete < 0 || a.discrete >= shapes_.action_dim) {
        return Fail(ErrorCode::kAgent, fmt::format("{}: action {} outside 0..{}", label_,
                                                   a.discrete, shapes_.action_dim - 1));
      }
      out[0] = static_cast<float>(a.discrete);
      return {};
    }
    for (size_t k = 0; k < static_cast<size_t>(shapes_.action_dim); ++k) {
      out[k] = ToUnitAction(spec_.action, k, a.continuous[k]);
    }
    return {};
  }

  // Stored actions [T, B, stored] (indices for discrete actions) as the model reads them, on its
  // device: one-hot for discrete actions, the [-1, 1] components otherwise. A copy, so the
  // stored buffer may change after.
  torch::Tensor ModelActions(const torch::Tensor& stored) const {
    if (shapes_.discrete) {
      return torch::one_hot(stored.squeeze(-1).to(torch::kLong), shapes_.action_dim)
          .to(torch::kFloat)
          .to(device_);
    }
    return stored.clone().to(device_);
  }

  void ResetLatent() {
    latent_ = learner_.InitialState();
    prev_action_ = torch::zeros({1, shapes_.action_dim});
  }

  // Uniform-random actions while the replay is prefilled (dreamer.py's random agent).
  Status RandomAction(suites::Action* action) {
    if (shapes_.discrete) {
      action->discrete = std::uniform_int_distribution<int>(0, shapes_.action_dim - 1)(rng_);
      return {};
    }
    std::uniform_real_distribution<float> u(-1.0F, 1.0F);
    auto a = torch::empty({1, shapes_.action_dim});
    for (int i = 0; i < shapes_.action_dim; ++i) a[0][i] = u(rng_);
    WriteAction(a, action);
    return {};
  }

  // An action in [-1, 1]^A (or one-hot) into the environment's units.
  void WriteAction(const torch::Tensor& a, suites::Action* action) const {
    if (shapes_.discrete) {
      action->discrete = static_cast<int>(a.argmax(-1).item<int64_t>());
      return;
    }
    const float* p = a.data_ptr<float>();
    action->continuous.resize(static_cast<size_t>(shapes_.action_dim));
    for (size_t k = 0; k < action->continuous.size(); ++k) {
      action->continuous[k] = FromUnitAction(spec_.action, k, p[k]);
    }
  }

  // dreamer.py's schedule in environment steps: after the prefill, a round every train_every
  // steps (the first as soon as the prefill ends), pretrain updates in the first, train_steps in
  // the others. A round waits while no stored episode holds a whole sequence.
  Status MaybeTrain() {
    const int64_t env_steps = steps_ * repeat_;
    if (env_steps < h_.prefill) return {};
    if (rounds_ > 0 && env_steps - last_train_ < h_.train_every) return {};
    const int updates = rounds_ == 0 ? h_.pretrain : h_.train_steps;
    for (int u = 0; u < updates; ++u) {
      EH_ASSIGN_OR_RETURN(const bool updated, UpdateOnce());
      if (!updated) return {};
    }
    last_train_ = env_steps;
    ++rounds_;
    return {};
  }

  // One batch of sequences and one update; false while there is no whole sequence to sample.
  Result<bool> UpdateOnce() {
    auto ids = replay_.SampleIds(h_.batch_size, &rng_, h_.batch_length);
    if (!ids) return false;
    const int n = h_.batch_size, len = h_.batch_length;
    replay_.GatherSequence(*ids, len, &batch_);
    // Sequence-major [n, len·C, h, w], so the augmentation draws one transform per sequence and
    // applies it to all of its frames alike.
    const size_t fb = raw_frame_.bytes();
    seq_major_.resize(static_cast<size_t>(n) * static_cast<size_t>(len) * fb);
    for (int j = 0; j < len; ++j) {
      for (int i = 0; i < n; ++i) {
        std::memcpy(seq_major_.data() + (static_cast<size_t>(i) * len + j) * fb,
                    batch_.seq_obs.data() + (static_cast<size_t>(j) * n + i) * fb, fb);
      }
    }
    const ImageShape in{n, len * raw_frame_.c, raw_frame_.h, raw_frame_.w};
    const ImageShape out = augmenter_.OutputShape(in);
    aug_.resize(out.bytes());
    augmenter_.Train(seq_major_.data(), in, aug_.data(), &rng_);
    dreamer::Batch b;
    const int64_t s = shapes_.size;
    b.obs = torch::from_blob(aug_.data(), {n, len, shapes_.channels, s, s}, torch::kUInt8)
                .permute({1, 0, 2, 3, 4})
                .contiguous()
                .to(device_);
    b.action = ModelActions(torch::from_blob(batch_.seq_action.data(),
                                             {len, n, static_cast<int64_t>(action_buf_.size())},
                                             torch::kFloat));
    b.reward =
        torch::from_blob(batch_.seq_reward.data(), {len, n}, torch::kFloat).clone().to(device_);
    b.discount =
        torch::from_blob(batch_.seq_discount.data(), {len, n}, torch::kFloat).clone().to(device_);
    RecordLosses(learner_.Update(b));
    return true;
  }

  void RecordLosses(const dreamer::Losses& l) {
    loss_means_.AddUpdate({{"model", l.model},
                           {"kl", l.kl},
                           {"image", l.image},
                           {"reward", l.reward},
                           {"pcont", l.pcont},
                           {"actor", l.actor},
                           {"value", l.value},
                           {"disen_kl", l.disen_kl},
                           {"disen_image", l.disen_image},
                           {"disen_reward", l.disen_reward}});
  }

  suites::EnvSpec spec_;
  dreamer::Hyper h_;
  dreamer::Shapes shapes_;
  torch::Device device_;
  int64_t repeat_;  ///< environment steps per agent step: the references count steps in those
  dreamer::Learner learner_;
  ReplayBuffer replay_;
  Augmenter augmenter_;
  ActingInput input_;
  ImageShape raw_frame_;
  int64_t rounds_ = 0;      ///< training rounds done
  int64_t last_train_ = 0;  ///< environment steps at the last round
  dreamer::LatentState latent_;
  torch::Tensor prev_action_;
  ReplayBatch batch_;
  std::vector<uint8_t> seq_major_, aug_;
  std::vector<float> action_buf_;
};

Result<std::unique_ptr<Agent>> Make(const AgentContext& ctx, DreamerFlavour flavour) {
  const std::string name(kDreamerFlavourNames.ToString(flavour));
  dreamer::Hyper h = dreamer::InfoOf(flavour).defaults();
  EH_TRY(dreamer::ApplyConfig(ctx.config, &h, flavour));
  EH_ASSIGN_OR_RETURN(const torch::Device device, PrepareTorch(name, ctx));
  const auto& env = ctx.env;
  const auto& o = env.observation;
  if (!o.has_pixels) return LearnsFromPixelsOnly(name, dreamer::kPixelsOnlyBecause);
  AugmentSpec aug_spec;
  aug_spec.kind = ctx.augmentation;
  aug_spec.crop_size = dreamer::kImageSize;
  Augmenter augmenter(aug_spec);
  const bool discrete = env.action.type == categories::ActionType::kDiscrete;
  ReplayOptions ro;
  ro.action_dim = discrete ? 1 : env.action.dim;
  EH_ASSIGN_OR_RETURN(const InputLayout layout, LayoutInput(name, o, augmenter, &ro));
  if (o.frame_stack != dreamer::kFrameStack || o.channels != 3) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("{}: needs one RGB frame per observation (got {} channels in a stack "
                            "of {})",
                            name, o.channels, o.frame_stack));
  }
  if (layout.height != dreamer::kImageSize || layout.width != dreamer::kImageSize) {
    return Fail(
        ErrorCode::kInvalidArgument,
        fmt::format("{}: needs {}x{} frames after the augmentation (got {}x{}); leave "
                    "--size unset and the cell renders them at that size",
                    name, dreamer::kImageSize, dreamer::kImageSize, layout.width, layout.height));
  }
  dreamer::Shapes shapes;
  shapes.channels = 3;
  shapes.discrete = discrete;
  shapes.action_dim = discrete ? env.action.num_actions : env.action.dim;
  const int64_t budget = AgentSteps(ctx.budget_steps, env.action_repeat);
  const int64_t per_episode = env.max_env_steps / std::max(1, env.action_repeat);
  ro.capacity =
      budget > 0 ? std::min(h.replay_capacity, SlotsFor(budget, per_episode)) : h.replay_capacity;
  EH_ASSIGN_OR_RETURN(ReplayBuffer replay, ReplayBuffer::Create(ro));
  return std::unique_ptr<Agent>(std::make_unique<DreamerAgent>(ctx, flavour, h, shapes, device,
                                                               std::move(replay), augmenter));
}

}  // namespace

Result<std::unique_ptr<Agent>> MakeDreamerAgent(const AgentContext& context,
                                                DreamerFlavour flavour) {
  return MakeGuarded(kDreamerFlavourNames.ToString(flavour),
                     [&] { return Make(context, flavour); });
}

}  // namespace eh::agents
