#include "agents/registry.h"

#include <algorithm>

#include "agents/der/der_flavours.h"
#include "agents/dreamer/dreamer_settings.h"
#include "agents/module_loader.h"
#include "agents/random/random_agent.h"
#include "agents/sac/sac_flavours.h"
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

std::vector<AgentInfo> MakeTable() {
  std::vector<AgentInfo> t;
  AgentInfo random;
  random.name = "random";
  random.family = "none";
  random.version = "1";
  random.description = "uniform-random actions; the normalisation floor";
  random.action_types = {ActionType::kContinuous, ActionType::kDiscrete};
  random.make = MakeRandomAgent;
  random.takes_settings = false;
  t.push_back(std::move(random));
  if (!HasTorchAgents()) return t;
  // The SAC family, one entry per row of its flavour table; each checks settings against its
  // own flavour's defaults.
  for (const auto& f : sac::Flavours()) {
    AgentInfo a = Learner(
        kSacFlavourNames.ToString(f.flavour), f.family, f.version, f.description,
        ActionType::kContinuous, sac::PresetConfig,
        [defaults = f.defaults](const nlohmann::json& config) {
          sac::Hyper h = defaults("");
          return sac::ApplyConfig(config, &h);
        },
        f.in_default_set);
    a.wants_mask = f.wants_mask;
    a.pixels_only_because = f.pixels_only_because;
    if (f.flavour == SacFlavour::kDrq) {
      // Before the continuous DrQ, `drq` named today's drq-discrete: a database's unfinished
      // runs stored under that name on discrete tasks still resume with the learner they began
      // with. New discrete runs are planned as drq-discrete (`drq` acts in continuous tasks).
      a.make = [](const AgentContext& c) {
        const bool discrete = c.env.action.type == ActionType::kDiscrete;
        return MakeTorchAgent(discrete ? kDerFlavourNames.ToString(DerFlavour::kDrq) : "drq", c);
      };
    }
    t.push_back(std::move(a));
  }
  // The DER family, one entry per row of its flavour table.
  for (const auto& f : der::Flavours()) {
    AgentInfo a = Learner(
        kDerFlavourNames.ToString(f.flavour), f.family, f.version, f.description,
        ActionType::kDiscrete,
        [flavour = f.flavour](const std::string& preset) {
          return der::PresetConfig(flavour, preset);
        },
        [defaults = f.defaults](const nlohmann::json& config) {
          der::Hyper h = defaults();
          return der::ApplyConfig(config, &h);
        },
        f.in_default_set);
    a.pixels_only_because = f.pixels_only_because;
    t.push_back(std::move(a));
  }
  // The world models, one entry per row of their flavour table; they act in both action types
  // and render the 64x64 single frames their encoder and decoder are built for.
  for (const auto& f : dreamer::Flavours()) {
    AgentInfo a = Learner(
        kDreamerFlavourNames.ToString(f.flavour), f.family, f.version, f.description,
        ActionType::kContinuous, dreamer::PresetConfig,
        [defaults = f.defaults, flavour = f.flavour](const nlohmann::json& config) {
          dreamer::Hyper h = defaults();
          return dreamer::ApplyConfig(config, &h, flavour);
        },
        false);
    a.action_types = {ActionType::kContinuous, ActionType::kDiscrete};
    a.frame_size = dreamer::kImageSize;
    a.frame_stack = dreamer::kFrameStack;
    a.pixels_only_because = dreamer::kPixelsOnlyBecause;
    t.push_back(std::move(a));
  }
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
