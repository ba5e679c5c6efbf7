// `evalharness tasks register|list|remove`: environments living in another process (any
// language, speaking the environment role of docs/protocol.md) registered as tasks with their
// tags and normalisation, and emulator commands attached to the built-in ale/ games. (`tags`
// is a different command: declared against measured tags.)
#include <fmt/format.h>

#include <algorithm>
#include <filesystem>

#include "common/names.h"
#include "harness/commands/commands.h"
#include "harness/commands/registrations_cli.h"
#include "harness/exit_codes.h"
#include "harness/table.h"

namespace eh::harness {

Result<TaskContext> LoadTaskContext(const CommonOptions& common) {
  auto tasks = suites::TaskCatalogue::Load(common.tasks_file);
  EH_TRY(tasks);
  auto cells = categories::LoadCategories(common.categories_file, tasks->table());
  EH_TRY(cells);
  std::error_code ec;
  if (!common.db_path.empty() && std::filesystem::is_regular_file(common.db_path, ec)) {
    // Read-only, and quietly without: a database this command cannot read is its own error.
    if (auto db = db::Database::Open(common.db_path, db::OpenMode::kReadOnly)) {
      if (auto stored = db->StoredCells()) {
        for (const auto& s : *stored) {
          if (cells->Find(s.id)) continue;  // the file's or the built-in definition wins
          auto one = categories::CategorySet::Parse(
              R"({"categories": [)" + s.definition + "]}",
              fmt::format("{} (stored from {})", common.db_path, s.origin), tasks->table());
          if (one && cells->Merge(*one)) continue;
          fmt::print(stderr, "evalharness: warning: stored category '{}' left out: {}\n",
                     Printable(s.id), one ? "its id is taken" : one.error().message);
        }
      }
    }
  }
  return TaskContext{std::move(*tasks), std::move(*cells)};
}

Status RememberCells(db::Database& db, const categories::CategorySet& cells) {
  std::vector<db::StoredCell> stored;
  for (const auto& c : cells.all()) stored.push_back({c.id, c.origin, c.definition});
  return db.StoreCells(stored);
}

namespace {

template <class E>
std::string Join(const std::vector<E>& v) {
  std::vector<std::string> s;
  for (const auto& e : v) s.push_back(categories::ToString(e));
  return fmt::format("{}", fmt::join(s, ","));
}

// Parses a comma-separated list of enum values with `parse`.
template <class E, class ParseFn>
Result<std::vector<E>> ParseList(const std::vector<std::string>& names, ParseFn parse) {
  std::vector<E> out;
  for (const auto& n : names) {
    auto v = parse(n);
    EH_TRY(v);
    if (std::find(out.begin(), out.end(), *v) == out.end()) out.push_back(*v);
  }
  return out;
}

class TasksCommand final : public Command {
 public:
  TasksCommand(CLI::App& app, const CommonOptions& common) : common_(common) {
    app_ = app.add_subcommand("tasks", "Register, list and remove external environments as tasks");
    app_->require_subcommand(1);
    reg_ = app_->add_subcommand(
        "register", "Register an environment command as a task (or attach one to an ale/ game)");
    reg_->add_option("name", name_, "SUITE/TASK, e.g. ext/my-game, or a built-in ale/ game")
        ->required();
    reg_->add_option("--command", reg_entry_.command,
                     "Shell command that starts the environment (docs/protocol.md)")
        ->required();
    tag_options_.push_back(
        reg_->add_option("--suite", suite_, "The task's suite (default: the name's prefix)"));
    tag_options_.push_back(
        reg_->add_option("--actions", actions_, "discrete | continuous (required for new tasks)"));
    tag_options_.push_back(reg_->add_option("--reward-density", density_,
                                            "dense | dense+ | sparse (required for new tasks)"));
    tag_options_.push_back(
        reg_->add_option("--group", groups_,
                         "Finer task labels cells select on, e.g. dense, human-optimal "
                         "(comma-separated)")
            ->delimiter(','));
    tag_options_.push_back(
        reg_->add_option("--random-score", random_, "Normalisation: the return that scores 0"));
    tag_options_.push_back(reg_->add_option("--reference-score", reference_,
                                            "Normalisation: the return that scores 1"));
    tag_options_.push_back(reg_->add_option("--normalisation-source", source_,
                                            "Where the two scores come from (shown in reports)"));
    reg_->add_option("--distractor", distractors_,
                     "Distractor settings the environment implements (default none; "
                     "comma-separated)")
        ->delimiter(',');
    reg_->add_option("--centring", centrings_,
                     "Centring settings the environment implements (default centred)")
        ->delimiter(',');
    reg_->add_option("--timeout", reg_entry_.timeout_s, "Per-message reply timeout in seconds")
        ->check(CLI::PositiveNumber);
    reg_->add_flag("--force", force_, "Replace an existing registration of that name");
    cli_.Add(app_, reg_, "Registered tasks (`list tasks` shows every task)", "task");
  }

  int Execute() override {
    auto registered = suites::LoadTaskRegistrations(common_.tasks_file);
    if (!registered) return ReportError(registered.error());
    if (reg_->parsed()) return Register(*registered);
    if (cli_.removing()) return Remove(*registered);
    return List(*registered);
  }

 private:
  // Fills the registration from the flags: an ale/ game attaches (no tags allowed), anything
  // else is a new task whose action type and reward density must be given.
  Result<suites::TaskRegistration> FromFlags() {
    suites::TaskRegistration r = reg_entry_;
    r.info.name = name_;
    auto d = ParseList<categories::Distractor>(
        distractors_.empty() ? std::vector<std::string>{"none"} : distractors_,
        categories::ParseDistractor);
    if (!d) return tl::unexpected(WithContext(d.error(), "--distractor"));
    r.distractors = *d;
    auto c = ParseList<categories::Centring>(
        centrings_.empty() ? std::vector<std::string>{"centred"} : centrings_,
        categories::ParseCentring);
    if (!c) return tl::unexpected(WithContext(c.error(), "--centring"));
    r.centrings = *c;
    if (name_.rfind("ale/", 0) == 0) {
      r.attached = true;
      for (const auto* o : tag_options_) {
        if (o->count() > 0) {
          return Fail(ErrorCode::kInvalidArgument,
                      fmt::format("{} is a built-in Atari 100k game: its tags and random/human "
                                  "normalisation are the table's, so {} is not accepted (give "
                                  "--command, --timeout, --distractor, --centring)",
                                  name_, o->get_name()));
        }
      }
      return r;
    }
    const auto slash = name_.find('/');
    r.info.suite = suite_.empty() && slash != std::string::npos ? name_.substr(0, slash) : suite_;
    if (actions_.empty() || density_.empty()) {
      return Fail(ErrorCode::kInvalidArgument,
                  "a new task needs --actions (discrete | continuous) and --reward-density "
                  "(dense | dense+ | sparse): cells select tasks by them");
    }
    auto at = categories::ParseActionType(actions_);
    if (!at) return tl::unexpected(WithContext(at.error(), "--actions"));
    r.info.action_type = *at;
    auto rd = categories::ParseRewardDensity(density_);
    if (!rd) return tl::unexpected(WithContext(rd.error(), "--reward-density"));
    r.info.reward_density = *rd;
    r.info.groups = groups_;
    if (random_.has_value() != reference_.has_value()) {
      return Fail(ErrorCode::kInvalidArgument,
                  "give both --random-score and --reference-score (or neither: raw returns)");
    }
    if (random_) {
      r.info.normalisation = {
          *random_, *reference_,
          source_.empty() ? "registered with evalharness tasks register" : source_};
    } else {
      r.info.normalisation = {0.0, 1.0, source_.empty() ? "none registered: raw return" : source_};
    }
    return r;
  }

  int Register(std::vector<suites::TaskRegistration>& registered) {
    auto r = FromFlags();
    if (!r) return ReportError(r.error());
    if (auto st = suites::ValidateTaskRegistration(*r); !st) return ReportError(st.error());
    auto same = [&](const suites::TaskRegistration& o) { return o.info.name == r->info.name; };
    const auto it = std::find_if(registered.begin(), registered.end(), same);
    if (it != registered.end() && !force_) {
      return ReportError(
          {ErrorCode::kInvalidArgument,
           "task '" + r->info.name + "' is already registered (--force replaces it)"});
    }
    if (it != registered.end()) {
      *it = *r;
    } else {
      registered.push_back(*r);
    }
    // The whole set must still load (e.g. a categories file naming tasks stays valid).
    if (auto all = suites::TaskCatalogue::Make(registered); !all) return ReportError(all.error());
    if (auto st = suites::SaveTaskRegistrations(common_.tasks_file, registered); !st) {
      return ReportError(st.error());
    }
    fmt::print(stderr, "evalharness: {} task '{}' in {}\n",
               r->attached ? "attached an environment command to" : "registered", r->info.name,
               common_.tasks_file);
    return kExitOk;
  }

  int Remove(std::vector<suites::TaskRegistration>& registered) {
    if (auto st =
            cli_.Erase(&registered, "registered task", [](const auto& r) { return r.info.name; });
        !st) {
      return ReportError(st.error());
    }
    if (auto st = suites::SaveTaskRegistrations(common_.tasks_file, registered); !st) {
      return ReportError(st.error());
    }
    fmt::print(stderr, "evalharness: removed task '{}' from {} (its stored runs stay reportable)\n",
               cli_.remove_name(), common_.tasks_file);
    return kExitOk;
  }

  int List(const std::vector<suites::TaskRegistration>& registered) {
    auto catalogue = suites::TaskCatalogue::Make(registered);
    if (!catalogue) return ReportError(catalogue.error());
    TextTable t;
    t.header = {"name",  "kind",          "suite",     "action_type", "reward_density",
                "group", "normalisation", "pipelines", "command"};
    for (const auto& r : registered) {
      const auto* info = *catalogue->table().Find(r.info.name);
      t.rows.push_back(
          {r.info.name, r.attached ? "attached" : "registered", info->suite,
           categories::ToString(info->action_type), categories::ToString(info->reward_density),
           fmt::format("{}", fmt::join(info->groups, ",")),
           fmt::format("random {:g}, reference {:g}", info->normalisation.random,
                       info->normalisation.reference),
           "distractor " + Join(r.distractors) + "; centring " + Join(r.centrings), r.command});
    }
    cli_.Print(t);
    return kExitOk;
  }

  const CommonOptions& common_;
  CLI::App* reg_ = nullptr;
  RegistrationsCli cli_;
  std::vector<CLI::Option*> tag_options_;
  suites::TaskRegistration reg_entry_;
  std::string name_, suite_, actions_, density_, source_;
  std::vector<std::string> groups_, distractors_, centrings_;
  std::optional<double> random_, reference_;
  bool force_ = false;
};

}  // namespace

std::unique_ptr<Command> MakeTasksCommand(CLI::App& app, const CommonOptions& common) {
  return std::make_unique<TasksCommand>(app, common);
}

}  // namespace eh::harness
