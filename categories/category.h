// Category cells (C1–C8 and user-defined): predicates over a run's task tags and pipeline.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "categories/properties.h"
#include "categories/tasks.h"

namespace eh::categories {

/// One suite's instantiation of a cell: which of that suite's tasks stand for the cell's
/// properties (e.g. C1's dense games are Atari 100k games in `ale` and grid games in `arcade`).
/// Lists work as in Category; `suite` is required.
struct CategoryInstance {
  std::string suite;
  std::vector<ActionType> action_types;
  std::vector<RewardDensity> reward_densities;
  std::vector<std::string> groups;
  std::vector<std::string> tasks;
  std::string note;  ///< why these tasks (shown by `list categories`)

  /// Whether `task` is one of this instance's tasks.
  bool SelectsTask(const TaskInfo& task) const;

  /// Whether `task`'s tags (action type, density, groups) pass this instance's predicates,
  /// whatever its suite; false when the instance names explicit tasks. This is how a
  /// registered task of a suite the cell has no instance of is matched.
  bool SelectsTags(const TaskInfo& task) const;
};

/// The agent that stands for one method family in a cell (the paper's method table), which
/// `run --category` plans by default.
struct CellAgent {
  std::string family;  ///< the family as agents name theirs ("Baseline-v0", "Contrastive", ...)
  std::string agent;   ///< a registered agent's name
};

/// One cell. Every list is a set of allowed values; an empty list allows anything. A run belongs
/// to the cell iff its task and pipeline satisfy every list (and, when the cell lists
/// instances, one instance selects its task).
struct Category {
  std::string id;
  std::string description;
  std::string origin;      ///< "builtin" or the file it was read from
  std::string definition;  ///< its JSON object as read (what a database stores of it)
  std::vector<std::string> suites;
  std::vector<ActionType> action_types;
  std::vector<RewardDensity> reward_densities;
  std::vector<std::string> groups;  ///< task must carry one of these group labels
  std::vector<std::string> tasks;   ///< explicit task names
  std::vector<Distractor> distractors;
  std::vector<Centring> centrings;
  std::vector<Augmentation> augmentations;
  /// Per-suite instantiations; empty = the predicates above select tasks on their own.
  std::vector<CategoryInstance> instances;
  /// Each family's agent in this cell, by family name; empty = the cell names none, and `run`
  /// plans the agents marked for cells without a table (AgentInfo::in_default_set).
  std::vector<CellAgent> agents;

  /// Whether `task` passes the task-level predicates (suite, action type, density, group, names).
  /// With instances: the instance of the task's suite must select it; a registered task of a
  /// suite without an instance is selected when any instance's tags select it (SelectsTags).
  bool SelectsTask(const TaskInfo& task) const;

  /// The suites the cell's tasks come from, in instance order (then table order).
  std::vector<std::string> Suites(const TaskTable& tasks) const;

  /// The cell's tasks from one suite, in table order.
  std::vector<const TaskInfo*> TasksOfSuite(const std::string& suite, const TaskTable& tasks) const;

  /// Whether a run with these properties belongs to the cell (membership is decided here only).
  bool Contains(const RunProperties& run) const;

  /// The pipeline `run --category` applies: each pipeline property must be fixed to one value
  /// (or left open, meaning the default: none / centred / none); otherwise the cell is
  /// report-only and this is kInvalidArgument saying which property is ambiguous.
  Result<Pipeline> RunPipeline() const;

  /// Every task of the table the cell selects, in table order.
  std::vector<const TaskInfo*> Tasks(const TaskTable& tasks) const;
};

/// The most cells one categories file may define (the paper needs 8; a sweep a few hundred).
inline constexpr size_t kMaxCells = 10000;

/// The built-in cells plus any user-defined ones, looked up by id.
class CategorySet {
 public:
  /// The cells C1–C8 shipped in categories/data/categories.json (embedded in the binary); the
  /// task names they list must be in `tasks`.
  static Result<CategorySet> Builtin(const TaskTable& tasks);

  /// Parses a categories JSON document (see docs/categories.md); `origin` names it in errors.
  /// Task names it lists must be in `tasks`.
  static Result<CategorySet> Parse(const std::string& json_text, const std::string& origin,
                                   const TaskTable& tasks);

  /// Reads and parses a user categories file.
  static Result<CategorySet> FromFile(const std::string& path, const TaskTable& tasks);

  /// Adds `other`'s cells; an id defined twice is kInvalidArgument.
  Status Merge(const CategorySet& other);

  /// The cell with this id, or kInvalidArgument with a "did you mean" suggestion.
  Result<const Category*> Find(const std::string& id) const;

  /// All cells in definition order.
  const std::vector<Category>& all() const { return cells_; }

  /// The ids of all cells.
  std::vector<std::string> Ids() const;

  /// The cells a run belongs to (a run may sit in several user-defined cells).
  std::vector<const Category*> CellsOf(const RunProperties& run) const;

 private:
  std::vector<Category> cells_;
};

/// Builtin cells merged with the file, if one is given ("" = builtin only); the file may name
/// the tasks of `tasks` (built-in and registered).
Result<CategorySet> LoadCategories(const std::string& categories_file, const TaskTable& tasks);

}  // namespace eh::categories
