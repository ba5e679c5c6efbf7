// `evalharness agents register|list|remove`: stored registrations of agents that live outside
// this binary (protocol commands in any language, or C++ plugins), used by `run` like built-ins.
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cctype>
#include <filesystem>

#include "agents/external/fingerprint.h"
#include "agents/external/registrations.h"
#include "agents/registry.h"
#include "common/names.h"
#include "harness/commands/commands.h"
#include "harness/commands/registrations_cli.h"
#include "harness/exit_codes.h"
#include "harness/run/plan.h"
#include "harness/table.h"

namespace eh::harness {
namespace {

// Names go into databases, file names and command lines: keep them plain.
std::string Join(const std::vector<categories::ActionType>& v) {
  std::vector<std::string> s;
  for (auto t : v) s.push_back(categories::ToString(t));
  return fmt::format("{}", fmt::join(s, ","));
}

class AgentsCommand final : public Command {
 public:
  AgentsCommand(CLI::App& app, const CommonOptions& common) : common_(common) {
    app_ = app.add_subcommand("agents", "Register, list and remove external agents");
    app_->require_subcommand(1);
    reg_ = app_->add_subcommand("register", "Register an agent started by a command or a plugin");
    reg_->add_option("name", spec_.name, "Agent name, used with run --agents")->required();
    auto* cmd = reg_->add_option("--command", spec_.command,
                                 "Shell command that starts the agent (docs/protocol.md)");
    auto* plugin = reg_->add_option("--plugin", spec_.plugin, "C++ agent plugin (shared library)");
    cmd->excludes(plugin);
    reg_->add_option("--family", spec_.family, "Method family (default external)");
    reg_->add_option("--actions", actions_, "discrete | continuous | discrete,continuous");
    reg_->add_option("--version", spec_.version, "Bump when the agent's behaviour changes");
    reg_->add_option("--description", spec_.description, "One line for `agents list`");
    reg_->add_option("--timeout", spec_.timeout_s, "Per-message reply timeout in seconds")
        ->check(CLI::PositiveNumber);
    reg_->add_flag("--force", force_, "Replace an existing registration of that name");
    cli_.Add(app_, reg_, "Built-in and registered agents", "agent");
  }

  int Execute() override {
    auto agents = agents::LoadRegistrations(common_.agents_file);
    if (!agents) return ReportError(agents.error());
    if (reg_->parsed()) return Register(*agents);
    if (cli_.removing()) return Remove(*agents);
    return List(*agents);
  }

 private:
  int Register(std::vector<agents::ExternalAgentSpec>& agents) {
    if (auto named = CheckExternalAgentName("agent name", spec_.name); !named) {
      return ReportError(named.error());
    }
    if (auto family = CheckName("family", spec_.family, NameKind::kLabel); !family) {
      return ReportError(family.error());
    }
    if (agents::LookupAgent(spec_.name)) {
      return ReportError({ErrorCode::kInvalidArgument,
                          "'" + spec_.name + "' is a built-in agent; choose another name"});
    }
    if (spec_.command.empty() && spec_.plugin.empty()) {
      return ReportError({ErrorCode::kInvalidArgument, "give --command or --plugin"});
    }
    if (!actions_.empty()) {
      auto types = agents::ParseActionTypes(actions_);
      if (!types) return ReportError(types.error());
      spec_.action_types = *types;
    }
    if (!spec_.plugin.empty()) {
      spec_.kind = "plugin";
      spec_.plugin = std::filesystem::absolute(spec_.plugin).lexically_normal().string();
      // Load it now: a registration that cannot load is a mistake better caught here.
      auto info = agents::MakeExternalAgentInfo(spec_);
      if (!info) return ReportError(info.error());
      spec_.version = info->version;
      spec_.action_types = info->action_types;
      if (spec_.family == "external") spec_.family = info->family;
    }
    // The files its command names, as they are now: `agents list` says which changed since.
    std::error_code ec;
    auto files = agents::AgentFiles(spec_, std::filesystem::current_path(ec).string());
    if (!files) return ReportError(files.error());
    spec_.files = std::move(*files);
    auto same = [&](const agents::ExternalAgentSpec& a) { return a.name == spec_.name; };
    const auto it = std::find_if(agents.begin(), agents.end(), same);
    if (it != agents.end() && !force_) {
      return ReportError(
          {ErrorCode::kInvalidArgument,
           "agent '" + spec_.name + "' is already registered (--force replaces it)"});
    }
    if (it != agents.end()) {
      *it = spec_;
    } else {
      agents.push_back(spec_);
    }
    if (auto st = agents::SaveRegistrations(common_.agents_file, agents); !st) {
      return ReportError(st.error());
    }
    fmt::print(stderr,
               "evalharness: registered agent '{}' in {} ({} file(s) of its command "
               "fingerprinted)\n",
               spec_.name, common_.agents_file, spec_.files.size());
    return kExitOk;
  }

  int Remove(std::vector<agents::ExternalAgentSpec>& agents) {
    if (auto st = cli_.Erase(&agents, "registered agent", [](const auto& a) { return a.name; });
        !st) {
      return ReportError(st.error());
    }
    if (auto st = agents::SaveRegistrations(common_.agents_file, agents); !st) {
      return ReportError(st.error());
    }
    fmt::print(stderr, "evalharness: removed agent '{}' from {}\n", cli_.remove_name(),
               common_.agents_file);
    return kExitOk;
  }

  // The registration's files against the files now: "2 unchanged", "changed since
  // registration: a.py", or why they cannot be read.
  static std::string FilesState(const agents::ExternalAgentSpec& a, const std::string& cwd) {
    auto now = agents::AgentFiles(a, cwd);
    if (!now) return now.error().message;
    const auto changed = agents::ChangedFiles(a.files, *now);
    if (changed.empty()) return fmt::format("{} unchanged", now->size());
    return fmt::format("changed since registration: {}", fmt::join(changed, ", "));
  }

  int List(const std::vector<agents::ExternalAgentSpec>& agents) {
    TextTable t;
    t.header = {"name", "kind", "family", "version", "actions", "how", "files"};
    for (const auto& a : agents::AllAgents()) {
      t.rows.push_back({a.name, "built-in", a.family, a.version, Join(a.action_types), "", ""});
    }
    std::error_code ec;
    const std::string cwd = std::filesystem::current_path(ec).string();
    for (const auto& a : agents) {
      t.rows.push_back({a.name, a.kind, a.family, a.version, Join(a.action_types),
                        a.kind == "plugin" ? a.plugin : a.command, FilesState(a, cwd)});
    }
    cli_.Print(t);
    return kExitOk;
  }

  const CommonOptions& common_;
  CLI::App* reg_ = nullptr;
  RegistrationsCli cli_;
  agents::ExternalAgentSpec spec_;
  std::string actions_;
  bool force_ = false;
};

}  // namespace

std::unique_ptr<Command> MakeAgentsCommand(CLI::App& app, const CommonOptions& common) {
  return std::make_unique<AgentsCommand>(app, common);
}

}  // namespace eh::harness
