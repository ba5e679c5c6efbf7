// `evalharness list tasks|categories|agents`: what is registered, with tags and runnability.
#include <fmt/format.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <map>

#include "agents/external/registrations.h"
#include "agents/precision.h"
#include "agents/registry.h"
#include "categories/category.h"
#include "categories/tasks.h"
#include "common/names.h"
#include "harness/commands/commands.h"
#include "harness/exit_codes.h"
#include "harness/run/plan.h"
#include "harness/table.h"
#include "suites/registry.h"

namespace eh::harness {
namespace {

struct ListOptions {
  std::string what;
  std::vector<std::string> where;
  OutputFormat format = OutputFormat::kTable;
  /// `list agents`: the registered external agents (--agents-file), listed after the built-ins.
  std::vector<agents::ExternalAgentSpec> registered;
};

std::string Join(const std::vector<std::string>& v, const char* sep = ",") {
  return fmt::format("{}", fmt::join(v, sep));
}

template <class E>
std::vector<std::string> Names(const std::vector<E>& v) {
  std::vector<std::string> out;
  for (const auto& e : v) out.push_back(categories::ToString(e));
  return out;
}

std::string RunnableText(const suites::TaskCatalogue& tasks, const std::string& task,
                         const categories::Pipeline& pipeline = {}) {
  suites::EnvOptions env;
  env.state = false;
  env.pipeline = pipeline;
  // A listing only lists a natural-video folder; `validate` and `run` decode a frame of it.
  auto ok = tasks.CheckRunnable(task, env, suites::RunnableCheck::kListing);
  return ok ? "yes" : "no: " + ok.error().message;
}

Result<TextTable> BuildTable(const ListOptions& o, const categories::CategorySet& cells,
                             const suites::TaskCatalogue& catalogue) {
  TextTable t;
  if (o.what == "tasks") {
    t.header = {"name",  "suite",      "action_type",   "reward_density",
                "group", "categories", "normalisation", "runnable"};
    for (const auto& task : catalogue.table().all()) {
      std::vector<std::string> in;
      for (const auto& c : cells.all()) {
        if (c.SelectsTask(task)) in.push_back(c.id);
      }
      t.rows.push_back({task.name, task.suite, categories::ToString(task.action_type),
                        categories::ToString(task.reward_density), Join(task.groups), Join(in),
                        fmt::format("random {:g}, reference {:g}", task.normalisation.random,
                                    task.normalisation.reference),
                        RunnableText(catalogue, task.name)});
    }
  } else if (o.what == "categories") {
    t.header = {"id",           "suite", "reward_density", "group",  "distractor", "centring",
                "augmentation", "tasks", "runnable_tasks", "origin", "description"};
    for (const auto& c : cells.all()) {
      int runnable = 0;
      const auto tasks = c.Tasks(catalogue.table());
      const auto pipeline = c.RunPipeline();
      for (const auto* task : tasks) {
        runnable += pipeline && RunnableText(catalogue, task->name, *pipeline) == "yes";
      }
      // Per-suite instances show as suite:group, e.g. "arcade:dense,ale:dense".
      std::vector<std::string> groups = c.groups;
      for (const auto& in : c.instances) {
        for (const auto& g : in.groups) groups.push_back(in.suite + ":" + g);
      }
      t.rows.push_back({c.id, Join(c.Suites(catalogue.table())), Join(Names(c.reward_densities)),
                        Join(groups), Join(Names(c.distractors)), Join(Names(c.centrings)),
                        Join(Names(c.augmentations)), std::to_string(tasks.size()),
                        std::to_string(runnable), c.origin, c.description});
    }
  } else {
    t.header = {"name", "family", "version", "action_types", "available", "description"};
    for (const auto& a : agents::AllAgents()) {
      t.rows.push_back({a.name, a.family, a.version, Join(Names(a.action_types)),
                        agents::Availability(a), a.description});
    }
    // Registered agents are in `run`'s default set too; a plugin whose file is gone is not
    // available (a command's program is only found when it starts).
    for (const auto& a : o.registered) {
      const bool plugin = a.kind == "plugin";
      const bool present = !plugin || std::filesystem::exists(a.plugin);
      const std::string how = plugin ? "plugin " + a.plugin : "command: " + a.command;
      t.rows.push_back({a.name, a.family, a.version, Join(Names(a.action_types)),
                        present ? "yes" : "no: plugin file " + a.plugin + " is missing",
                        a.description.empty() ? "registered; " + how
                                              : a.description + " (registered; " + how + ")"});
    }
  }
  // --where key=value keeps rows whose column `key` equals value or lists it (comma-separated);
  // "runnable=yes" matches the "yes" rows and "runnable=no" the rest.
  for (const auto& w : o.where) {
    const auto eq = w.find('=');
    if (eq == std::string::npos) {
      return Fail(ErrorCode::kInvalidArgument, "--where expects key=value, got '" + w + "'");
    }
    const std::string key = w.substr(0, eq), value = w.substr(eq + 1);
    size_t col = t.header.size();
    for (size_t i = 0; i < t.header.size(); ++i) {
      if (t.header[i] == key) col = i;
    }
    if (col == t.header.size()) {
      return Fail(ErrorCode::kInvalidArgument, UnknownNameMessage("--where key", key, t.header));
    }
    std::vector<std::vector<std::string>> kept;
    for (auto& row : t.rows) {
      const std::string& cell = row[col];
      bool match = cell == value || cell.rfind(value + ":", 0) == 0;
      size_t start = 0;
      while (!match && start <= cell.size()) {
        const size_t end = cell.find(',', start);
        match = cell.substr(start, end == std::string::npos ? end : end - start) == value;
        if (end == std::string::npos) break;
        start = end + 1;
      }
      if (match) kept.push_back(std::move(row));
    }
    t.rows = std::move(kept);
  }
  return t;
}

}  // namespace

class ListCommand final : public Command {
 public:
  ListCommand(CLI::App& app, const CommonOptions& common) : common_(common) {
    app_ = app.add_subcommand("list", "List registered tasks, categories or agents");
    app_->add_option("what", opts_.what, "tasks | categories | agents")
        ->required()
        ->check(CLI::IsMember({"tasks", "categories", "agents"}));
    app_->add_option("--where", opts_.where, "Keep rows whose column KEY has VALUE (key=value)");
    AddEnumOption(
        app_, "--format", &opts_.format, kOutputFormatNames,
        OutputFormatNames({OutputFormat::kTable, OutputFormat::kJson, OutputFormat::kCsv}),
        "table | json | csv");
  }

  int Execute() override {
    auto context = LoadTaskContext(common_);
    if (!context) return ReportError(context.error());
    if (opts_.what == "agents") {
      auto registered = agents::LoadRegistrations(common_.agents_file);
      if (!registered) return ReportError(registered.error());
      opts_.registered = std::move(*registered);
    }
    auto t = BuildTable(opts_, context->cells, context->tasks);
    if (!t) return ReportError(t.error());
    if (opts_.format == OutputFormat::kJson) {
      fmt::print("{}\n", ToJsonRows(*t).dump(2));
    } else if (opts_.format == OutputFormat::kCsv) {
      fmt::print("{}", FormatCsv(*t));
    } else {
      // A learner's reason for being unavailable is long and the same for all: said once.
      std::string reason;
      const auto col = std::find(t->header.begin(), t->header.end(), "available");
      if (opts_.what == "agents" && col != t->header.end()) {
        const auto i = static_cast<size_t>(col - t->header.begin());
        const size_t builtins = agents::AllAgents().size();
        for (size_t r = 0; r < builtins && r < t->rows.size(); ++r) {
          auto& row = t->rows[r];
          if (row[i].rfind("no: ", 0) == 0) reason = row[i].substr(4), row[i] = "no";
        }
      }
      // So is a task's: the cell keeps the first clause ("no: Atari: no emulator in this
      // build") and each whole reason is said once after the table (stderr), with its count.
      const auto runnable = std::find(t->header.begin(), t->header.end(), "runnable");
      std::vector<SkippedTask> not_runnable;
      if (opts_.what == "tasks" && runnable != t->header.end()) {
        const auto i = static_cast<size_t>(runnable - t->header.begin());
        for (auto& row : t->rows) {
          if (row[i].rfind("no: ", 0) != 0) continue;
          not_runnable.push_back({row[0], row[i].substr(4)});
          row[i] = "no: " + SplitUnrunnableReason(row[0], not_runnable.back().reason).headline;
        }
      }
      fmt::print("{}", FormatAligned(*t));
      if (!reason.empty()) {
        fmt::print(stderr, "evalharness: the libtorch learners are unavailable: {}\n", reason);
      }
      if (opts_.what == "agents" && agents::HasTorchAgents()) {
        // Whether the learners' `precision: bf16` runs natively here, said once under the table.
        const std::string why = agents::PrecisionUnsupportedBecause(agents::Precision::kBf16);
        fmt::print("\nlearners' precision: fp32 (default); bf16 {}\n",
                   why.empty() ? "native on this CPU" : "refused here: " + why);
      }
      for (const auto& g : GroupByReason(not_runnable)) {
        fmt::print(
            stderr, "evalharness: {} not runnable here: {}\n",
            g.tasks.size() == 1 ? g.tasks[0] : fmt::format("{} tasks", g.tasks.size()),
            g.tasks.size() == 1 ? SplitUnrunnableReason(g.tasks[0], g.full[0]).specific : g.reason);
      }
    }
    if (opts_.what == "agents" && !agents::HasTorchAgents()) {
      fmt::print(stderr,
                 "evalharness: built without libtorch (EVALHARNESS_WITH_TORCH=OFF): sac, baseline "
                 "and its ablations are not available\n");
    }
    return kExitOk;
  }

 private:
  const CommonOptions& common_;
  ListOptions opts_;
};

std::unique_ptr<Command> MakeListCommand(CLI::App& app, const CommonOptions& common) {
  return std::make_unique<ListCommand>(app, common);
}

}  // namespace eh::harness
