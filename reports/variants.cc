#include "reports/variants.h"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "common/names.h"

namespace eh::reports {
namespace {

// A JSON value as a label shows it: strings bare, numbers and the rest as JSON.
std::string ValueText(const nlohmann::json& v) {
  return v.is_string() ? v.get<std::string>() : v.dump();
}

// Agent_config keys first in name order would bury the version and the budget: labels name the
// fixed dimensions first, in FixedVariantDims' order, then the config keys alphabetically.
std::vector<std::string> LabelOrder(const std::set<std::string>& keys) {
  std::vector<std::string> out;
  for (const auto& k : FixedVariantDims()) {
    if (keys.count(k)) out.push_back(k);
  }
  for (const auto& k : keys) {
    if (std::find(out.begin(), out.end(), k) == out.end()) out.push_back(k);
  }
  return out;
}

// `agent` with the parts of `dims` named in `shown`; `explicit_pixels` spells out
// observation=pixels (only needed to tell apart variants that differ in nothing else).
std::string Label(const std::string& agent, const VariantDims& dims,
                  const std::vector<std::string>& shown, bool explicit_pixels) {
  std::string suffix;
  std::vector<std::string> parts;
  for (const auto& k : shown) {
    const auto it = dims.find(k);
    if (it == dims.end()) continue;
    if (k == "observation" && !explicit_pixels) {
      if (it->second != "pixels") suffix = fmt::format(" ({})", it->second);
      continue;
    }
    parts.push_back(fmt::format("{}={}", k, it->second));
  }
  std::string label = agent + suffix;
  if (!parts.empty()) label += fmt::format(" [{}]", fmt::join(parts, ", "));
  return label;
}

// The labels of one group of an agent's variants under `name`: the bare name for a lone one,
// else the name with the dimensions whose value or absence differs in the group.
std::map<VariantDims, std::string> LabelsOf(const std::string& name,
                                            const std::set<VariantDims>& group) {
  std::map<VariantDims, std::string> out;
  if (group.size() == 1) {
    out[*group.begin()] = name;
    return out;
  }
  std::set<std::string> keys, differing;
  for (const auto& v : group) {
    for (const auto& [k, x] : v) keys.insert(k);
  }
  for (const auto& k : keys) {
    std::set<std::string> values;
    for (const auto& v : group) {
      const auto it = v.find(k);
      values.insert(it == v.end() ? std::string(1, '\0') : it->second);  // absent: no value text
    }
    if (values.size() > 1) differing.insert(k);
  }
  const auto shown = LabelOrder(differing);
  std::set<std::string> labels;
  bool clash = false;
  for (const auto& v : group) clash = clash || !labels.insert(Label(name, v, shown, false)).second;
  for (const auto& v : group) out[v] = Label(name, v, shown, clash);
  return out;
}

}  // namespace

const std::vector<std::string>& FixedVariantDims() {
  static const std::vector<std::string> kDims = {"version", "steps", "source", "render",
                                                 "observation"};
  return kDims;
}

VariantDims DimsOf(const db::RunRecord& run) {
  VariantDims d;
  if (!run.spec.agent_version.empty()) d["version"] = run.spec.agent_version;
  d["steps"] = std::to_string(run.spec.budget_steps);
  d["source"] = db::ImportOrigin(run.spec).value_or(run.spec.source);
  const auto j = nlohmann::json::parse(run.spec.config_json, nullptr, /*allow_exceptions=*/false);
  if (!j.is_object()) return d;
  if (auto r = j.find("render"); r != j.end() && r->is_string())
    d["render"] = r->get<std::string>();
  if (auto o = j.find("observation"); o != j.end() && o->is_object()) {
    const bool pixels = o->value("pixels", false), state = o->value("state", false);
    d["observation"] = pixels && state ? "pixels+state" : state ? "state" : "pixels";
  }
  if (auto c = j.find("agent_config"); c != j.end() && c->is_object()) {
    for (const auto& [k, v] : c->items()) {
      // A config key named like a fixed dimension cannot shadow it.
      if (std::find(FixedVariantDims().begin(), FixedVariantDims().end(), k) ==
          FixedVariantDims().end()) {
        d[k] = ValueText(v);
      }
    }
  }
  return d;
}

Result<VariantTable> VariantTable::Build(const std::vector<const db::RunRecord*>& runs,
                                         const std::vector<std::string>& group_by) {
  std::set<std::string> known(FixedVariantDims().begin(), FixedVariantDims().end());
  std::map<int64_t, VariantDims> dims_of_run;
  for (const auto* run : runs) {
    auto d = DimsOf(*run);
    for (const auto& [k, v] : d) known.insert(k);
    dims_of_run[run->id] = std::move(d);
  }
  for (const auto& g : group_by) {
    if (!known.count(g)) {
      return Fail(ErrorCode::kInvalidArgument,
                  UnknownNameMessage("variant dimension", g,
                                     std::vector<std::string>(known.begin(), known.end())));
    }
  }
  VariantTable t;
  t.group_by_ = group_by;
  // Each agent's distinct variants, after pooling.
  std::map<std::string, std::set<VariantDims>> variants;
  for (const auto* run : runs) {
    auto& d = dims_of_run[run->id];
    for (const auto& g : group_by) d.erase(g);
    variants[run->spec.agent].insert(d);
  }
  std::map<std::string, std::map<VariantDims, std::string>> label_of;
  for (const auto& [agent, set] : variants) {
    // Harness runs and imported ones are labelled apart: an import's version ("imported"), its
    // missing render and observation blocks are how it was stored, not what differs between
    // methods, so imported rows say where they come from and harness rows never mention it.
    // Within one source group the source is the same, so it never shows as a difference.
    std::map<std::string, std::set<VariantDims>> by_source;
    for (const auto& v : set) {
      const auto src = v.find("source");
      by_source[src == v.end() || src->second == "harness" ? "" : src->second].insert(v);
    }
    for (const auto& [source, group] : by_source) {
      // One source alone (the usual published table) keeps the bare name.
      const std::string name =
          source.empty() || by_source.size() == 1 ? agent : agent + " (imported: " + source + ")";
      for (const auto& [v, label] : LabelsOf(name, group)) {
        label_of[agent][v] = label;
      }
    }
  }
  for (const auto* run : runs) {
    const auto& d = dims_of_run[run->id];
    const std::string& label = label_of[run->spec.agent][d];
    t.label_of_run_[run->id] = label;
    t.dims_of_label_[label] = d;
  }
  return t;
}

const std::string& VariantTable::LabelOf(const db::RunRecord& run) const {
  return label_of_run_.at(run.id);
}

const VariantDims& VariantTable::DimsOfLabel(const std::string& label) const {
  return dims_of_label_.at(label);
}

}  // namespace eh::reports
