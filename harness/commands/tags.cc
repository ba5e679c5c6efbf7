// `evalharness tags [--measure]`: declared task tags beside measured ones.
#include <fmt/format.h>

#include "categories/tasks.h"
#include "harness/commands/commands.h"
#include "harness/diagnostics/tag_measure.h"
#include "harness/exit_codes.h"
#include "harness/table.h"
#include "results_db/database.h"
#include "suites/registry.h"

namespace eh::harness {
namespace {

class TagsCommand final : public Command {
 public:
  TagsCommand(CLI::App& app, const CommonOptions& common) : common_(common) {
    app_ = app.add_subcommand("tags", "Show declared task tags and measure them from rollouts");
    app_->add_flag("--measure", measure_, "Measure with random-policy rollouts and store them");
    app_->add_option("--task", tasks_, "Only these tasks (comma-separated)")->delimiter(',');
    app_->add_option("--episodes", episodes_, "Episodes per task when measuring")
        ->check(CLI::Range(1, 10000));
    app_->add_option("--seed", seed_, "Seed of the measuring rollouts");
    app_->add_option("--pixel-steps", pixel_steps_, "Agent steps per pixel measurement")
        ->check(CLI::Range(1, 100000));
    app_->add_option("--planner-episodes", planner_episodes_,
                     "With --measure: also play arcade games with the rollout planner (the "
                     "reference score) for this many episodes")
        ->check(CLI::Range(1, 10000));
    app_->add_option("--planner-rollouts", planner_.rollouts,
                     "Random action sequences the planner tries per action")
        ->check(CLI::Range(1, 4096));
    app_->add_option("--planner-depth", planner_.depth, "Frames per planner sequence")
        ->check(CLI::Range(1, 1000));
    app_->add_option("--planner-loss-penalty", planner_.loss_penalty,
                     "Subtracted from a planner future that loses the game")
        ->check(CLI::Range(0.0, 1e6));
    app_->add_option("--planner-optimism", planner_.optimism,
                     "Weight of an action's best future against its mean one")
        ->check(CLI::Range(0.0, 1.0));
  }

  int Execute() override {
    auto catalogue = suites::TaskCatalogue::Load(common_.tasks_file);
    if (!catalogue) return ReportError(catalogue.error());
    auto tasks = SelectTasks(*catalogue);
    if (!tasks) return ReportError(tasks.error());
    std::vector<db::MeasuredTag> measured;
    if (measure_) {
      auto m = Measure(*catalogue, *tasks);
      if (!m) return ReportError(m.error());
      measured = std::move(*m);
    } else if (auto db = db::Database::Open(common_.db_path, db::OpenMode::kReadOnly)) {
      if (auto m = db->MeasuredTags()) measured = *m;
    }
    fmt::print("{}", FormatAligned(DensityTable(*tasks, measured)));
    if (auto pixels = PixelTable(*tasks, measured); !pixels.rows.empty()) {
      fmt::print("\n{}", FormatAligned(pixels));
    }
    if (auto games = GameTable(*tasks, measured); !games.rows.empty()) {
      fmt::print("\n{}", FormatAligned(games));
    }
    return kExitOk;
  }

 private:
  using Tasks = std::vector<const categories::TaskInfo*>;

  // The tasks --task names, or every task that runs here: the compiled ones and every
  // registered environment.
  Result<Tasks> SelectTasks(const suites::TaskCatalogue& catalogue) const {
    const categories::TaskTable& known = catalogue.table();
    Tasks tasks;
    for (const auto& name : tasks_) {
      EH_ASSIGN_OR_RETURN(const categories::TaskInfo* t, known.Find(name));
      tasks.push_back(t);
    }
    if (tasks.empty()) {
      for (const auto& name : suites::ImplementedTasks()) tasks.push_back(*known.Find(name));
      for (const auto& r : catalogue.registrations()) tasks.push_back(*known.Find(r.info.name));
    }
    return tasks;
  }

  // Rolls out every task and stores what it measured, task by task (a failure keeps the
  // tasks measured before it).
  Result<std::vector<db::MeasuredTag>> Measure(const suites::TaskCatalogue& catalogue,
                                               const Tasks& tasks) const {
    EH_ASSIGN_OR_RETURN(auto db, db::Database::Open(common_.db_path));
    std::vector<db::MeasuredTag> measured;
    for (const auto* t : tasks) {
      EH_ASSIGN_OR_RETURN(auto m, MeasureRewardDensity(catalogue, t->name, episodes_, seed_));
      if (categories::InSuite(*t,
                              categories::BuiltinSuite::kDmc)) {  // robot and background pixels
                                                                  // exist in the control suite only
        EH_ASSIGN_OR_RETURN(auto p, MeasurePixelTags(t->name, 1, pixel_steps_, seed_));
        m.insert(m.end(), p.begin(), p.end());
      }
      if (categories::InSuite(*t, categories::BuiltinSuite::kArcade) && planner_episodes_ > 0) {
        EH_ASSIGN_OR_RETURN(auto p,
                            MeasurePlannerReturn(t->name, planner_episodes_, seed_, planner_));
        m.insert(m.end(), p.begin(), p.end());
      }
      EH_TRY(db.StoreMeasuredTags(m));
      measured.insert(measured.end(), m.begin(), m.end());
    }
    return measured;
  }

  // Declared reward density beside the measured fraction of rewarded steps.
  static TextTable DensityTable(const Tasks& tasks, const std::vector<db::MeasuredTag>& measured) {
    TextTable table;
    table.header = {"task",
                    "declared_reward_density",
                    "nonzero_reward_fraction",
                    "mean_step_reward",
                    "episodes",
                    "check"};
    for (const auto* t : tasks) {
      std::string fraction = "-", mean = "-", episodes = "-", check = "not measured";
      for (const auto& m : measured) {
        if (m.task != t->name) continue;
        if (m.key == "nonzero_reward_fraction") {
          episodes = std::to_string(m.episodes);
          fraction = fmt::format("{:.4f}", m.value);
          const auto w = DensityDisagreement(t->name, t->reward_density, m.value);
          check = w.empty() ? "agrees" : "DISAGREES: " + w;
        }
        if (m.key == "mean_step_reward") mean = fmt::format("{:.4f}", m.value);
      }
      table.rows.push_back(
          {t->name, categories::ToString(t->reward_density), fraction, mean, episodes, check});
    }
    return table;
  }

  // Pixel tags: how much of the frame the distractor takes, where the robot sits per setting.
  static TextTable PixelTable(const Tasks& tasks, const std::vector<db::MeasuredTag>& measured) {
    TextTable pixels;
    pixels.header = {"task", "distractor_fraction"};
    for (const std::string& c : categories::kCentringNames.Names()) {
      pixels.header.push_back("area/" + c);
      pixels.header.push_back("dx/" + c);
    }
    for (const auto* t : tasks) {
      std::vector<std::string> row(pixels.header.size(), "-");
      row[0] = t->name;
      bool any = false;
      for (const auto& m : measured) {
        if (m.task != t->name) continue;
        std::string key = m.key;
        if (key == "distractor_pixel_fraction") key = "distractor_fraction";
        if (key.rfind("robot_area/", 0) == 0) key = "area/" + key.substr(11);
        if (key.rfind("robot_centroid_dx/", 0) == 0) key = "dx/" + key.substr(18);
        for (size_t i = 1; i < pixels.header.size(); ++i) {
          if (pixels.header[i] == key) {
            row[i] = fmt::format("{:+.3f}", m.value);
            any = true;
          }
        }
      }
      if (any) pixels.rows.push_back(row);
    }
    return pixels;
  }

  // Games: the measured random score beside the one the normalisation uses.
  static TextTable GameTable(const Tasks& tasks, const std::vector<db::MeasuredTag>& measured) {
    TextTable games;
    games.header = {"task",           "random_return",           "normalisation_random",
                    "planner_return", "normalisation_reference", "rewarded_episode_fraction"};
    for (const auto* t : tasks) {
      std::string ret = "-", fraction = "-", planner = "-";
      for (const auto& m : measured) {
        if (m.task != t->name) continue;
        if (m.key == "random_return") ret = fmt::format("{:.4f}", m.value);
        if (m.key == "rewarded_episode_fraction") fraction = fmt::format("{:.4f}", m.value);
        if (m.key == "planner_return") planner = fmt::format("{:.2f}", m.value);
      }
      if (ret != "-") {
        games.rows.push_back({t->name, ret, fmt::format("{:.4f}", t->normalisation.random), planner,
                              fmt::format("{:.2f}", t->normalisation.reference), fraction});
      }
    }
    return games;
  }

  const CommonOptions& common_;
  bool measure_ = false;
  std::vector<std::string> tasks_;
  int episodes_ = 5;
  uint64_t seed_ = 0;
  int pixel_steps_ = 100;
  int planner_episodes_ = 0;
  suites::arcade::PlannerConfig planner_;
};

}  // namespace

std::unique_ptr<Command> MakeTagsCommand(CLI::App& app, const CommonOptions& common) {
  return std::make_unique<TagsCommand>(app, common);
}

}  // namespace eh::harness
