#include "agents/registry.h"

#include <algorithm>

#include "agents/der/der_settings.h"
#include "agents/random/random_agent.h"
#include "agents/sac/sac_settings.h"
#include "agents/torch_module.h"
#include "common/names.h"

namespace eh::agents {
namespace {

using categories::ActionType;

// A registry entry for a learner of the libtorch module: its metadata and settings checks are
// here (torch-free); only making it loads the module. `version` is bumped whenever the learner's
// behaviour changes, so results of the old and new behaviour stay apart.
AgentInfo Learner(std::string name, std::string family, std::string version,
                  std::string description, ActionType actions,
                  std::function<nlohmann::json(const std::string&)> preset,
                  std::function<Status(const nlohmann::json&)> check, bool in_default_set) {
  AgentInfo a;
  a.name = name;
  a.family = std::move(family);
  a.version = std::move(version);
  a.description = std::move(description);
  a.action_types = {actions};
  a.make = [name](const AgentContext& c) { return MakeTorchAgent(name, c); };
  a.preset_config = std::move(preset);
  a.in_default_set = in_default_set;
  a.check_config = std::move(check);
  a.in_torch_module = true;
  return a;
}

Status CheckSac(const nlohmann::json& config) {
  sac::Hyper h;
  return sac::ApplyConfig(config, &h);
}

// A DER-family learner's entry: its flavour's defaults and presets.
AgentInfo DerLearner(DerFlavour flavour, std::string family, std::string version,
                     std::string description, bool in_default_set) {
  return Learner(
      kDerFlavourNames.ToString(flavour), std::move(family), std::move(version),
      std::move(description), ActionType::kDiscrete,
      [flavour](const std::string& preset) { return der::PresetConfig(flavour, preset); },
      [flavour](const nlohmann::json& config) {
        der::Hyper h = der::HyperFor(flavour);
        return der::ApplyConfig(config, &h);
      },
      in_default_set);
}

std::vector<AgentInfo> MakeTable() {
  std::vector<AgentInfo> t;
  AgentInfo random;
  random.name = "random";
  random.family = "none";
  random.version = "1";
  random.description = "uniform-random actions; the normalisation floor";
  random.action_types = {ActionType::kContinuous, ActionType::kDiscrete};
  random.make = MakeRandomAgent;
  t.push_back(std::move(random));
  if (!HasTorchAgents()) return t;
  const auto kC = ActionType::kContinuous;
  // Version 2 of every learner: RAD's flip probability, 0.2 (was 0.5), in the flip cell C6.
  // Version 3 of the continuous pixel learners: the actor's own linear + LayerNorm over the
  // critic's convs, delta-orthogonal convs and no tanh after the LayerNorm (the paper's code);
  // and rotate is RAD's quarter turns with p = 0.3.
  // Version 4 (2 for the flavours added at version 3): critic tau 0.01 and encoder tau 0.05, as
  // RAD's and the paper's code run (was the appendix's 0.005); curl, sac-ae and dbc already had
  // their references' values and keep their versions.
  t.push_back(Learner("sac", "Baseline-v0", "4",
                      "pixel SAC, SAC-AE style (RAD under a cell's augmentation); libtorch", kC,
                      sac::PresetConfig, CheckSac, true));
  // The continuous Baseline family's version 2 also detaches the transition target (the encoding
  // of s') and gives the heads their own optimiser step after the critic's (docs/agents.md).
  t.push_back(
      Learner("baseline", "Baseline", "4",
              "sac + latent transition P(s,a) and reward R(P(s,a)) heads (the paper's Baseline)",
              kC, sac::PresetConfig, CheckSac, true));
  t.push_back(Learner("baseline-no-reward", "Baseline", "4",
                      "Baseline ablation: transition head only", kC, sac::PresetConfig, CheckSac,
                      false));
  t.push_back(Learner("baseline-no-transition", "Baseline", "4",
                      "Baseline ablation: reward head R(s,a) only", kC, sac::PresetConfig, CheckSac,
                      false));
  t.push_back(Learner("baseline-linear-reward", "Baseline", "4",
                      "Baseline ablation: linear reward head after the transition", kC,
                      sac::PresetConfig, CheckSac, false));
  t.push_back(Learner("baseline-rsas", "Baseline", "4",
                      "Baseline ablation: reward head R(s,a,s') beside the transition head", kC,
                      sac::PresetConfig, CheckSac, false));
  t.push_back(Learner("curl", "Contrastive", "1",
                      "sac + CURL's InfoNCE between two augmented views (bilinear W, the target "
                      "encoder as momentum key encoder), CURL's networks and settings; pixels",
                      kC, sac::PresetConfig, CheckSac, false));
  t.push_back(Learner("sac-ae", "Reconstruction", "1",
                      "sac + SAC-AE's pixel decoder: reconstruction of the frames from the "
                      "latent, L2 latent penalty, decoder weight decay, SAC-AE's settings; pixels",
                      kC, sac::PresetConfig, CheckSac, false));
  t.push_back(Learner("baseline-reconstruction", "Reconstruction", "2",
                      "baseline + a decoder of the next frames from the predicted latent P(s,a) "
                      "(the paper's Baseline + Reconstruction); pixels",
                      kC, sac::PresetConfig, CheckSac, false));
  {
    AgentInfo relevant = Learner(
        "baseline-relevant-reconstruction", "Reconstruction", "2",
        "baseline-reconstruction with the decoder's error on the task's pixels only (the exact "
        "mask the environment renders beside the frames); pixels of control-suite tasks",
        kC, sac::PresetConfig, CheckSac, false);
    relevant.wants_mask = true;
    t.push_back(std::move(relevant));
  }
  t.push_back(Learner("dbc", "State metric", "1",
                      "sac + Deep Bisimulation for Control: latent distances matched to reward "
                      "distance + discounted W2 of a Gaussian transition model's predictions, "
                      "with its transition and reward models; pixels or state",
                      kC, sac::PresetConfig, CheckSac, false));
  t.push_back(Learner("baseline-multistep", "Baseline", "2",
                      "baseline with its transition and reward losses over a K-step latent rollout "
                      "(horizon, default 3; the paper's multi-step dynamics)",
                      kC, sac::PresetConfig, CheckSac, false));
  t.push_back(Learner("spr", "Non-contrastive", "2",
                      "sac + the paper's SPR: 5-step latent rollout, projection and prediction "
                      "heads, moving target encoder and projection, negative cosine loss",
                      kC, sac::PresetConfig, CheckSac, false));
  t.push_back(Learner("spr-no-aug", "Non-contrastive", "2",
                      "spr trained on unaugmented frames whatever the cell's augmentation (the "
                      "paper's SPR**)",
                      kC, sac::PresetConfig, CheckSac, false));
  t.push_back(Learner("baseline-contrastive", "Contrastive", "2",
                      "baseline with the transition's squared error replaced by a hinge energy "
                      "loss against the batch's other latents (the paper's Baseline + Contrastive)",
                      kC, sac::PresetConfig, CheckSac, false));
  t.push_back(Learner("baseline-value-aware", "Baseline", "2",
                      "baseline with a value-aware transition loss: the critic at P(s,a) matches "
                      "the soft value at s'; reward head kept",
                      kC, sac::PresetConfig, CheckSac, false));
  t.push_back(Learner("baseline-value-aware-no-reward", "Baseline", "2",
                      "the value-aware transition loss alone, no reward head (the paper's code's "
                      "Baseline + Value Aware)",
                      kC, sac::PresetConfig, CheckSac, false));
  // Version 3 of the discrete learners: rotate is RAD's quarter turns with p = 0.3 (it was a
  // small-angle rotation of every sample).
  t.push_back(DerLearner(DerFlavour::kDer, "Baseline-v0", "3",
                         "data-efficient Rainbow (the paper's DER + Aug under a cell's "
                         "augmentation); libtorch",
                         true));
  t.push_back(DerLearner(
      DerFlavour::kBaseline, "Baseline", "3",
      "der + latent transition P(z,a) and reward R(P(z,a)) heads (the paper's Baseline on DER)",
      true));
  t.push_back(DerLearner(DerFlavour::kOtr, "Baseline-v0", "1",
                         "Overtrained Rainbow: epsilon-greedy C51 on the Nature DQN network, no "
                         "noisy/dueling/double, 8 updates per step (Dopamine's OTRainbow settings)",
                         false));
  t.push_back(DerLearner(DerFlavour::kDrq, "Baseline-v0", "1",
                         "DrQ(epsilon): double dueling DQN on the Nature DQN network, "
                         "epsilon-greedy, uniform replay, n = 10 (DrQ itself under C2's shift + "
                         "intensity)",
                         false));
  t.push_back(DerLearner(DerFlavour::kCurl, "Contrastive", "1",
                         "CURL-Rainbow: der + InfoNCE between two augmentations of the frames, "
                         "bilinear similarity, momentum key encoder (CURL-Rainbow's settings); "
                         "pixels",
                         false));
  t.push_back(DerLearner(DerFlavour::kSpr, "Non-contrastive", "1",
                         "SPR: noisy dueling double C51 on the SAME-padded Nature network with "
                         "renormalised latents + K = 5 latent predictions of the target's "
                         "projections, cosine loss weight 5 (Dopamine's SPR settings)",
                         false));
  t.push_back(DerLearner(DerFlavour::kSprNoAug, "Non-contrastive", "1",
                         "spr-discrete trained on unaugmented batches (the paper's SPR**)", false));
  return t;
}

}  // namespace

bool AgentInfo::Supports(categories::ActionType t) const {
  return std::find(action_types.begin(), action_types.end(), t) != action_types.end();
}

const std::vector<AgentInfo>& AllAgents() {
  static const std::vector<AgentInfo> kAgents = MakeTable();
  return kAgents;
}

bool HasTorchAgents() {
#ifdef EVALHARNESS_WITH_TORCH
  return true;
#else
  return false;
#endif
}

std::string Availability(const AgentInfo& a) {
  if (!a.in_torch_module) return "yes";
  auto found = FindTorchModule();
  return found ? "yes" : "no: " + found.error().message;
}

std::vector<std::string> AgentNames() {
  std::vector<std::string> names;
  for (const auto& a : AllAgents()) names.push_back(a.name);
  return names;
}

Result<const AgentInfo*> LookupAgent(const std::string& name) {
  for (const auto& a : AllAgents()) {
    if (a.name == name) return &a;
  }
  return Fail(ErrorCode::kInvalidArgument, UnknownNameMessage("agent", name, AgentNames()));
}

}  // namespace eh::agents
