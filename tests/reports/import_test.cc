#include "reports/import.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>

#include "common/csv.h"
#include "suites/builtin_tasks.h"

namespace eh::reports {
namespace {

TEST(Csv, FieldsThatASpreadsheetWouldRunAreText) {
  EXPECT_EQ(CsvField("=HYPERLINK(\"x\")"), "\"'=HYPERLINK(\"\"x\"\")\"");
  EXPECT_EQ(CsvField("+cmd"), "'+cmd");
  EXPECT_EQ(CsvField("@SUM(A1)"), "'@SUM(A1)");
  EXPECT_EQ(CsvField("-x"), "'-x");
  EXPECT_EQ(CsvField("\tx"), "'\tx");
  // Numbers, and text that merely contains the characters, are left alone.
  EXPECT_EQ(CsvField("-1.5"), "-1.5");
  EXPECT_EQ(CsvField("+3e-9"), "+3e-9");
  EXPECT_EQ(CsvField("a=b"), "a=b");
  EXPECT_EQ(CsvField(""), "");
}

TEST(Csv, QuotedFieldsEscapesAndLineNumbers) {
  auto t = ParseCsv("a,b\n# comment\n\n\"x,1\",\"say \"\"hi\"\"\"\r\n3,4\n");
  ASSERT_TRUE(t) << t.error().message;
  EXPECT_EQ(t->header, (std::vector<std::string>{"a", "b"}));
  ASSERT_EQ(t->rows.size(), 2u);
  EXPECT_EQ(t->rows[0][0], "x,1");
  EXPECT_EQ(t->rows[0][1], "say \"hi\"");
  EXPECT_EQ(t->lines[0], 4);
  EXPECT_EQ(t->lines[1], 5);
  EXPECT_FALSE(ParseCsv("a\n\"open\n"));
}

TEST(Import, ParsesCsvRowsWithOptionalColumns) {
  auto rows = ParseImport(
      "agent,task,seed,score,steps,augmentation,family\n"
      "DER,ale/Pong,0,-19.3,100000,none,Baseline-v0\n"
      "DrQ,ale/Pong,0,-16.5,100000,shift+intensity,Baseline-v0\n",
      "auto", "Kaiser et al. 2020", suites::BuiltinTaskTable());
  ASSERT_TRUE(rows) << rows.error().message;
  ASSERT_EQ(rows->size(), 2u);
  EXPECT_EQ((*rows)[0].spec.agent, "DER");
  EXPECT_DOUBLE_EQ((*rows)[0].score, -19.3);
  EXPECT_EQ((*rows)[0].spec.budget_steps, 100000);
  EXPECT_EQ((*rows)[0].spec.source, "import:Kaiser et al. 2020");
  EXPECT_EQ((*rows)[1].spec.augmentation, "shift+intensity");
  EXPECT_EQ((*rows)[1].family, "Baseline-v0");
  EXPECT_EQ((*rows)[0].line, 2);
}

TEST(Import, ParsesJsonRowsAndNamesTheirLines) {
  auto ok = ParseImport(R"([
  {"agent": "CURL", "task": "dmc/cheetah-run", "seed": 1, "score": 580.0},
  {"agent": "CURL", "task": "dmc/cheetah-run", "seed": 2, "score": "600", "distractor": "natural-video"}
])",
                        "auto", "paper", suites::BuiltinTaskTable());
  ASSERT_TRUE(ok) << ok.error().message;
  EXPECT_EQ((*ok)[1].spec.distractor, "natural-video");
  EXPECT_EQ((*ok)[1].line, 3);
  auto bad = ParseImport(R"({"rows": [
  {"agent": "CURL", "task": "dmc/cheetah-run", "seed": 1, "score": 580.0},
  {"agent": "CURL", "task": "dmc/cheetah-rn", "seed": 2, "score": 1}
]})",
                         "json", "paper", suites::BuiltinTaskTable());
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("line 3: unknown task 'dmc/cheetah-rn' (did you mean "
                                     "'dmc/cheetah-run'?)"),
            std::string::npos)
      << bad.error().message;
}

TEST(Import, EveryBadRowIsReportedWithItsLine) {
  auto r = ParseImport(
      "agent,task,seed,score\n"
      "DER,ale/Pong,0,1.5\n"
      "DER,ale/Pongg,1,2\n"   // unknown task
      "DER,ale/Pong,2,abc\n"  // non-numeric score
      "DER,ale/Pong,0,3\n"    // duplicate of line 2
      "DER,ale/Pong,x,3\n",   // bad seed
      "csv", "t", suites::BuiltinTaskTable());
  ASSERT_FALSE(r);
  const auto& m = r.error().message;
  EXPECT_NE(m.find("4 bad row(s); nothing was imported"), std::string::npos) << m;
  EXPECT_NE(m.find("line 3: unknown task 'ale/Pongg' (did you mean 'ale/Pong'?)"),
            std::string::npos)
      << m;
  EXPECT_NE(m.find("line 4: score 'abc' is not a finite number"), std::string::npos) << m;
  EXPECT_NE(m.find("line 5: duplicate of line 2"), std::string::npos) << m;
  EXPECT_NE(m.find("line 6: seed 'x' is not an integer"), std::string::npos) << m;
  auto header = ParseImport("agent,task,seed,scor\nDER,ale/Pong,0,1\n", "csv", "t",
                            suites::BuiltinTaskTable());
  ASSERT_FALSE(header);
  EXPECT_NE(header.error().message.find("did you mean 'score'"), std::string::npos);
}

TEST(Import, BytesThatAreNotUtf8AreRefusedWithTheirPlace) {
  // The input libFuzzer found: a Latin-1 0xE4 in an agent name used to reach the JSON settings
  // and throw there. Now the file is refused, pointing at the byte; valid UTF-8 is kept as is.
  auto bad = ParseImport("agent,task,seed,score\nd\xe4r,ale/Pong,0,-19.5\n", "csv", "paper",
                         suites::BuiltinTaskTable());
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(bad.error().message.find("line 2, column 2 (byte 23): not UTF-8"), std::string::npos)
      << bad.error().message;
  EXPECT_FALSE(ParseImport("agent,task,seed,score\nder,ale/Pong,0,1\n", "csv", "p\xff",
                           suites::BuiltinTaskTable()));
  auto good = ParseImport("agent,task,seed,score\nd\xc3\xa4r,ale/Pong,0,-19.5\n", "csv", "paper",
                          suites::BuiltinTaskTable());
  ASSERT_TRUE(good) << good.error().message;
  EXPECT_EQ((*good)[0].spec.agent, "d\xc3\xa4r");
}

TEST(Import, HostileNamesAndScoresAreRefusedWithTheirLine) {
  const std::string text =
      std::string("agent,task,seed,score,family\n") + "random,ale/Pong,0,1,\n" +
      std::string("random\0,ale/Pong,1,1,\n", 22) +                         // a second "random"
      "\x1b]0;owned\x07,ale/Pong,2,1,\n" +                                  // a window title
      "DER,ale/Pong,3,1.7e308,\n" +                                         // overflows the stats
      "DER,ale/Pong,4,1,a" + std::string{'\xe2', '\x80', '\xae'} + "b\n" +  // a bidi override
      "SAC+AE,ale/Pong,5,-21,State metric\n";                               // a published name
  auto r = ParseImport(text, "csv", "t", suites::BuiltinTaskTable());
  ASSERT_FALSE(r);
  const auto& m = r.error().message;
  EXPECT_NE(m.find("4 bad row(s)"), std::string::npos) << m;
  EXPECT_NE(m.find("line 3: agent 'random\\x00' is not valid"), std::string::npos) << m;
  EXPECT_NE(m.find("line 4: agent '\\x1b]0;owned\\x07' is not valid"), std::string::npos) << m;
  EXPECT_NE(m.find("line 5: score '1.7e308' is outside"), std::string::npos) << m;
  EXPECT_NE(m.find("line 6: family 'a\\u202eb' is not valid"), std::string::npos) << m;
  EXPECT_EQ(m.find('\x1b'), std::string::npos);  // the message is safe to print
  EXPECT_FALSE(ParseImport("agent,task,seed,score\nDER,ale/Pong,0,1\n", "csv", "src\n",
                           suites::BuiltinTaskTable()));
  auto deep = ParseImport("[" + std::string(100000, '[') + std::string(100001, ']'), "json", "t",
                          suites::BuiltinTaskTable());
  ASSERT_FALSE(deep);
  EXPECT_NE(deep.error().message.find("nested more than 64"), std::string::npos);
}

TEST(Import, NothingIsHalfImported) {
  auto db = db::Database::Open(":memory:");
  ASSERT_TRUE(db);
  char path[] = "/tmp/eh_import_test_XXXXXX";
  const int fd = mkstemp(path);
  ASSERT_GE(fd, 0);
  close(fd);
  std::ofstream(path) << "agent,task,seed,score\nDER,ale/Pong,0,1\nDER,ale/Pong,1,nan\n";
  EXPECT_FALSE(ImportFile(*db, path, "t", "auto", suites::BuiltinTaskTable()));
  EXPECT_TRUE(db->ListRuns()->empty());
  std::ofstream(path) << "agent,task,seed,score\nDER,ale/Pong,0,1\nDER,ale/Pong,1,2\n";
  auto ok = ImportFile(*db, path, "t", "auto", suites::BuiltinTaskTable());
  ASSERT_TRUE(ok) << ok.error().message;
  EXPECT_EQ(ok->rows, 2);
  EXPECT_EQ(ok->format, "csv");
  EXPECT_EQ(db->ListRuns()->size(), 2u);
  auto again = ImportFile(*db, path, "t", "auto",
                          suites::BuiltinTaskTable());  // same source, same rows: already stored
  ASSERT_FALSE(again);
  EXPECT_NE(again.error().message.find("already stored"), std::string::npos);
  EXPECT_EQ(db->ListRuns()->size(), 2u);
  std::remove(path);
}

TEST(Import, LearningCurvesAreSeveralRowsOfOneRun) {
  // DrQ's published CSV, mapped: one row per (seed, env step); a run per seed.
  const std::string csv =
      "agent,task,seed,step,score,augmentation\n"
      "drq,dmc/cartpole-swingup,1,32000,300,shift\n"
      "drq,dmc/cartpole-swingup,1,0,15,shift\n"
      "drq,dmc/cartpole-swingup,1,16000,180,shift\n"
      "drq,dmc/cartpole-swingup,2,16000,120,shift\n";
  auto runs = ParseImport(csv, "csv", "drq-paper", suites::BuiltinTaskTable());
  ASSERT_TRUE(runs) << runs.error().message;
  ASSERT_EQ(runs->size(), 2u);
  const auto& one = (*runs)[0];
  EXPECT_EQ(one.spec.seed, 1);
  EXPECT_EQ(one.curve,
            (std::vector<std::pair<int64_t, double>>{{0, 15}, {16000, 180}, {32000, 300}}));
  EXPECT_EQ(one.score, 300);                // the last point is the run's score
  EXPECT_EQ(one.spec.budget_steps, 32000);  // the budget is the last step
  EXPECT_EQ(one.spec.eval_every, 16000);    // every point keyed by its own step
  EXPECT_NE(one.spec.config_json.find("\"steps\":32000"), std::string::npos);

  // Stored: one evaluation per point, so the report's curves read them as a harness run's.
  auto db = db::Database::Open(":memory:");
  ASSERT_TRUE(db);
  ASSERT_TRUE(db->ImportRuns({0, "drq-paper", "drq.csv", "csv", 4, 0.0}, *runs));
  const auto stored = db->ListRuns();
  ASSERT_EQ(stored->size(), 2u);
  const auto eps = db->Episodes((*stored)[0].id);
  ASSERT_TRUE(eps);
  ASSERT_EQ(eps->size(), 3u);
  EXPECT_EQ((*eps)[1].eval_step, 16000);
  EXPECT_EQ((*eps)[1].episode_return, 180);

  // A repeated step, and a run mixing curve rows with a final-score row, are refused.
  auto dup = ParseImport(
      "agent,task,seed,step,score\ndrq,dmc/cartpole-swingup,1,0,1\ndrq,dmc/"
      "cartpole-swingup,1,0,2\n",
      "csv", "x", suites::BuiltinTaskTable());
  ASSERT_FALSE(dup);
  EXPECT_NE(dup.error().message.find("duplicate of line 2"), std::string::npos)
      << dup.error().message;
  auto mixed = ParseImport(
      "agent,task,seed,step,score\ndrq,dmc/cartpole-swingup,1,0,1\ndrq,dmc/cartpole-swingup,1,,2\n",
      "csv", "x", suites::BuiltinTaskTable());
  ASSERT_FALSE(mixed);
  EXPECT_NE(mixed.error().message.find("all have a step"), std::string::npos)
      << mixed.error().message;
  auto negative = ParseImport("agent,task,seed,step,score\ndrq,dmc/cartpole-swingup,1,-5,1\n",
                              "csv", "x", suites::BuiltinTaskTable());
  ASSERT_FALSE(negative);
  EXPECT_NE(negative.error().message.find("step '-5'"), std::string::npos);
}

TEST(Import, NormalisationOverrides) {
  char path[] = "/tmp/eh_norm_test_XXXXXX";
  const int fd = mkstemp(path);
  ASSERT_GE(fd, 0);
  close(fd);
  std::ofstream(path) << "task,random,reference,source\ndmc/cheetah-run,0,800,my ceiling\n";
  auto o = LoadNormalisationOverrides(path, suites::BuiltinTaskTable());
  ASSERT_TRUE(o) << o.error().message;
  EXPECT_DOUBLE_EQ(o->at("dmc/cheetah-run").Apply(400), 0.5);
  EXPECT_EQ(o->at("dmc/cheetah-run").source, "my ceiling");
  std::ofstream(path) << "task,random,reference\ndmc/cheetah-rn,0,800\ndmc/cheetah-run,5,5\n";
  auto bad = LoadNormalisationOverrides(path, suites::BuiltinTaskTable());
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("line 2"), std::string::npos);
  EXPECT_NE(bad.error().message.find("line 3: reference equals random"), std::string::npos)
      << bad.error().message;
  std::remove(path);
}

TEST(Import, RegisteredTasksAreImportableAndOverridable) {
  categories::TaskInfo mine;
  mine.name = "ext/my-game";
  mine.suite = "ext";
  mine.action_type = categories::ActionType::kDiscrete;
  mine.normalisation = {0.0, 10.0, "registration"};
  mine.registered = true;
  auto table = suites::BuiltinTaskTable().WithRegistered({mine});
  ASSERT_TRUE(table) << table.error().message;
  const std::string csv = "agent,task,seed,score\nDER,ext/my-game,0,4.5\n";
  // The built-in table does not know the task; the table with the registration does.
  EXPECT_FALSE(ParseImport(csv, "csv", "t", suites::BuiltinTaskTable()));
  auto rows = ParseImport(csv, "csv", "t", *table);
  ASSERT_TRUE(rows) << rows.error().message;
  ASSERT_EQ(rows->size(), 1u);
  EXPECT_EQ((*rows)[0].spec.task, "ext/my-game");

  char path[] = "/tmp/eh_norm_reg_XXXXXX";
  const int fd = mkstemp(path);
  ASSERT_GE(fd, 0);
  close(fd);
  std::ofstream(path) << "task,random,reference\next/my-game,1,21\n";
  EXPECT_FALSE(LoadNormalisationOverrides(path, suites::BuiltinTaskTable()));
  auto o = LoadNormalisationOverrides(path, *table);
  ASSERT_TRUE(o) << o.error().message;
  EXPECT_DOUBLE_EQ(o->at("ext/my-game").Apply(11), 0.5);
  std::remove(path);
}

}  // namespace
}  // namespace eh::reports
