#include "agents/learners/sac/sac_agent.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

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
#include "agents/learners/sac/sac_learner.h"

namespace eh::agents {
namespace {

class SacAgent final : public LearnerAgent<sac::Learner> {
 public:
  SacAgent(const AgentContext& ctx, SacFlavour flavour, const sac::Hyper& h,
           const sac::Shapes& shapes, const sac::Variant& variant, torch::Device device,
           ReplayBuffer replay, const Augmenter& augmenter)
      : LearnerAgent("sac", kSacFlavourNames.ToString(flavour), ctx),
        spec_(ctx.env),
        h_(h),
        shapes_(shapes),
        device_(device),
        contrastive_(variant.contrastive),
        drq_(variant.drq),
        horizon_(variant.horizon),
        augment_training_(flavour != SacFlavour::kSprNoAug),
        masked_(variant.relevant_only),
        learner_(shapes, variant, h, device, ctx.seed),
        replay_(std::move(replay)),
        augmenter_(augmenter),
        input_("sac", ctx.env.observation, shapes.pixels, shapes.state_dim, augmenter) {
    const auto& o = spec_.observation;
    if (shapes_.pixels) raw_shape_ = ImageShape{1, o.channels, o.height, o.width};
    action_buf_.resize(static_cast<size_t>(spec_.action.dim));
  }

  Status Act(const suites::Observation& obs, Mode mode, suites::Action* action) override {
    return GuardTorch("sac", "act", [&]() -> Status {
      action->continuous.resize(static_cast<size_t>(spec_.action.dim));
      if (mode == Mode::kExplore && steps_ < h_.init_steps) {
        std::uniform_real_distribution<double> u(-1.0, 1.0);
        for (int i = 0; i < spec_.action.dim; ++i) Scale(i, u(rng_), action);
        return {};
      }
      if (auto st = input_.Check(obs); !st) return st;
      auto a = learner_.Act(input_.Tensor(obs, augmenter_), mode == Mode::kEval);
      const float* p = a.data_ptr<float>();
      for (int i = 0; i < spec_.action.dim; ++i) Scale(i, p[i], action);
      return {};
    });
  }

  Status Observe(const Transition& t) override {
    return GuardTorch("sac", "observe", [&]() -> Status {
      if (!episode_started_) {
        if (auto st = input_.Check(t.observation); !st) return st;
        replay_.BeginEpisode(t.observation);
        episode_started_ = true;
      }
      if (auto st = input_.Check(t.next_observation); !st) return st;
      for (size_t k = 0; k < action_buf_.size(); ++k) {
        action_buf_[k] = ToUnitAction(spec_.action, k, t.action.continuous[k]);
      }
      replay_.Append(action_buf_.data(), static_cast<float>(t.reward),
                     static_cast<float>(t.discount), t.next_observation);
      return CountAndTrain(t, h_.init_steps, h_.updates_per_step, [this] { return UpdateOnce(); });
    });
  }

 private:
  // Everything the next episode depends on: the step count (warm-up), the replay buffer, the
  // agent's own generator and the learner's state. The per-batch scratch is not state.
  AgentState<sac::Learner> State() override { return {Counters(), &replay_, &learner_}; }

  void Scale(int i, double unit, suites::Action* action) const {
    const auto k = static_cast<size_t>(i);
    action->continuous[k] = FromUnitAction(spec_.action, k, unit);
  }

  // One batch into batch_: a transition per row, and for the rollout learners the horizon
  // steps after it (multistep_replay.py sample_multistep: consecutive steps of one episode).
  Status SampleBatch() {
    if (horizon_ == 1) return replay_.Sample(h_.batch_size, 1, h_.discount, &rng_, &batch_);
    EH_ASSIGN_OR_RETURN(const std::vector<int64_t> ids,
                        replay_.SampleIds(h_.batch_size, &rng_, horizon_));
    replay_.Gather(ids, 1, h_.discount, &batch_);
    replay_.GatherSequence(ids, horizon_, &batch_);
    return {};
  }

  // The training transform of `shape`'s frames; spr-no-aug trains on what acting sees (the
  // evaluation transform: a centre crop in crop cells, the frames as they are elsewhere).
  void TrainTransform(const uint8_t* in, const ImageShape& shape, std::vector<uint8_t>* out) {
    out->resize(augmenter_.OutputShape(shape).bytes());
    if (augment_training_) {
      augmenter_.Train(in, shape, out->data(), &rng_);
    } else {
      augmenter_.Eval(in, shape, out->data());
    }
  }

  // next_obs and its mask through one draw of the augmentation: each sample's frames and mask
  // planes side by side as one image of channels + frames planes, so a crop, shift, flip or
  // turn moves both alike. Mask bytes are 255 or 0; intensity's scaling keeps them on their side
  // of 127, where they are read back as 1 or 0.
  void AugmentWithMask(const ImageShape& s, sac::Batch* b) {
    const auto n = static_cast<size_t>(s.n);
    const size_t plane = static_cast<size_t>(s.h) * static_cast<size_t>(s.w);
    const size_t frame_bytes = static_cast<size_t>(s.c) * plane;
    const auto frames = static_cast<size_t>(spec_.observation.frame_stack);
    const size_t mask_bytes = frames * plane;
    joint_.resize(n * (frame_bytes + mask_bytes));
    for (size_t i = 0; i < n; ++i) {
      uint8_t* row = joint_.data() + i * (frame_bytes + mask_bytes);
      std::memcpy(row, batch_.next_obs.data() + i * frame_bytes, frame_bytes);
      std::memcpy(row + frame_bytes, batch_.next_mask.data() + i * mask_bytes, mask_bytes);
    }
    ImageShape js = s;
    js.c = s.c + static_cast<int>(frames);
    TrainTransform(joint_.data(), js, &joint_aug_);
    const ImageShape out = augmenter_.OutputShape(js);
    const size_t out_plane = static_cast<size_t>(out.h) * static_cast<size_t>(out.w);
    const size_t out_frame = static_cast<size_t>(s.c) * out_plane;
    const size_t out_mask = frames * out_plane;
    next_aug_.resize(n * out_frame);
    mask_aug_.resize(n * out_mask);
    for (size_t i = 0; i < n; ++i) {
      const uint8_t* row = joint_aug_.data() + i * (out_frame + out_mask);
      std::memcpy(next_aug_.data() + i * out_frame, row, out_frame);
      std::memcpy(mask_aug_.data() + i * out_mask, row + out_frame, out_mask);
    }
    const auto rows = static_cast<int64_t>(n);
    b->next_obs =
        torch::from_blob(next_aug_.data(), {rows, s.c, out.h, out.w}, torch::kUInt8).to(device_);
    b->next_mask =
        torch::from_blob(mask_aug_.data(), {rows, static_cast<int64_t>(frames), out.h, out.w},
                         torch::kUInt8)
            .gt(127)
            .to(torch::kFloat)
            .to(device_);
  }

  Status UpdateOnce() {
    if (auto st = SampleBatch(); !st) {
      return st.error().code == ErrorCode::kUnavailable ? Status{} : st;
    }
    const int64_t n = batch_.size;
    const int64_t k = horizon_;
    sac::Batch b;
    if (shapes_.pixels) {
      ImageShape s = raw_shape_;
      s.n = static_cast<int>(n);
      TrainTransform(batch_.obs.data(), s, &obs_aug_);
      const std::vector<int64_t> shape = {n, shapes_.channels, shapes_.height, shapes_.width};
      b.obs = torch::from_blob(obs_aug_.data(), shape, torch::kUInt8).to(device_);
      if (k > 1) {
        // Every step of the rollout is augmented on its own draw, next_obs being the first.
        ImageShape seq = s;
        seq.n = static_cast<int>(k * n);
        TrainTransform(batch_.seq_obs.data(), seq, &seq_aug_);
        b.future_obs =
            torch::from_blob(seq_aug_.data(),
                             {k, n, shapes_.channels, shapes_.height, shapes_.width}, torch::kUInt8)
                .to(device_);
        b.next_obs = b.future_obs[0];
      } else if (masked_) {
        AugmentWithMask(s, &b);
      } else {
        TrainTransform(batch_.next_obs.data(), s, &next_aug_);
        b.next_obs = torch::from_blob(next_aug_.data(), shape, torch::kUInt8).to(device_);
      }
      if (drq_) {
        // DrQ's second views: independent draws of the augmentation of the same s and s'
        // (drq's replay_buffer.sample: obs_aug and next_obs_aug beside obs and next_obs).
        TrainTransform(batch_.obs.data(), s, &obs_view2_);
        b.obs_aug = torch::from_blob(obs_view2_.data(), shape, torch::kUInt8).to(device_);
        TrainTransform(batch_.next_obs.data(), s, &next_view2_);
        b.next_obs_aug = torch::from_blob(next_view2_.data(), shape, torch::kUInt8).to(device_);
      }
      if (contrastive_) {
        // CURL's positive: a second, independent draw of the augmentation of the same frames
        // (the anchor is obs itself, as in curl's sample_cpc).
        TrainTransform(batch_.obs.data(), s, &pos_aug_);
        b.obs_pos = torch::from_blob(pos_aug_.data(), shape, torch::kUInt8).to(device_);
      }
    } else {
      b.obs =
          torch::from_blob(batch_.state.data(), {n, shapes_.state_dim}, torch::kFloat).to(device_);
      b.next_obs = torch::from_blob(batch_.next_state.data(), {n, shapes_.state_dim}, torch::kFloat)
                       .to(device_);
      if (k > 1) {
        b.future_obs =
            torch::from_blob(batch_.seq_state.data(), {k, n, shapes_.state_dim}, torch::kFloat)
                .to(device_);
      }
    }
    if (k > 1) {
      b.future_action =
          torch::from_blob(batch_.seq_action.data(), {k, n, shapes_.action_dim}, torch::kFloat)
              .to(device_);
      b.future_reward =
          torch::from_blob(batch_.seq_reward.data(), {k, n, 1}, torch::kFloat).to(device_);
    }
    b.action =
        torch::from_blob(batch_.action.data(), {n, shapes_.action_dim}, torch::kFloat).to(device_);
    b.reward = torch::from_blob(batch_.reward.data(), {n, 1}, torch::kFloat).to(device_);
    b.discount = torch::from_blob(batch_.discount.data(), {n, 1}, torch::kFloat).to(device_);
    RecordLosses(learner_.Update(b));
    return {};
  }

  // The update's loss terms into the running means; a term is 0 where the flavour has no such
  // loss or did not compute it this update (the actor's every other one), and is then left out.
  void RecordLosses(const sac::Losses& l) {
    loss_means_.AddUpdate({{"critic", l.critic},
                           {"actor", l.actor},
                           {"alpha", l.alpha},
                           {"transition", l.transition},
                           {"reward", l.reward},
                           {"contrastive", l.contrastive},
                           {"reconstruction", l.reconstruction},
                           {"next_frame", l.next_frame},
                           {"bisimulation", l.bisimulation},
                           {"spr", l.spr},
                           {"value", l.value}});
  }

  suites::EnvSpec spec_;
  sac::Hyper h_;
  sac::Shapes shapes_;
  torch::Device device_;
  bool contrastive_;
  bool drq_;               ///< DrQ's second views of s and s' go into every batch
  int horizon_;            ///< rollout steps sampled per batch row (1: transitions only)
  bool augment_training_;  ///< false for spr-no-aug: training batches get the eval transform
  bool masked_;            ///< relevant-only reconstruction: next_obs comes with its mask
  sac::Learner learner_;
  ReplayBuffer replay_;
  Augmenter augmenter_;
  ActingInput input_;
  ImageShape raw_shape_;
  ReplayBatch batch_;
  std::vector<uint8_t> obs_aug_, next_aug_, pos_aug_, seq_aug_;
  std::vector<uint8_t> obs_view2_, next_view2_;        ///< DrQ's second views of s and s'
  std::vector<uint8_t> joint_, joint_aug_, mask_aug_;  ///< next_obs and its mask, augmented as one
  std::vector<float> action_buf_;
};

Result<std::unique_ptr<Agent>> Make(const AgentContext& ctx, SacFlavour flavour) {
  const auto& env = ctx.env;
  if (env.action.type != categories::ActionType::kContinuous || env.action.dim < 1 ||
      env.action.low.size() != static_cast<size_t>(env.action.dim) ||
      env.action.high.size() != static_cast<size_t>(env.action.dim)) {
    return Fail(ErrorCode::kInvalidArgument, "sac: needs a continuous action spec");
  }
  sac::Hyper h = sac::HyperFor(flavour, env.task);
  EH_TRY(sac::ApplyConfig(ctx.config, &h));
  if (h.horizon > 1 && !sac::RollsOut(sac::InfoOf(flavour).variant)) {
    // The agents that take a horizon, from the flavours themselves.
    std::vector<std::string_view> rolling;
    for (const auto& [f, name] : kSacFlavourNames.entries()) {
      if (sac::RollsOut(sac::InfoOf(f).variant)) rolling.push_back(name);
    }
    return Fail(
        ErrorCode::kInvalidArgument,
        fmt::format("{}: horizon {} needs a multi-step latent rollout, which this agent "
                    "has not (agents with one: {})",
                    kSacFlavourNames.ToString(flavour), h.horizon, fmt::join(rolling, ", ")));
  }
  EH_ASSIGN_OR_RETURN(const torch::Device device, PrepareTorch("sac", ctx));

  const auto& o = env.observation;
  sac::Shapes shapes;
  shapes.action_dim = env.action.dim;
  AugmentSpec aug_spec;
  aug_spec.kind = ctx.augmentation;
  Augmenter augmenter(aug_spec);
  ReplayOptions ro;
  ro.action_dim = env.action.dim;
  auto layout = LayoutInput("sac", o, augmenter, &ro);
  EH_TRY(layout);
  ApplyLayout(*layout, &shapes);
  if (const char* why = sac::InfoOf(flavour).pixels_only_because; *why != '\0' && !shapes.pixels) {
    return LearnsFromPixelsOnly(kSacFlavourNames.ToString(flavour), why);
  }
  if (flavour == SacFlavour::kRelevantReconstruction) {
    if (!o.has_mask) {
      return Fail(ErrorCode::kInvalidArgument,
                  "baseline-relevant-reconstruction: needs the relevance mask beside the frames "
                  "(the harness renders it for this agent's runs of control-suite tasks)");
    }
    ro.mask = true;
  }
  if (shapes.pixels &&
      (shapes.height < 3 + 2 * h.conv_layers || shapes.width < 3 + 2 * h.conv_layers)) {
    return Fail(ErrorCode::kInvalidArgument, "sac: images too small for the conv stack");
  }
  // The ring never needs more slots than the budget can fill (the control suite's episodes
  // have a fixed length), so small budgets do not allocate the paper's 2 GB.
  const int64_t budget_steps = AgentSteps(ctx.budget_steps, env.action_repeat);
  const int64_t per_episode = env.max_env_steps / std::max(1, env.action_repeat);
  ro.capacity = budget_steps > 0 ? std::min(h.replay_capacity, SlotsFor(budget_steps, per_episode))
                                 : h.replay_capacity;
  auto replay = ReplayBuffer::Create(ro);
  EH_TRY(replay);
  return std::unique_ptr<Agent>(std::make_unique<SacAgent>(
      ctx, flavour, h, shapes, sac::VariantFor(flavour, shapes.pixels, h), device,
      std::move(*replay), augmenter));
}

}  // namespace

Result<std::unique_ptr<Agent>> MakeSacAgent(const AgentContext& context, SacFlavour flavour) {
  return MakeGuarded("sac", [&] { return Make(context, flavour); });
}

}  // namespace eh::agents
