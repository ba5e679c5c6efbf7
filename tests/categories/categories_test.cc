#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>

#include "categories/category.h"
#include "categories/tasks.h"
#include "suites/builtin_tasks.h"

namespace eh::categories {
namespace {

std::vector<std::string> NamesOf(const std::vector<const TaskInfo*>& tasks) {
  std::vector<std::string> out;
  for (const auto* t : tasks) out.push_back(t->name);
  return out;
}

TEST(Properties, TextFormsRoundTrip) {
  for (auto a :
       {Augmentation::kNone, Augmentation::kCrop, Augmentation::kFlip, Augmentation::kRotate,
        Augmentation::kShift, Augmentation::kIntensity, Augmentation::kShiftIntensity}) {
    EXPECT_EQ(*ParseAugmentation(ToString(a)), a);
  }
  EXPECT_EQ(ToString(Distractor::kNaturalVideo), "natural-video");
  EXPECT_EQ(ToString(RewardDensity::kDensePlus), "dense+");
  auto bad = ParseCentring("off-center");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("did you mean 'off-centre'"), std::string::npos);
}

TEST(Categories, BuiltinCellsSelectThePapersTasks) {
  auto cells = CategorySet::Builtin(suites::BuiltinTaskTable());
  ASSERT_TRUE(cells) << cells.error().message;
  ASSERT_EQ(cells->Ids(),
            (std::vector<std::string>{"C1", "C2", "C3", "C4", "C5", "C6", "C7", "C8"}));
  const std::vector<std::string> six = {"dmc/cartpole-swingup", "dmc/cheetah-run",
                                        "dmc/hopper-hop",       "dmc/walker-walk",
                                        "dmc/reacher-easy",     "dmc/finger-spin"};
  for (const char* id : {"C4", "C5", "C6"})
    EXPECT_EQ(NamesOf((*cells->Find(id))->Tasks(suites::BuiltinTaskTable())), six);
  EXPECT_EQ(NamesOf((*cells->Find("C7"))->Tasks(suites::BuiltinTaskTable())),
            (std::vector<std::string>{"dmc/ball_in_cup-catch"}));
  auto c8 = NamesOf((*cells->Find("C8"))->Tasks(suites::BuiltinTaskTable()));
  EXPECT_EQ(c8.size(), 5u);
  EXPECT_EQ(std::count(c8.begin(), c8.end(), "dmc/hopper-hop"), 0);
  // C1–C3 are instantiated per suite: Atari 100k games (ale) and grid games (arcade).
  const auto* c1 = *cells->Find("C1");
  EXPECT_EQ(c1->Suites(suites::BuiltinTaskTable()), (std::vector<std::string>{"arcade", "ale"}));
  EXPECT_EQ(c1->TasksOfSuite("ale", suites::BuiltinTaskTable()).size(), 7u);
  EXPECT_EQ(NamesOf(c1->TasksOfSuite("arcade", suites::BuiltinTaskTable())),
            (std::vector<std::string>{"arcade/asterix", "arcade/breakout", "arcade/seaquest",
                                      "arcade/space-invaders"}));
  EXPECT_EQ((*cells->Find("C2"))->TasksOfSuite("ale", suites::BuiltinTaskTable()).size(), 7u);
  EXPECT_EQ((*cells->Find("C2"))->TasksOfSuite("arcade", suites::BuiltinTaskTable()).size(), 4u);
  // 10 human-optimal + 6 score-exploit Atari games; asterix, breakout and seaquest.
  EXPECT_EQ((*cells->Find("C3"))->TasksOfSuite("ale", suites::BuiltinTaskTable()).size(), 16u);
  EXPECT_EQ(NamesOf((*cells->Find("C3"))->TasksOfSuite("arcade", suites::BuiltinTaskTable())),
            (std::vector<std::string>{"arcade/asterix", "arcade/breakout", "arcade/seaquest"}));
  EXPECT_EQ((*cells->Find("C1"))->Tasks(suites::BuiltinTaskTable()).size(), 7u + 4u);
  EXPECT_TRUE((*cells->Find("C8"))->TasksOfSuite("arcade", suites::BuiltinTaskTable()).empty());
  EXPECT_EQ((*cells->Find("C5"))->RunPipeline()->augmentation, Augmentation::kCrop);
  EXPECT_EQ((*cells->Find("C2"))->RunPipeline()->augmentation, Augmentation::kShiftIntensity);
  EXPECT_EQ((*cells->Find("C4"))->RunPipeline()->distractor, Distractor::kNaturalVideo);
}

TEST(Categories, MembershipIsDecidedByTheRunsProperties) {
  auto cells = CategorySet::Builtin(suites::BuiltinTaskTable());
  ASSERT_TRUE(cells);
  const TaskInfo* cartpole = *suites::BuiltinTaskTable().Find("dmc/cartpole-swingup");
  auto ids = [&](const Pipeline& p) {
    std::vector<std::string> out;
    for (const auto* c : cells->CellsOf({cartpole, p})) out.push_back(c->id);
    return out;
  };
  EXPECT_EQ(ids({}), (std::vector<std::string>{"C8"}));
  EXPECT_EQ(ids({Distractor::kNaturalVideo, Centring::kCentred, Augmentation::kNone}),
            (std::vector<std::string>{"C4"}));
  EXPECT_EQ(ids({Distractor::kNaturalVideo, Centring::kCentred, Augmentation::kCrop}),
            (std::vector<std::string>{"C5"}));
  // Off-centre runs are in no built-in cell: the paper's cells are all centred.
  EXPECT_TRUE(ids({Distractor::kNaturalVideo, Centring::kOffCentre, Augmentation::kCrop}).empty());
  const TaskInfo* hopper = *suites::BuiltinTaskTable().Find("dmc/hopper-hop");
  EXPECT_TRUE(cells->CellsOf({hopper, {}}).empty());  // hopper is excluded from C8
  const TaskInfo* alien = *suites::BuiltinTaskTable().Find("ale/Alien");
  EXPECT_EQ(
      cells
          ->CellsOf(
              {alien, {Distractor::kNone, Centring::kCentred, Augmentation::kShiftIntensity}})[0]
          ->id,
      "C2");
  // Freeway is the sparse grid game: in no built-in cell. Breakout sits in C1 and C3.
  const TaskInfo* freeway = *suites::BuiltinTaskTable().Find("arcade/freeway");
  EXPECT_TRUE(cells->CellsOf({freeway, {}}).empty());
  const TaskInfo* breakout = *suites::BuiltinTaskTable().Find("arcade/breakout");
  std::vector<std::string> breakout_cells;
  for (const auto* c : cells->CellsOf({breakout, {}})) breakout_cells.push_back(c->id);
  EXPECT_EQ(breakout_cells, (std::vector<std::string>{"C1", "C3"}));
}

TEST(Categories, InstancesAreParsedAndChecked) {
  auto ok = CategorySet::Parse(R"({"categories":[{"id":"x","where":{"augmentation":"none"},
      "instances":[{"suite":"arcade","tasks":["arcade/freeway"],"note":"sparse"}]}]})",
                               "inline", suites::BuiltinTaskTable());
  ASSERT_TRUE(ok) << ok.error().message;
  EXPECT_EQ(NamesOf(ok->all()[0].Tasks(suites::BuiltinTaskTable())),
            (std::vector<std::string>{"arcade/freeway"}));
  auto wrong_suite = CategorySet::Parse(
      R"({"categories":[{"id":"x","instances":[{"suite":"ale","tasks":["arcade/freeway"]}]}]})",
      "inline", suites::BuiltinTaskTable());
  ASSERT_FALSE(wrong_suite);
  EXPECT_NE(wrong_suite.error().message.find("not in suite 'ale'"), std::string::npos);
  auto twice = CategorySet::Parse(
      R"({"categories":[{"id":"x","instances":[{"suite":"ale"},{"suite":"ale"}]}]})", "inline",
      suites::BuiltinTaskTable());
  EXPECT_FALSE(twice);
  auto typo = CategorySet::Parse(
      R"({"categories":[{"id":"x","instances":[{"suite":"ale","gruop":["dense"]}]}]})", "f",
      suites::BuiltinTaskTable());
  ASSERT_FALSE(typo);
  EXPECT_NE(typo.error().message.find("did you mean 'group'"), std::string::npos);
}

TEST(Categories, UserFileAddsCellsAndRejectsBadOnes) {
  auto user = CategorySet::Parse(R"({"categories":[{"id":"crop-any","where":{"suite":"dmc",
      "augmentation":["crop","flip"]}}]})",
                                 "inline", suites::BuiltinTaskTable());
  ASSERT_TRUE(user) << user.error().message;
  auto cells = CategorySet::Builtin(suites::BuiltinTaskTable());
  ASSERT_TRUE(cells->Merge(*user));
  auto c = cells->Find("crop-any");
  ASSERT_TRUE(c);
  EXPECT_EQ((*c)->Tasks(suites::BuiltinTaskTable()).size(), 7u);
  auto pipeline = (*c)->RunPipeline();
  ASSERT_FALSE(pipeline);  // two augmentations: report-only
  EXPECT_NE(pipeline.error().message.find("augmentation"), std::string::npos);

  auto dup =
      CategorySet::Parse(R"({"categories":[{"id":"C8"}]})", "inline", suites::BuiltinTaskTable());
  ASSERT_TRUE(dup);
  EXPECT_FALSE(CategorySet::Builtin(suites::BuiltinTaskTable())->Merge(*dup));

  auto typo = CategorySet::Parse(R"({"categories":[{"id":"x","where":{"sute":"dmc"}}]})", "f",
                                 suites::BuiltinTaskTable());
  ASSERT_FALSE(typo);
  EXPECT_NE(typo.error().message.find("did you mean 'suite'"), std::string::npos);
  EXPECT_FALSE(CategorySet::Parse("not json", "f", suites::BuiltinTaskTable()));
  auto bad_task =
      CategorySet::Parse(R"({"categories":[{"id":"x","where":{"tasks":["dmc/nope"]}}]})", "f",
                         suites::BuiltinTaskTable());
  EXPECT_FALSE(bad_task);
  auto bad_value =
      CategorySet::Parse(R"({"categories":[{"id":"x","where":{"distractor":"video"}}]})", "f",
                         suites::BuiltinTaskTable());
  EXPECT_FALSE(bad_value);
  auto missing = CategorySet::Builtin(suites::BuiltinTaskTable())->Find("C9");
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().message.find("did you mean 'C"), std::string::npos);
}

TEST(Categories, EveryMistakeOfAFileIsReportedAtOnce) {
  // Three bad cells and a duplicate id: one message lists all four, in file order, each with its
  // own place; the good cell between them is not an error.
  auto r = CategorySet::Parse(
      R"({"categories":[{"id":"A","where":{"sute":"dmc"}},
                        {"id":"B","where":{"suite":"dmc"}},
                        {"id":"C","where":{"distractor":"video"}},
                        {"id":"B","where":{"suite":"dmc"}},
                        {"id":"D","where":{"tasks":["dmc/nope"]}}]})",
      "mine.json", suites::BuiltinTaskTable());
  ASSERT_FALSE(r);
  const std::string& m = r.error().message;
  EXPECT_EQ(m.rfind("4 errors in mine.json:\n  ", 0), 0u) << m;
  const auto a = m.find("did you mean 'suite'"), c = m.find("video"),
             b = m.find("category id 'B' defined twice"), d = m.find("dmc/nope");
  ASSERT_NE(a, std::string::npos) << m;
  ASSERT_NE(b, std::string::npos) << m;
  ASSERT_NE(c, std::string::npos) << m;
  ASSERT_NE(d, std::string::npos) << m;
  EXPECT_TRUE(a < c && c < b && b < d) << m;
  // One mistake keeps its one-line message.
  auto one = CategorySet::Parse(R"({"categories":[{"id":"A","where":{"sute":"dmc"}}]})", "f",
                                suites::BuiltinTaskTable());
  ASSERT_FALSE(one);
  EXPECT_EQ(one.error().message.find("errors in"), std::string::npos) << one.error().message;
  // Merging over the built-ins names every id taken.
  auto clash = CategorySet::Parse(R"({"categories":[{"id":"C1"},{"id":"C8"}]})", "f",
                                  suites::BuiltinTaskTable());
  ASSERT_TRUE(clash);
  auto merged = CategorySet::Builtin(suites::BuiltinTaskTable())->Merge(*clash);
  ASSERT_FALSE(merged);
  EXPECT_NE(merged.error().message.find("'C1'"), std::string::npos) << merged.error().message;
  EXPECT_NE(merged.error().message.find("'C8'"), std::string::npos) << merged.error().message;
}

TEST(Categories, HostileFilesAreRefusedQuicklyWithAReason) {
  // 100 000 levels of nesting once overflowed the stack copying 'where': refused before parsing.
  const std::string deep = R"({"categories":[{"id":"x","where":)" + std::string(100000, '[') +
                           std::string(100000, ']') + "}]}";
  auto nested = CategorySet::Parse(deep, "deep.json", suites::BuiltinTaskTable());
  ASSERT_FALSE(nested);
  EXPECT_NE(nested.error().message.find("nested more than 64 levels"), std::string::npos)
      << nested.error().message;
  // More cells than a file may hold; the count is checked before any cell is parsed.
  std::string many = R"({"categories":[)";
  for (size_t i = 0; i <= kMaxCells; ++i)
    many += fmt::format(R"({}{{"id":"c{}"}})", i ? "," : "", i);
  many += "]}";
  auto too_many = CategorySet::Parse(many, "many.json", suites::BuiltinTaskTable());
  ASSERT_FALSE(too_many);
  EXPECT_NE(too_many.error().message.find("at most 10000"), std::string::npos);
  // Ids are names: a terminal escape in one never reaches a table or a terminal.
  auto escape = CategorySet::Parse(R"({"categories":[{"id":"C1\u001b]0;owned\u0007"}]})", "f",
                                   suites::BuiltinTaskTable());
  ASSERT_FALSE(escape);
  EXPECT_NE(escape.error().message.find("\\x1b"), std::string::npos) << escape.error().message;
  EXPECT_EQ(escape.error().message.find('\x1b'), std::string::npos);
  // A duplicate among many is found (with a set, not by comparing every pair).
  std::string dup = R"({"categories":[)";
  for (int i = 0; i < 5000; ++i) dup += fmt::format(R"({{"id":"c{}"}},)", i);
  dup += R"({"id":"c17"}]})";
  auto twice = CategorySet::Parse(dup, "dup.json", suites::BuiltinTaskTable());
  ASSERT_FALSE(twice);
  EXPECT_NE(twice.error().message.find("'c17' defined twice"), std::string::npos);
}

}  // namespace
}  // namespace eh::categories
