#include "reports/import.h"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <optional>
#include <sstream>

#include "categories/tasks.h"
#include "common/json_depth.h"
#include "common/names.h"
#include "common/utf8.h"

namespace eh::reports {
namespace {

constexpr size_t kMaxListedErrors = 50;

// The largest |score| an import takes: far beyond any return a task gives, and far enough below
// the double range that means, intervals and normalisations cannot overflow.
constexpr double kMaxImportedScore = 1e9;

Result<std::string> ReadFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return Fail(ErrorCode::kNotFound, "cannot read '" + path + "'");
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::string Trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

bool ParseDouble(const std::string& text, double* out) {
  const std::string s = Trim(text);
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  if (errno != 0 || end != s.c_str() + s.size() || !std::isfinite(v)) return false;
  *out = v;
  return true;
}

bool ParseInt(const std::string& text, int64_t* out) {
  const std::string s = Trim(text);
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (errno != 0 || end != s.c_str() + s.size()) return false;
  *out = v;
  return true;
}

// One row as text fields, whatever the file format.
struct RawRow {
  int64_t line = 0;
  std::map<std::string, std::string> fields;  ///< present fields only
  std::vector<std::string> errors;            ///< format-level problems (e.g. non-string JSON)
};

const std::vector<std::string> kColumns = {"agent",    "task",  "seed",         "score",
                                           "steps",    "step",  "augmentation", "distractor",
                                           "centring", "family"};

// 1-based line on which each top-level array element starts, so JSON errors can name lines.
std::vector<int64_t> JsonElementLines(const std::string& text) {
  std::vector<int64_t> lines;
  int64_t line = 1;
  int depth = 0;
  bool in_string = false, escaped = false;
  // An array at the top (depth 1 elements) or {"rows": [...]} (depth 2 elements).
  const auto first = text.find_first_not_of(" \t\r\n");
  const int element_depth = first != std::string::npos && text[first] == '{' ? 2 : 1;
  for (char c : text) {
    if (c == '\n') ++line;
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (depth == element_depth && c == '{') lines.push_back(line);
      ++depth;
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return lines;
}

Result<std::vector<RawRow>> RowsFromCsv(const std::string& text) {
  auto table = ParseCsv(text);
  EH_TRY(table);
  std::vector<std::string> unknown;
  for (const auto& h : table->header) {
    if (std::find(kColumns.begin(), kColumns.end(), h) == kColumns.end()) {
      unknown.push_back(UnknownNameMessage("column", h, kColumns));
    }
  }
  for (const char* need : {"agent", "task", "seed", "score"}) {
    if (std::find(table->header.begin(), table->header.end(), need) == table->header.end()) {
      unknown.push_back(fmt::format("missing required column '{}'", need));
    }
  }
  if (!unknown.empty()) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("line 1 (header): {}", fmt::join(unknown, "; ")));
  }
  std::vector<RawRow> rows;
  for (size_t i = 0; i < table->rows.size(); ++i) {
    RawRow r;
    r.line = table->lines[i];
    const auto& cells = table->rows[i];
    if (cells.size() != table->header.size()) {
      r.errors.push_back(
          fmt::format("{} fields where the header has {}", cells.size(), table->header.size()));
    }
    for (size_t c = 0; c < std::min(cells.size(), table->header.size()); ++c) {
      if (!Trim(cells[c]).empty()) r.fields[table->header[c]] = Trim(cells[c]);
    }
    rows.push_back(std::move(r));
  }
  return rows;
}

Result<std::vector<RawRow>> RowsFromJson(const std::string& text) {
  if (auto deep = JsonTooDeepAt(text)) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("{}: nested more than {} levels deep (rows are flat objects)",
                            DescribeOffset(text, *deep), kMaxJsonDepth));
  }
  auto parsed = ParseJsonText(text);
  if (!parsed) {
    return Fail(ErrorCode::kInvalidArgument,
                parsed.error().message + " (expected an array of row objects)");
  }
  auto doc = std::move(*parsed);
  if (doc.is_object() && doc.contains("rows")) doc = doc["rows"];
  if (!doc.is_array()) {
    return Fail(ErrorCode::kInvalidArgument,
                "expected a JSON array of row objects (or {\"rows\": [...]})");
  }
  const auto lines = JsonElementLines(text);
  std::vector<RawRow> rows;
  for (size_t i = 0; i < doc.size(); ++i) {
    RawRow r;
    r.line = i < lines.size() ? lines[i] : static_cast<int64_t>(i + 1);
    const auto& o = doc[i];
    if (!o.is_object()) {
      r.errors.push_back("row is not an object");
      rows.push_back(std::move(r));
      continue;
    }
    for (const auto& [key, value] : o.items()) {
      if (std::find(kColumns.begin(), kColumns.end(), key) == kColumns.end()) {
        r.errors.push_back(UnknownNameMessage("field", key, kColumns));
      } else if (value.is_string()) {
        r.fields[key] = value.get<std::string>();
      } else if (value.is_number_integer()) {
        r.fields[key] = std::to_string(value.get<int64_t>());
      } else if (value.is_number()) {
        r.fields[key] = fmt::format("{:.17g}", value.get<double>());
      } else if (!value.is_null()) {
        r.errors.push_back(fmt::format("field '{}' must be a string or number", key));
      }
    }
    rows.push_back(std::move(r));
  }
  return rows;
}

// A learning curve's run once all its rows are in: points in step order, its score the last
// point's, its budget the last step unless `steps` gave one, and evaluations every gcd of the
// steps, so the report keys each point by its own step.
void FinishCurve(db::ImportedRun* run) {
  if (run->curve.empty()) return;
  auto& c = run->curve;
  std::sort(c.begin(), c.end());
  run->score = c.back().second;
  if (run->spec.budget_steps == 0) {
    run->spec.budget_steps = c.back().first;
    auto j = nlohmann::json::parse(run->spec.config_json);
    j["steps"] = run->spec.budget_steps;
    run->spec.config_json = j.dump();
  }
  int64_t every = 0;
  for (const auto& [step, score] : c) every = std::gcd(every, step);
  run->spec.eval_every = every > 0 ? every : run->spec.budget_steps;
}

// The document's format: `format`, or with "auto" "json" when its first non-blank character
// opens an array or object and "csv" otherwise; an unknown name is an error.
Result<std::string> ResolveFormat(const std::string& text, const std::string& format) {
  std::string fmt_name = format;
  if (fmt_name == "auto") {
    const auto first = text.find_first_not_of(" \t\r\n");
    fmt_name =
        first != std::string::npos && (text[first] == '[' || text[first] == '{') ? "json" : "csv";
  }
  if (fmt_name != "csv" && fmt_name != "json") {
    return Fail(ErrorCode::kInvalidArgument,
                UnknownNameMessage("import format", fmt_name, {"csv", "json", "auto"}));
  }
  return fmt_name;
}

// Checks the source's name and the document's bytes before any row is read.
Status CheckSourceAndText(const std::string& text, const std::string& source) {
  if (Trim(source).empty()) {
    return Fail(ErrorCode::kInvalidArgument, "the import source must not be empty");
  }
  // Names and sources are stored as text and written into JSON settings: refuse bytes that are
  // not UTF-8 up front, pointing at the first one, rather than storing text nothing can print.
  if (auto bad = FirstInvalidUtf8(text)) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("{}: not UTF-8 (save the file as UTF-8)", DescribeOffset(text, *bad)));
  }
  EH_TRY(CheckName("import source", source, NameKind::kText));
  return {};
}

// The row's field `name`, or "" when the row does not have it.
std::string Field(const RawRow& r, const char* name) {
  auto it = r.fields.find(name);
  return it == r.fields.end() ? std::string() : it->second;
}

// The row's pipeline (augmentation, distractor, centring) into `spec` where given, each bad
// value's message into `bad`.
void ParsePipeline(const RawRow& r, db::RunSpec* spec, std::vector<std::string>* bad) {
  if (!Field(r, "augmentation").empty()) {
    if (auto a = categories::ParseAugmentation(Field(r, "augmentation")); !a) {
      bad->push_back(a.error().message);
    } else {
      spec->augmentation = categories::ToString(*a);
    }
  }
  if (!Field(r, "distractor").empty()) {
    if (auto d = categories::ParseDistractor(Field(r, "distractor")); !d) {
      bad->push_back(d.error().message);
    } else {
      spec->distractor = categories::ToString(*d);
    }
  }
  if (!Field(r, "centring").empty()) {
    if (auto c = categories::ParseCentring(Field(r, "centring")); !c) {
      bad->push_back(c.error().message);
    } else {
      spec->centring = categories::ToString(*c);
    }
  }
}

// The run a row describes, each problem with its fields into `bad` (in column order);
// `*step` gets a learning-curve row's evaluation step (-1: a final score).
db::ImportedRun RunOfRow(const RawRow& r, const categories::TaskTable& tasks, int64_t* step,
                         std::vector<std::string>* bad) {
  auto field = [&](const char* name) { return Field(r, name); };
  db::ImportedRun run;
  run.line = r.line;
  run.spec.agent = field("agent");
  // Published names carry '+', '*' and spaces ("SAC+AE", "SPR**"): a label, not an
  // identifier, but never a control character (a NUL would show as a second "random").
  if (run.spec.agent.empty()) {
    bad->push_back("missing agent");
  } else if (auto named = CheckName("agent", run.spec.agent, NameKind::kLabel); !named) {
    bad->push_back(named.error().message);
  }
  run.spec.task = field("task");
  if (run.spec.task.empty()) {
    bad->push_back("missing task");
  } else if (auto t = tasks.Find(run.spec.task); !t) {
    bad->push_back(t.error().message);
  }
  if (!ParseInt(field("seed"), &run.spec.seed)) {
    bad->push_back(fmt::format("seed '{}' is not an integer", field("seed")));
  }
  if (!ParseDouble(field("score"), &run.score)) {
    bad->push_back(fmt::format("score '{}' is not a finite number", field("score")));
  } else if (std::fabs(run.score) > kMaxImportedScore) {
    // Far beyond any return a task gives; the statistics of such a value overflow.
    bad->push_back(fmt::format("score '{}' is outside ±{:g}", field("score"), kMaxImportedScore));
  }
  if (!field("steps").empty() &&
      (!ParseInt(field("steps"), &run.spec.budget_steps) || run.spec.budget_steps < 0)) {
    bad->push_back(fmt::format("steps '{}' is not a non-negative integer", field("steps")));
  }
  *step = -1;
  if (!field("step").empty() && (!ParseInt(field("step"), step) || *step < 0)) {
    bad->push_back(fmt::format("step '{}' is not a non-negative integer", field("step")));
  }
  ParsePipeline(r, &run.spec, bad);
  run.family = field("family");
  if (!run.family.empty()) {
    if (auto named = CheckName("family", run.family, NameKind::kLabel); !named) {
      bad->push_back(named.error().message);
    }
  }
  return run;
}

// The rows imported so far, by natural key: where each key was first seen, and which run
// collects a learning curve's rows.
struct ImportIndex {
  std::map<std::string, int64_t> seen;  ///< natural key (with a curve row's step) -> first line
  /// natural key -> index in `out` of the run whose curve rows it collects; nullopt for a run
  /// imported as one final score.
  std::map<std::string, std::optional<size_t>> curve_of;
};

// Gives a valid row's run its settings and keys it: a duplicate, or a run whose rows mix curve
// points with a final score, goes into `bad`; true when the row is one more point of a curve
// already in `out`, where it is added.
bool KeyRow(db::ImportedRun* run, int64_t step, int64_t line, const std::string& source,
            ImportIndex* index, std::vector<db::ImportedRun>* out, std::vector<std::string>* bad) {
  const nlohmann::json settings = {{"agent", run->spec.agent},
                                   {"task", run->spec.task},
                                   {"distractor", run->spec.distractor},
                                   {"centring", run->spec.centring},
                                   {"augmentation", run->spec.augmentation},
                                   {"steps", run->spec.budget_steps},
                                   {"imported_from", source}};
  run->spec.config_json = settings.dump();
  const std::string key = run->spec.config_json + "#" + std::to_string(run->spec.seed);
  // A learning curve is several rows of one run, told apart by their step.
  const std::string row_key = step < 0 ? key : key + "@" + std::to_string(step);
  if (auto [it, fresh] = index->seen.emplace(row_key, line); !fresh) {
    bad->push_back(fmt::format("duplicate of line {} (same agent, task, seed, pipeline, steps{})",
                               it->second, step < 0 ? "" : ", step"));
  }
  const auto earlier = index->curve_of.find(key);
  if (earlier != index->curve_of.end() && (step >= 0) != earlier->second.has_value()) {
    bad->push_back("a run's rows either all have a step (a learning curve) or none has");
  }
  if (bad->empty() && step >= 0) {
    if (earlier != index->curve_of.end()) {
      (*out)[*earlier->second].curve.push_back({step, run->score});
      return true;
    }
    index->curve_of[key] = out->size();
    run->curve.push_back({step, run->score});
  } else if (bad->empty()) {
    index->curve_of[key] = std::nullopt;
  }
  return false;
}

// The error of an import with bad rows: how many, and the first kMaxListedErrors of them.
std::string BadRowsMessage(const std::vector<std::string>& errors) {
  std::string msg = fmt::format("{} bad row(s); nothing was imported:", errors.size());
  for (size_t i = 0; i < std::min(errors.size(), kMaxListedErrors); ++i) msg += "\n  " + errors[i];
  if (errors.size() > kMaxListedErrors) {
    msg += fmt::format("\n  ... and {} more", errors.size() - kMaxListedErrors);
  }
  return msg;
}

}  // namespace

const std::vector<std::string>& ImportColumns() { return kColumns; }

Result<CsvTable> ParseCsv(const std::string& text) {
  CsvTable out;
  std::vector<std::string> row;
  std::string field;
  bool in_quotes = false, row_has_content = false;
  int64_t line = 1, row_line = 1;
  auto end_row = [&]() {
    row.push_back(field);
    field.clear();
    const bool blank = row.size() == 1 && Trim(row[0]).empty();
    const bool comment = !row.empty() && !row[0].empty() && Trim(row[0]).rfind('#', 0) == 0;
    if (!blank && !comment) {
      if (out.header.empty()) {
        for (auto& h : row) out.header.push_back(Trim(h));
      } else {
        out.rows.push_back(row);
        out.lines.push_back(row_line);
      }
    }
    row.clear();
    row_has_content = false;
  };
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (!row_has_content) row_line = line;
    if (in_quotes) {
      if (c == '"' && i + 1 < text.size() && text[i + 1] == '"') {
        field += '"';
        ++i;
      } else if (c == '"') {
        in_quotes = false;
      } else {
        if (c == '\n') ++line;
        field += c;
      }
      continue;
    }
    if (c == '"') {
      in_quotes = true;
      row_has_content = true;
    } else if (c == ',') {
      row.push_back(field);
      field.clear();
      row_has_content = true;
    } else if (c == '\n') {
      end_row();
      ++line;
    } else if (c != '\r') {
      field += c;
      row_has_content = true;
    }
  }
  if (in_quotes) {
    return Fail(ErrorCode::kInvalidArgument,
                fmt::format("line {}: unterminated quoted field", row_line));
  }
  if (row_has_content || !field.empty()) end_row();
  if (out.header.empty()) return Fail(ErrorCode::kInvalidArgument, "empty CSV: no header line");
  return out;
}

Result<std::vector<db::ImportedRun>> ParseImport(const std::string& text, const std::string& format,
                                                 const std::string& source,
                                                 const categories::TaskTable& tasks) {
  auto fmt_name = ResolveFormat(text, format);
  EH_TRY(fmt_name);
  EH_TRY(CheckSourceAndText(text, source));
  auto raw = *fmt_name == "csv" ? RowsFromCsv(text) : RowsFromJson(text);
  EH_TRY(raw);

  std::vector<std::string> errors;
  std::vector<db::ImportedRun> out;
  ImportIndex index;
  for (auto& r : *raw) {
    std::vector<std::string> bad = r.errors;
    int64_t step = -1;  // a learning-curve row's evaluation step; -1: a final score
    db::ImportedRun run = RunOfRow(r, tasks, &step, &bad);
    if (bad.empty() && KeyRow(&run, step, r.line, source, &index, &out, &bad)) continue;
    if (!bad.empty()) {
      errors.push_back(fmt::format("line {}: {}", r.line, fmt::join(bad, "; ")));
      continue;
    }
    run.spec.agent_version = "imported";
    run.spec.source = db::ImportedSource(source);
    run.spec.eval_every = run.spec.budget_steps;  // FinishCurve sets a curve's
    run.spec.eval_episodes = 1;
    out.push_back(std::move(run));
  }
  for (auto& run : out) FinishCurve(&run);
  if (!errors.empty()) return Fail(ErrorCode::kInvalidArgument, BadRowsMessage(errors));
  if (out.empty()) return Fail(ErrorCode::kInvalidArgument, "no rows to import");
  return out;
}

Result<ImportSummary> ImportFile(db::Database& db, const std::string& path,
                                 const std::string& source, const std::string& format,
                                 const categories::TaskTable& tasks) {
  auto text = ReadFile(path);
  EH_TRY(text);
  auto runs = ParseImport(*text, format, source, tasks);
  if (!runs) return tl::unexpected(WithContext(runs.error(), path));
  ImportSummary s;
  for (const auto& r : *runs) s.rows += std::max<int64_t>(1, static_cast<int64_t>(r.curve.size()));
  const auto first = text->find_first_not_of(" \t\r\n");
  s.format = format != "auto" ? format
             : first != std::string::npos && ((*text)[first] == '[' || (*text)[first] == '{')
                 ? "json"
                 : "csv";
  auto id = db.ImportRuns({0, source, path, s.format, s.rows, 0.0}, *runs);
  if (!id) return tl::unexpected(WithContext(id.error(), path));
  s.import_id = *id;
  return s;
}

Result<NormalisationOverrides> LoadNormalisationOverrides(const std::string& path,
                                                          const categories::TaskTable& tasks) {
  auto text = ReadFile(path);
  EH_TRY(text);
  auto table = ParseCsv(*text);
  if (!table) return tl::unexpected(WithContext(table.error(), path));
  auto col = [&](const std::string& name) -> int {
    for (size_t i = 0; i < table->header.size(); ++i) {
      if (table->header[i] == name) return static_cast<int>(i);
    }
    return -1;
  };
  const int task = col("task"), random = col("random"), reference = col("reference"),
            src = col("source");
  if (task < 0 || random < 0 || reference < 0) {
    return Fail(ErrorCode::kInvalidArgument,
                path + ": line 1: the header must have task, random, reference (and source)");
  }
  NormalisationOverrides out;
  std::vector<std::string> errors;
  for (size_t i = 0; i < table->rows.size(); ++i) {
    const auto& r = table->rows[i];
    auto cell = [&](int c) {
      return c >= 0 && static_cast<size_t>(c) < r.size() ? Trim(r[static_cast<size_t>(c)]) : "";
    };
    categories::Normalisation n;
    std::vector<std::string> bad;
    const std::string name = cell(task);
    if (auto t = tasks.Find(name); !t) bad.push_back(t.error().message);
    if (!ParseDouble(cell(random), &n.random)) bad.push_back("random is not a number");
    if (!ParseDouble(cell(reference), &n.reference)) bad.push_back("reference is not a number");
    if (bad.empty() && n.reference == n.random) bad.push_back("reference equals random");
    n.source = src >= 0 && !cell(src).empty() ? cell(src) : "override file " + path;
    if (bad.empty() && !out.emplace(name, n).second) bad.push_back("task listed twice");
    if (!bad.empty()) {
      errors.push_back(fmt::format("line {}: {}", table->lines[i], fmt::join(bad, "; ")));
    }
  }
  if (!errors.empty()) {
    return Fail(ErrorCode::kInvalidArgument,
                path + ":\n  " + fmt::format("{}", fmt::join(errors, "\n  ")));
  }
  return out;
}

}  // namespace eh::reports
