#include "agents/learners/der/der_agent.h"

#include <fmt/format.h>

#include <algorithm>
#include <random>

#include "agents/common/augment.h"
#include "agents/common/loss_means.h"
#include "agents/common/prioritized.h"
#include "agents/common/replay.h"
#include "agents/common/state_file.h"
#include "agents/learners/common/acting_input.h"
#include "agents/learners/common/agent_state.h"
#include "agents/learners/common/learner_agent.h"
#include "agents/learners/common/torch_setup.h"
#include "agents/learners/der/der_learner.h"

namespace eh::agents {
namespace {

class DerAgent final : public LearnerAgent<der::Learner> {
 public:
  DerAgent(const AgentContext& ctx, DerFlavour flavour, const der::Hyper& h,
           const der::Shapes& shapes, torch::Device device, ReplayBuffer replay,
           const Augmenter& augmenter, int64_t budget_agent_steps)
      : LearnerAgent("der", kDerFlavourNames.ToString(flavour), ctx),
        spec_(ctx.env),
        h_(h),
        shapes_(shapes),
        heads_(der::InfoOf(flavour).encoder_loss == der::EncoderLoss::kHeads),
        curl_(der::InfoOf(flavour).encoder_loss == der::EncoderLoss::kContrastive),
        spr_(der::UsesSpr(flavour)),
        augment_(der::InfoOf(flavour).augments_training),
        device_(device),
        learner_(shapes, flavour, h, device, ctx.seed),
        sampler_(replay.options().capacity, h.priority_exponent),
        replay_(std::move(replay)),
        augmenter_(augmenter),
        input_("der", ctx.env.observation, shapes.pixels, shapes.state_dim, augmenter),
        budget_(budget_agent_steps) {
    const auto& o = spec_.observation;
    if (shapes_.pixels) raw_shape_ = ImageShape{1, o.channels, o.height, o.width};
  }

  Status Act(const suites::Observation& obs, Mode mode, suites::Action* action) override {
    return GuardTorch("der", "act", [&]() -> Status {
      if (auto st = input_.Check(obs); !st) return st;
      // DER explores with the noisy layers alone: fresh noise every agent step, acting greedily
      // under it; evaluation uses the layers' means. Networks without noise act ε-greedily
      // (ε is 0 for noisy ones but SPR's), the draw from the agent's own seeded stream; the
      // noise is still drawn anew on the steps ε picks, as Dopamine's agents do.
      const bool explore = mode == Mode::kExplore;
      if (explore) learner_.ResetNoise();
      const double epsilon = der::Epsilon(h_, steps_, !explore);
      if (epsilon > 0 && std::uniform_real_distribution<double>(0, 1)(rng_) < epsilon) {
        action->discrete = std::uniform_int_distribution<int>(0, shapes_.num_actions - 1)(rng_);
        return {};
      }
      action->discrete = learner_.Act(input_.Tensor(obs, augmenter_), explore);
      return {};
    });
  }

  Status Observe(const Transition& t) override {
    return GuardTorch("der", "observe", [&]() -> Status {
      if (!episode_started_) {
        if (auto st = input_.Check(t.observation); !st) return st;
        replay_.BeginEpisode(t.observation);
        sampler_.OnBeginEpisode(replay_);
        episode_started_ = true;
      }
      if (auto st = input_.Check(t.next_observation); !st) return st;
      if (t.action.discrete < 0 || t.action.discrete >= shapes_.num_actions) {
        return Fail(ErrorCode::kAgent, fmt::format("der: action {} outside 0..{}",
                                                   t.action.discrete, shapes_.num_actions - 1));
      }
      const float a = static_cast<float>(t.action.discrete);
      double r = t.reward;
      if (h_.reward_clip > 0) r = std::clamp(r, -h_.reward_clip, h_.reward_clip);
      replay_.Append(&a, static_cast<float>(r), static_cast<float>(t.discount), t.next_observation);
      sampler_.OnAppend(replay_);
      return CountAndTrain(t, h_.init_steps, h_.updates_per_step, [this] { return UpdateOnce(); });
    });
  }

 private:
  // Everything the next episode depends on: the step count (warm-up and β's schedule), the
  // replay buffer and its priorities (the family's own section, after the replay), the agent's
  // own generator and the learner's state.
  AgentState<der::Learner> State() override {
    return {Counters(), &replay_, &learner_, [this](StateWriter& out) { sampler_.Save(out); },
            [this](StateReader& in) { return sampler_.Load(in); }};
  }

  // β rises linearly from priority_weight at the first update to 1 at the end of the budget
  // (or stays priority_weight without annealing).
  double Beta() const {
    if (!h_.priority_anneal) return h_.priority_weight;
    const double span = static_cast<double>(std::max<int64_t>(1, budget_ - h_.init_steps));
    const double done = static_cast<double>(steps_ - h_.init_steps);
    return std::min(1.0, h_.priority_weight + (1.0 - h_.priority_weight) * done / span);
  }

  // Pixels of `raw` as a uint8 tensor under the training transform (a draw of the cell's
  // augmentation per sample), or under the evaluation one (identity, or the crop cell's centre
  // crop) when `train` is false.
  torch::Tensor Pixels(std::vector<uint8_t>& raw, std::vector<uint8_t>* out, int n, bool train) {
    ImageShape s = raw_shape_;
    s.n = n;
    out->resize(augmenter_.OutputShape(s).bytes());
    if (train) {
      augmenter_.Train(raw.data(), s, out->data(), &rng_);
    } else {
      augmenter_.Eval(raw.data(), s, out->data());
    }
    return torch::from_blob(out->data(), {n, shapes_.channels, shapes_.height, shapes_.width},
                            torch::kUInt8)
        .to(device_);
  }

  // A training batch's pixels: augmented, but for SPR**, which trains on the evaluation
  // transform.
  torch::Tensor Images(std::vector<uint8_t>& raw, std::vector<uint8_t>* out, int n) {
    return Pixels(raw, out, n, augment_);
  }

  torch::Tensor States(std::vector<float>& v, int n) {
    return torch::from_blob(v.data(), {n, shapes_.state_dim}, torch::kFloat).to(device_);
  }

  Status UpdateOnce() {
    if (auto st = sampler_.Sample(replay_, h_.batch_size, Beta(), &rng_, &ids_, &weights_); !st) {
      return st.error().code == ErrorCode::kUnavailable ? Status{} : st;
    }
    replay_.Gather(ids_, h_.n_step, h_.discount, &batch_);
    const int n = batch_.size;
    der::Batch b;
    if (curl_) {
      // curl_rainbow's agent.py: the RL loss on the observations as stored, the contrastive
      // loss on two independent augmentations of them.
      b.obs = Pixels(batch_.obs, &obs_aug_, n, false);
      b.next_obs = Pixels(batch_.next_obs, &next_aug_, n, false);
      b.view_q = Images(batch_.obs, &view_q_, n);
      b.view_k = Images(batch_.obs, &view_k_, n);
    } else if (shapes_.pixels) {
      b.obs = Images(batch_.obs, &obs_aug_, n);
      b.next_obs = Images(batch_.next_obs, &next_aug_, n);
    } else {
      b.obs = States(batch_.state, n);
      b.next_obs = States(batch_.next_state, n);
    }
    b.action =
        torch::from_blob(batch_.action.data(), {n}, torch::kFloat).to(torch::kLong).to(device_);
    b.reward = torch::from_blob(batch_.reward.data(), {n}, torch::kFloat).to(device_);
    b.discount = torch::from_blob(batch_.discount.data(), {n}, torch::kFloat).to(device_);
    b.weight = torch::from_blob(weights_.data(), {n}, torch::kFloat).to(device_);
    if (heads_) {
      // The heads learn one-step dynamics: the successor and reward of the same ids.
      replay_.Gather(ids_, 1, h_.discount, &batch1_);
      b.next1_obs =
          shapes_.pixels ? Images(batch1_.next_obs, &next1_aug_, n) : States(batch1_.next_state, n);
      b.reward1 = torch::from_blob(batch1_.reward.data(), {n}, torch::kFloat).to(device_);
    }
    if (spr_) {
      // The K observations after each sample, augmented each on its own draw, their actions and
      // which of them are still in the sample's episode.
      const int k = h_.jumps;
      replay_.GatherSequence(ids_, k, &batch_);
      if (shapes_.pixels) {
        b.seq_obs = Images(batch_.seq_obs, &seq_aug_, k * n)
                        .view({k, n, shapes_.channels, shapes_.height, shapes_.width});
      } else {
        b.seq_obs =
            torch::from_blob(batch_.seq_state.data(), {k, n, shapes_.state_dim}, torch::kFloat)
                .to(device_);
      }
      b.seq_action = torch::from_blob(batch_.seq_action.data(), {k, n}, torch::kFloat)
                         .to(torch::kLong)
                         .to(device_);
      b.seq_mask = torch::from_blob(batch_.seq_mask.data(), {k, n}, torch::kFloat).to(device_);
    }
    // from_blob tensors alias our buffers: Update finishes with them before they change.
    auto losses = learner_.Update(b);
    sampler_.Update(replay_, ids_, losses.priorities);
    loss_means_.BeginUpdate();
    loss_means_.Add("distributional", losses.distributional);
    if (heads_) {
      loss_means_.Add("transition", losses.transition);
      loss_means_.Add("reward", losses.reward);
    }
    if (curl_) loss_means_.Add("contrastive", losses.contrastive);
    if (spr_) loss_means_.Add("spr", losses.spr);
    return {};
  }

  suites::EnvSpec spec_;
  der::Hyper h_;
  der::Shapes shapes_;
  bool heads_;
  bool curl_;
  bool spr_;
  bool augment_;  ///< training batches augmented (all but SPR**)
  torch::Device device_;
  der::Learner learner_;
  PrioritySampler sampler_;
  ReplayBuffer replay_;
  Augmenter augmenter_;
  ActingInput input_;
  int64_t budget_;
  ImageShape raw_shape_;
  std::vector<int64_t> ids_;
  std::vector<float> weights_;
  ReplayBatch batch_, batch1_;
  std::vector<uint8_t> obs_aug_, next_aug_, next1_aug_, view_q_, view_k_, seq_aug_;
};

Result<std::unique_ptr<Agent>> Make(const AgentContext& ctx, DerFlavour flavour) {
  const auto& env = ctx.env;
  const char* name = kDerFlavourNames.ToString(flavour);
  if (env.action.type != categories::ActionType::kDiscrete || env.action.num_actions < 2) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("{}: needs a discrete action spec with at least 2 actions ({} has "
                            "{} actions); use sac or baseline for continuous control",
                            name, env.task, categories::ToString(env.action.type)));
  }
  der::Hyper h = der::HyperFor(flavour);
  EH_TRY(der::ApplyConfig(ctx.config, &h));
  EH_ASSIGN_OR_RETURN(const torch::Device device, PrepareTorch("der", ctx));

  const auto& o = env.observation;
  der::Shapes shapes;
  shapes.num_actions = env.action.num_actions;
  AugmentSpec aug_spec;
  aug_spec.kind = ctx.augmentation;
  Augmenter augmenter(aug_spec);
  ReplayOptions ro;
  ro.action_dim = 1;
  auto layout = LayoutInput("der", o, augmenter, &ro);
  EH_TRY(layout);
  ApplyLayout(*layout, &shapes);
  if (const char* why = der::InfoOf(flavour).pixels_only_because; *why != '\0' && !shapes.pixels) {
    return LearnsFromPixelsOnly(name, why);
  }
  // DER's two 5×5 stride-5 convolutions need 25 pixels a side; the Nature stack (8/4, 4/2, 3/1)
  // needs 36.
  const int min_side = h.nature_encoder ? 36 : 25;
  if (shapes.pixels && (shapes.height < min_side || shapes.width < min_side)) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("{}: images of {}x{} are too small for the {} encoder (at least "
                            "{}x{})",
                            name, shapes.height, shapes.width,
                            h.nature_encoder ? "Nature DQN" : "DER", min_side, min_side));
  }
  // replay_capacity counts transitions; arcade episodes can be short, so the ring holds
  // min(replay_capacity, budget) transitions without overwriting as long as episodes average
  // four steps or more (DER's memory is unbounded for its 100k budget).
  const int64_t budget_steps = AgentSteps(ctx.budget_steps, env.action_repeat);
  const int64_t transitions =
      budget_steps > 0 ? std::min(h.replay_capacity, budget_steps) : h.replay_capacity;
  ro.capacity = SlotsFor(transitions, 4);
  auto replay = ReplayBuffer::Create(ro);
  EH_TRY(replay);
  return std::unique_ptr<Agent>(
      std::make_unique<DerAgent>(ctx, flavour, h, shapes, device, std::move(*replay), augmenter,
                                 budget_steps > 0 ? budget_steps : 100000));
}

}  // namespace

Result<std::unique_ptr<Agent>> MakeDerAgent(const AgentContext& context, DerFlavour flavour) {
  return MakeGuarded("der", [&] { return Make(context, flavour); });
}

}  // namespace eh::agents
