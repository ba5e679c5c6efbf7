// Variants: which runs of one agent are the same method. Two runs of an agent with different
// settings that change behaviour (its agent_config, version, observation mode, render look,
// budget, or where the run came from) are different variants and never share a report row; a
// row is labelled by what sets it apart from the agent's other variants in the report.
#pragma once

#include <map>
#include <set>
#include <string>
#include <vector>

#include "common/status.h"
#include "results_db/records.h"

namespace eh::reports {

/// A variant's settings as dimension → value text: "version", "steps" (the budget in env
/// steps), "source" ("harness" or the import's origin), "render", "observation" ("pixels",
/// "state", "pixels+state") and every key of the run's agent_config under its own name.
using VariantDims = std::map<std::string, std::string>;

/// The dimensions that are not agent_config keys, in the order labels name them.
const std::vector<std::string>& FixedVariantDims();

/// The variant dimensions of `run`, read from its spec and stored settings.
VariantDims DimsOf(const db::RunRecord& run);

/// Every variant of every agent among some runs, with its label, after pooling over the
/// dimensions the user named (`report --group-by`).
class VariantTable {
 public:
  /// The variants of `runs`; `group_by` dimensions are dropped before runs are compared.
  /// Unknown dimension names (neither fixed nor an agent_config key of any run) are
  /// kInvalidArgument with the nearest valid name.
  static Result<VariantTable> Build(const std::vector<const db::RunRecord*>& runs,
                                    const std::vector<std::string>& group_by);

  /// The label of `run`'s variant: the agent's name alone when the report holds one variant of
  /// it, else the name with what differs ("sac [batch_size=128, precision=bf16]", "sac (state)");
  /// imported runs are labelled apart from the harness's, by their source ("drq (imported:
  /// DrQ's CSV)"), with what differs among that source's variants only.
  const std::string& LabelOf(const db::RunRecord& run) const;
  /// The dimensions of the variant `label` names (after pooling).
  const VariantDims& DimsOfLabel(const std::string& label) const;
  /// Whether the user pooled over some dimensions (rows may then hold one seed twice).
  bool pooled() const { return !group_by_.empty(); }
  /// The dimensions pooled over.
  const std::vector<std::string>& group_by() const { return group_by_; }

 private:
  std::vector<std::string> group_by_;
  std::map<int64_t, std::string> label_of_run_;  ///< run id → label
  std::map<std::string, VariantDims> dims_of_label_;
};

}  // namespace eh::reports
