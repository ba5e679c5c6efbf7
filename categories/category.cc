#include "categories/category.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "categories/tasks.h"
#include "common/json_depth.h"
#include "common/names.h"
#include "common/utf8.h"

namespace eh::embedded {
extern const char kCategoriesJson[];
}

namespace eh::categories {
namespace {

template <class T>
bool Allows(const std::vector<T>& allowed, const T& v) {
  return allowed.empty() || std::find(allowed.begin(), allowed.end(), v) != allowed.end();
}

// Reads a predicate that may be a single string or a list of strings.
Result<std::vector<std::string>> StringList(const nlohmann::json& where, const char* key,
                                            const std::string& where_am_i) {
  std::vector<std::string> out;
  if (!where.contains(key)) return out;
  const auto& v = where.at(key);
  if (v.is_string()) {
    out.push_back(v.get<std::string>());
  } else if (v.is_array()) {
    for (const auto& e : v) {
      if (!e.is_string()) {
        return Fail(ErrorCode::kInvalidArgument,
                    fmt::format("{}: '{}' must hold strings", where_am_i, key));
      }
      out.push_back(e.get<std::string>());
    }
  } else {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("{}: '{}' must be a string or a list of strings", where_am_i, key));
  }
  return out;
}

template <class E, class ParseFn>
Result<std::vector<E>> EnumList(const nlohmann::json& where, const char* key,
                                const std::string& where_am_i, ParseFn parse) {
  auto names = StringList(where, key, where_am_i);
  EH_TRY(names);
  std::vector<E> out;
  for (const auto& n : *names) {
    auto v = parse(n);
    if (!v) return tl::unexpected(WithContext(v.error(), where_am_i + ": '" + key + "'"));
    out.push_back(*v);
  }
  return out;
}

Result<CategoryInstance> ParseInstance(const nlohmann::json& j, const std::string& here,
                                       const TaskTable& table) {
  static const std::vector<std::string> kKeys = {"suite", "action_type", "reward_density",
                                                 "group", "tasks",       "note"};
  if (!j.is_object()) return Fail(ErrorCode::kInvalidArgument, here + ": must be an object");
  for (const auto& [key, value] : j.items()) {
    if (std::find(kKeys.begin(), kKeys.end(), key) == kKeys.end()) {
      return Fail(ErrorCode::kInvalidArgument,
                  here + ": " + UnknownNameMessage("instance key", key, kKeys));
    }
  }
  if (!j.contains("suite") || !j.at("suite").is_string()) {
    return Fail(ErrorCode::kInvalidArgument, here + ": each instance needs a string 'suite'");
  }
  CategoryInstance in;
  in.suite = j.at("suite").get<std::string>();
  if (j.contains("note") && j.at("note").is_string()) in.note = j.at("note").get<std::string>();
  auto groups = StringList(j, "group", here);
  EH_TRY(groups);
  in.groups = *groups;
  auto tasks = StringList(j, "tasks", here);
  EH_TRY(tasks);
  for (const auto& t : *tasks) {
    auto found = table.Find(t);
    if (!found) return tl::unexpected(WithContext(found.error(), here));
    if ((*found)->suite != in.suite) {
      return Fail(ErrorCode::kInvalidArgument,
                  fmt::format("{}: task '{}' is not in suite '{}'", here, t, in.suite));
    }
  }
  in.tasks = *tasks;
  auto at = EnumList<ActionType>(j, "action_type", here, ParseActionType);
  EH_TRY(at);
  in.action_types = *at;
  auto rd = EnumList<RewardDensity>(j, "reward_density", here, ParseRewardDensity);
  EH_TRY(rd);
  in.reward_densities = *rd;
  return in;
}

// A cell's "agents" object: family name -> agent name, in family-name order.
Result<std::vector<CellAgent>> ParseCellAgents(const nlohmann::json& j, const std::string& here) {
  if (!j.is_object()) {
    return Fail(ErrorCode::kInvalidArgument,
                here + ": 'agents' must be an object of family name -> agent name");
  }
  std::vector<CellAgent> out;
  for (const auto& [family, agent] : j.items()) {
    if (!agent.is_string()) {
      return Fail(ErrorCode::kInvalidArgument,
                  fmt::format("{}: agents['{}'] must be an agent's name", here, Printable(family)));
    }
    CellAgent a{family, agent.get<std::string>()};
    auto ok = CheckName("agent family", a.family, NameKind::kLabel);
    if (ok) ok = CheckName("agent name", a.agent, NameKind::kIdentifier);
    if (!ok) return Fail(ErrorCode::kInvalidArgument, here + ": " + ok.error().message);
    out.push_back(std::move(a));
  }
  return out;
}

Result<Category> ParseCell(const nlohmann::json& j, const std::string& origin, size_t index,
                           const TaskTable& table) {
  std::string here = fmt::format("{}: categories[{}]", origin, index);
  if (!j.is_object() || !j.contains("id") || !j.at("id").is_string()) {
    return Fail(ErrorCode::kInvalidArgument, here + ": each category needs a string 'id'");
  }
  Category c;
  c.id = j.at("id").get<std::string>();
  if (auto named = CheckName("category id", c.id, NameKind::kIdentifier); !named) {
    return Fail(ErrorCode::kInvalidArgument, here + ": " + named.error().message);
  }
  c.origin = origin;
  c.definition = j.dump();
  here += " (" + c.id + ")";
  if (j.contains("description") && j.at("description").is_string()) {
    c.description = j.at("description").get<std::string>();
  }
  static const std::vector<std::string> kKeys = {"suite",    "action_type", "reward_density",
                                                 "group",    "tasks",       "distractor",
                                                 "centring", "augmentation"};
  const nlohmann::json where = j.value("where", nlohmann::json::object());
  if (!where.is_object())
    return Fail(ErrorCode::kInvalidArgument, here + ": 'where' must be an object");
  for (const auto& [key, value] : where.items()) {
    if (std::find(kKeys.begin(), kKeys.end(), key) == kKeys.end()) {
      return Fail(ErrorCode::kInvalidArgument,
                  here + ": " + UnknownNameMessage("predicate", key, kKeys));
    }
  }
  auto suites = StringList(where, "suite", here);
  EH_TRY(suites);
  c.suites = *suites;
  auto groups = StringList(where, "group", here);
  EH_TRY(groups);
  c.groups = *groups;
  auto tasks = StringList(where, "tasks", here);
  EH_TRY(tasks);
  for (const auto& t : *tasks) {
    auto found = table.Find(t);
    if (!found) return tl::unexpected(WithContext(found.error(), here));
  }
  c.tasks = *tasks;
  auto at = EnumList<ActionType>(where, "action_type", here, ParseActionType);
  EH_TRY(at);
  c.action_types = *at;
  auto rd = EnumList<RewardDensity>(where, "reward_density", here, ParseRewardDensity);
  EH_TRY(rd);
  c.reward_densities = *rd;
  auto di = EnumList<Distractor>(where, "distractor", here, ParseDistractor);
  EH_TRY(di);
  c.distractors = *di;
  auto ce = EnumList<Centring>(where, "centring", here, ParseCentring);
  EH_TRY(ce);
  c.centrings = *ce;
  auto au = EnumList<Augmentation>(where, "augmentation", here, ParseAugmentation);
  EH_TRY(au);
  c.augmentations = *au;
  if (j.contains("instances")) {
    const auto& list = j.at("instances");
    if (!list.is_array()) {
      return Fail(ErrorCode::kInvalidArgument, here + ": 'instances' must be a list");
    }
    for (size_t i = 0; i < list.size(); ++i) {
      auto in = ParseInstance(list[i], fmt::format("{}: instances[{}]", here, i), table);
      EH_TRY(in);
      for (const auto& other : c.instances) {
        if (other.suite == in->suite) {
          return Fail(ErrorCode::kInvalidArgument,
                      fmt::format("{}: suite '{}' is instantiated twice", here, in->suite));
        }
      }
      c.instances.push_back(std::move(*in));
    }
  }
  if (j.contains("agents")) {
    auto agents = ParseCellAgents(j.at("agents"), here);
    EH_TRY(agents);
    c.agents = std::move(*agents);
  }
  return c;
}

}  // namespace

bool CategoryInstance::SelectsTask(const TaskInfo& task) const {
  if (task.suite != suite || !Allows(action_types, task.action_type) ||
      !Allows(reward_densities, task.reward_density) || !Allows(tasks, task.name)) {
    return false;
  }
  if (groups.empty()) return true;
  return std::any_of(task.groups.begin(), task.groups.end(),
                     [&](const std::string& g) { return Allows(groups, g); });
}

bool CategoryInstance::SelectsTags(const TaskInfo& task) const {
  if (!tasks.empty() || !Allows(action_types, task.action_type) ||
      !Allows(reward_densities, task.reward_density)) {
    return false;
  }
  if (groups.empty()) return true;
  return std::any_of(task.groups.begin(), task.groups.end(),
                     [&](const std::string& g) { return Allows(groups, g); });
}

bool Category::SelectsTask(const TaskInfo& task) const {
  if (!Allows(suites, task.suite) || !Allows(action_types, task.action_type) ||
      !Allows(reward_densities, task.reward_density) || !Allows(tasks, task.name)) {
    return false;
  }
  if (!instances.empty()) {
    const auto own =
        std::find_if(instances.begin(), instances.end(),
                     [&](const CategoryInstance& in) { return in.suite == task.suite; });
    if (own != instances.end()) {
      if (!own->SelectsTask(task)) return false;
    } else if (!task.registered ||
               std::none_of(instances.begin(), instances.end(),
                            [&](const CategoryInstance& in) { return in.SelectsTags(task); })) {
      // A built-in suite the cell does not instantiate stays out; a user's suite stands in
      // for any instance whose tags its task carries (docs/categories.md).
      return false;
    }
  }
  if (groups.empty()) return true;
  return std::any_of(task.groups.begin(), task.groups.end(),
                     [&](const std::string& g) { return Allows(groups, g); });
}

std::vector<std::string> Category::Suites(const TaskTable& table) const {
  std::vector<std::string> out;
  for (const auto& in : instances) out.push_back(in.suite);
  for (const auto* t : Tasks(table)) {
    if (std::find(out.begin(), out.end(), t->suite) == out.end()) out.push_back(t->suite);
  }
  return out;
}

std::vector<const TaskInfo*> Category::TasksOfSuite(const std::string& suite,
                                                    const TaskTable& table) const {
  std::vector<const TaskInfo*> out;
  for (const auto* t : Tasks(table)) {
    if (t->suite == suite) out.push_back(t);
  }
  return out;
}

bool Category::Contains(const RunProperties& run) const {
  return run.task != nullptr && SelectsTask(*run.task) &&
         Allows(distractors, run.pipeline.distractor) && Allows(centrings, run.pipeline.centring) &&
         Allows(augmentations, run.pipeline.augmentation);
}

Result<Pipeline> Category::RunPipeline() const {
  Pipeline p;
  auto ambiguous = [&](const char* what) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("category {} allows several {} values, so it can be reported on but "
                            "not run; define a cell with one value to run it",
                            id, what));
  };
  if (distractors.size() > 1) return ambiguous("distractor");
  if (centrings.size() > 1) return ambiguous("centring");
  if (augmentations.size() > 1) return ambiguous("augmentation");
  if (!distractors.empty()) p.distractor = distractors[0];
  if (!centrings.empty()) p.centring = centrings[0];
  if (!augmentations.empty()) p.augmentation = augmentations[0];
  return p;
}

std::vector<const TaskInfo*> Category::Tasks(const TaskTable& table) const {
  std::vector<const TaskInfo*> out;
  for (const auto& t : table.all()) {
    if (SelectsTask(t)) out.push_back(&t);
  }
  return out;
}

Result<CategorySet> CategorySet::Builtin(const TaskTable& table) {
  return Parse(embedded::kCategoriesJson, "builtin", table);
}

Result<CategorySet> CategorySet::Parse(const std::string& json_text, const std::string& origin,
                                       const TaskTable& table) {
  if (auto deep = JsonTooDeepAt(json_text)) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("{}: {}: nested more than {} levels deep (a categories file needs 4)",
                            origin, DescribeOffset(json_text, *deep), kMaxJsonDepth));
  }
  auto parsed = ParseJsonText(json_text);
  if (!parsed) return Fail(ErrorCode::kInvalidArgument, origin + ": " + parsed.error().message);
  nlohmann::json doc = std::move(*parsed);
  if (!doc.is_object() || !doc.contains("categories") || !doc.at("categories").is_array()) {
    return Fail(ErrorCode::kInvalidArgument,
                origin + ": expected an object with a 'categories' list");
  }
  CategorySet set;
  const auto& cells = doc.at("categories");
  if (cells.size() > kMaxCells) {
    return Fail(
        ErrorCode::kInvalidArgument,
        fmt::format("{}: {} categories; a file holds at most {}", origin, cells.size(), kMaxCells));
  }
  // Every cell is checked, so one pass over a hand-written file shows all its mistakes.
  std::set<std::string> ids;
  std::vector<Error> errors;
  for (size_t i = 0; i < cells.size(); ++i) {
    auto c = ParseCell(cells[i], origin, i, table);
    if (!c) {
      errors.push_back(c.error());
    } else if (!ids.insert(c->id).second) {
      errors.push_back({ErrorCode::kInvalidArgument,
                        fmt::format("{}: category id '{}' defined twice", origin, c->id)});
    } else {
      set.cells_.push_back(std::move(*c));
    }
  }
  if (errors.size() == 1) return tl::unexpected(errors.front());
  if (!errors.empty()) {
    constexpr size_t kShown = 20;
    std::vector<std::string> lines;
    for (size_t i = 0; i < errors.size() && i < kShown; ++i) lines.push_back(errors[i].message);
    if (errors.size() > kShown)
      lines.push_back(fmt::format("... and {} more", errors.size() - kShown));
    return Fail(errors.front().code, fmt::format("{} errors in {}:\n  {}", errors.size(), origin,
                                                 fmt::join(lines, "\n  ")));
  }
  return set;
}

Result<CategorySet> CategorySet::FromFile(const std::string& path, const TaskTable& table) {
  std::ifstream in(path);
  if (!in) return Fail(ErrorCode::kNotFound, "cannot read categories file '" + path + "'");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return Parse(buffer.str(), path, table);
}

Status CategorySet::Merge(const CategorySet& other) {
  std::map<std::string, const Category*> have;
  for (const auto& c : cells_) have.emplace(c.id, &c);
  std::vector<std::string> taken;
  for (const auto& c : other.cells_) {
    if (auto it = have.find(c.id); it != have.end()) {
      taken.push_back(fmt::format("{}: category id '{}' is already defined ({})", c.origin, c.id,
                                  it->second->origin));
    }
  }
  if (!taken.empty()) {
    return Fail(ErrorCode::kInvalidArgument, fmt::format("{}", fmt::join(taken, "\n")));
  }
  cells_.insert(cells_.end(), other.cells_.begin(), other.cells_.end());
  return {};
}

Result<const Category*> CategorySet::Find(const std::string& id) const {
  for (const auto& c : cells_) {
    if (c.id == id) return &c;
  }
  return Fail(ErrorCode::kInvalidArgument, UnknownNameMessage("category", id, Ids()));
}

std::vector<std::string> CategorySet::Ids() const {
  std::vector<std::string> ids;
  for (const auto& c : cells_) ids.push_back(c.id);
  return ids;
}

std::vector<const Category*> CategorySet::CellsOf(const RunProperties& run) const {
  std::vector<const Category*> out;
  for (const auto& c : cells_) {
    if (c.Contains(run)) out.push_back(&c);
  }
  return out;
}

Result<CategorySet> LoadCategories(const std::string& categories_file, const TaskTable& table) {
  auto set = CategorySet::Builtin(table);
  if (!set) return set;
  if (categories_file.empty()) return set;
  auto user = CategorySet::FromFile(categories_file, table);
  if (!user) return user;
  EH_TRY(set->Merge(*user));
  return set;
}

}  // namespace eh::categories
