// `evalharness validate`: every cell resolves to tasks, and agents fit the cells' action types.
#include <fmt/format.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <optional>

#include "agents/external/registrations.h"
#include "agents/registry.h"
#include "categories/category.h"
#include "categories/tasks.h"
#include "common/names.h"
#include "harness/commands/commands.h"
#include "harness/diagnostics/tag_measure.h"
#include "harness/exit_codes.h"
#include "harness/run/plan.h"
#include "harness/table.h"
#include "results_db/database.h"
#include "suites/registry.h"

namespace eh::harness {
namespace {

using nlohmann::json;

// One suite's tasks of a cell: those that run here and those that do not, by cause.
struct SuiteCheck {
  std::string suite;
  std::vector<std::string> runnable;
  std::vector<SkippedTask> not_runnable;
};

// What validate found for one cell, printed as text or JSON.
struct CellCheck {
  std::string id;
  size_t tasks = 0;
  int runnable = 0;
  std::vector<std::string> agents;
  /// What `run --category` plans by default: the cell's agent per family (AgentSetOf).
  std::vector<PlannedAgent> paper;
  /// The fitting agents by method family, families in the registry's order of first appearance.
  std::vector<std::pair<std::string, std::vector<std::string>>> families;
  std::optional<std::string> report_only;  // why `run` refuses the cell, if it does
  std::vector<std::string> errors;
  std::vector<SuiteCheck> suites;
};

std::string Tasks(size_t n) { return fmt::format("{} task{}", n, n == 1 ? "" : "s"); }

CellCheck Check(const categories::Category& c, const suites::TaskCatalogue& catalogue,
                const std::vector<agents::ExternalAgentSpec>& registered) {
  CellCheck out;
  out.id = c.id;
  const auto tasks = c.Tasks(catalogue.table());
  out.tasks = tasks.size();
  if (tasks.empty()) {
    out.errors.push_back("selects no registered task");
    return out;
  }
  auto pipeline = c.RunPipeline();
  if (!pipeline) out.report_only = pipeline.error().message;
  for (const auto& suite : c.Suites(catalogue.table())) out.suites.push_back({suite, {}, {}});
  for (const auto* t : tasks) {
    auto in = std::find_if(out.suites.begin(), out.suites.end(),
                           [&](const SuiteCheck& s) { return s.suite == t->suite; });
    if (in == out.suites.end()) in = out.suites.insert(out.suites.end(), {t->suite, {}, {}});
    suites::EnvOptions env;
    env.state = false;
    if (pipeline) env.pipeline = *pipeline;
    if (auto ok = catalogue.CheckRunnable(t->name, env)) {
      ++out.runnable;
      in->runnable.push_back(t->name);
    } else {
      in->not_runnable.push_back({t->name, ok.error().message});
    }
  }
  // The built-ins, then the registered agents (which `run` plans by default too).
  const auto add = [&](const std::string& name, const std::string& family,
                       const std::vector<categories::ActionType>& types) {
    for (const auto* t : tasks) {
      if (std::find(types.begin(), types.end(), t->action_type) == types.end()) return;
    }
    out.agents.push_back(name);
    auto f = std::find_if(out.families.begin(), out.families.end(),
                          [&](const auto& entry) { return entry.first == family; });
    if (f == out.families.end()) f = out.families.insert(out.families.end(), {family, {}});
    f->second.push_back(name);
  };
  for (const auto& a : agents::AllAgents()) add(a.name, a.family, a.action_types);
  std::vector<agents::AgentInfo> external;
  for (const auto& a : registered) {
    add(a.name, a.family, a.action_types);
    agents::AgentInfo info;
    info.name = a.name;
    info.family = a.family;
    info.action_types = a.action_types;
    external.push_back(std::move(info));
  }
  if (out.agents.empty()) out.errors.push_back("no registered agent fits every task's action type");
  std::vector<const agents::AgentInfo*> ext;
  for (const auto& e : external) ext.push_back(&e);
  out.paper = AgentSetOf(AgentSet::kPaper, c, tasks, suites::ObservationMode::kPixels, ext);
  return out;
}

// The cell's header line, then one line per suite that runs and one per (suite, cause) that
// does not, runnable ones first: a cause shared by 26 Atari games is said once. --verbose adds
// each task under its line.
void PrintText(const CellCheck& c, bool verbose) {
  if (c.tasks == 0) {
    for (const auto& e : c.errors) fmt::print("{}: ERROR: {}\n", c.id, e);
    return;
  }
  fmt::print("{}: ok: {} task(s), {} runnable here{}\n", c.id, c.tasks, c.runnable,
             c.report_only ? " (report-only: " + *c.report_only + ")" : "");
  // Which agent stands for which family by default, then any of the cell's agents that cannot
  // run, then every fitting agent grouped by family ("Contrastive: curl,
  // baseline-contrastive; ..."): the family is what a cell's comparison is about.
  std::vector<std::string> paper;
  for (const auto& a : c.paper) {
    if (a.left_out.empty()) paper.push_back(fmt::format("{} ({})", a.agent, Printable(a.family)));
  }
  fmt::print("  {} default agents (paper): {}\n", c.id, fmt::join(paper, ", "));
  for (const auto& a : c.paper) {
    if (!a.left_out.empty()) {
      fmt::print("  {} left out: {} ({}): {}\n", c.id, a.agent, Printable(a.family), a.left_out);
    }
  }
  std::vector<std::string> families;
  for (const auto& [family, names] : c.families) {
    families.push_back(fmt::format("{}: {}", family, fmt::join(names, ", ")));
  }
  fmt::print("  {} every fitting agent (--agents all): {}\n", c.id, fmt::join(families, "; "));
  for (const auto& s : c.suites) {
    if (s.runnable.empty()) continue;
    fmt::print("  {} ({}): {} runnable\n", c.id, s.suite, Tasks(s.runnable.size()));
    if (verbose) {
      for (const auto& t : s.runnable) fmt::print("    {}\n", t);
    }
  }
  for (const auto& s : c.suites) {
    for (const auto& g : GroupByReason(s.not_runnable)) {
      fmt::print("  {} ({}): {} not runnable here — {}\n", c.id, s.suite, Tasks(g.tasks.size()),
                 g.reason);
      if (!verbose) continue;
      for (size_t i = 0; i < g.tasks.size(); ++i) {
        fmt::print("    {}: {}\n", g.tasks[i],
                   SplitUnrunnableReason(g.tasks[i], g.full[i]).specific);
      }
    }
  }
  for (const auto& e : c.errors) fmt::print("  ERROR: {}\n", e);
}

// Everything PrintText says plus every task's whole reason, for scripts.
json ToJson(const CellCheck& c) {
  json suites = json::array();
  for (const auto& s : c.suites) {
    json groups = json::array();
    for (const auto& g : GroupByReason(s.not_runnable)) {
      json tasks = json::array();
      for (size_t i = 0; i < g.tasks.size(); ++i) {
        tasks.push_back({{"task", g.tasks[i]}, {"reason", g.full[i]}});
      }
      groups.push_back({{"reason", g.reason}, {"tasks", tasks}});
    }
    suites.push_back({{"suite", s.suite}, {"runnable", s.runnable}, {"not_runnable", groups}});
  }
  json families = json::array();
  for (const auto& [family, names] : c.families) {
    families.push_back({{"family", family}, {"agents", names}});
  }
  json paper = json::array();
  for (const auto& a : c.paper) {
    paper.push_back({{"agent", a.agent},
                     {"family", a.family},
                     {"role", a.role},
                     {"left_out", a.left_out.empty() ? json() : json(a.left_out)}});
  }
  return {{"id", c.id},
          {"ok", c.errors.empty()},
          {"paper_agents", paper},
          {"tasks", c.tasks},
          {"runnable", c.runnable},
          {"agents", c.agents},
          {"families", families},
          {"report_only", c.report_only ? json(*c.report_only) : json()},
          {"errors", c.errors},
          {"suites", suites}};
}

class ValidateCommand final : public Command {
 public:
  ValidateCommand(CLI::App& app, const CommonOptions& common) : common_(common) {
    app_ = app.add_subcommand("validate", "Check that categories resolve and agents fit them");
    app_->add_option("--category", category_, "Check only this cell");
    app_->add_flag("--verbose", verbose_, "List every task under its line, with its reason");
    AddEnumOption(app_, "--format", &format_, kOutputFormatNames,
                  OutputFormatNames({OutputFormat::kText, OutputFormat::kJson}),
                  "text | json (json: every task's reason)");
  }

  int Execute() override {
    auto context = LoadTaskContext(common_);
    if (!context) return ReportError(context.error());
    const suites::TaskCatalogue& catalogue = context->tasks;
    const categories::CategorySet* cells = &context->cells;
    std::vector<const categories::Category*> selected;
    if (category_.empty()) {
      for (const auto& c : cells->all()) selected.push_back(&c);
    } else {
      auto c = cells->Find(category_);
      if (!c) return ReportError(c.error());
      selected.push_back(*c);
    }
    auto registered = agents::LoadRegistrations(common_.agents_file);
    if (!registered) return ReportError(registered.error());
    const bool as_json = format_ == OutputFormat::kJson;
    int problems = 0;
    json cells_json = json::array();
    for (const auto* c : selected) {
      const CellCheck check = Check(*c, catalogue, *registered);
      problems += !check.errors.empty();
      if (as_json) {
        cells_json.push_back(ToJson(check));
      } else {
        PrintText(check, verbose_);
      }
    }
    // Declared tags against measurements stored by `tags --measure`, where there are any.
    json warnings = json::array();
    if (auto db = db::Database::Open(common_.db_path, db::OpenMode::kReadOnly)) {
      if (auto measured = db->MeasuredTags()) {
        for (const auto& m : *measured) {
          if (m.key != "nonzero_reward_fraction") continue;
          auto task = catalogue.table().Find(m.task);
          if (!task) continue;
          const auto w = DensityDisagreement(m.task, (*task)->reward_density, m.value);
          if (w.empty()) continue;
          const auto line = fmt::format("{} (measured over {} episodes)", w, m.episodes);
          if (as_json) {
            warnings.push_back(line);
          } else {
            fmt::print("warning: {}\n", line);
          }
        }
      }
    }
    if (as_json) {
      fmt::print("{}\n", json{{"categories", cells_json}, {"warnings", warnings}}.dump(2));
    }
    return problems ? kExitUsage : kExitOk;
  }

 private:
  const CommonOptions& common_;
  std::string category_;
  bool verbose_ = false;
  OutputFormat format_ = OutputFormat::kText;
};

}  // namespace

std::unique_ptr<Command> MakeValidateCommand(CLI::App& app, const CommonOptions& common) {
  return std::make_unique<ValidateCommand>(app, common);
}

}  // namespace eh::harness
