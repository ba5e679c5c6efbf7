// common/enum_names.h: every enum's {value, name} table, in every library that owns one
// (categories, results_db, suites, agents, reports, harness). The tables live beside their enums,
// so this binary links eh_harness, the one library that reaches all of them, and is kept apart
// from common_tests, which links eh_common alone.
#include "common/enum_names.h"

#include <gtest/gtest.h>

#include <string>
#include <utility>
#include <vector>

#include "agents/agent.h"
#include "agents/der/der_settings.h"
#include "categories/properties.h"
#include "common/allocator.h"
#include "harness/slurm/slurm.h"
#include "harness/slurm/slurm_backend.h"
#include "harness/table.h"
#include "reports/statistics.h"
#include "results_db/records.h"
#include "suites/arcade/game.h"
#include "suites/environment.h"

namespace eh {
namespace {

// The names below are spelled out rather than read from the tables: they are stored in databases,
// JSON reports and protocol messages, so a table edit that renames a value must fail here.
template <class E>
using Expected = std::vector<std::pair<E, std::string>>;

// Checks that `table` lists exactly `expected`, in order, and that every name parses back.
template <class E, size_t N>
void ExpectRoundTrip(const EnumNames<E, N>& table, const Expected<E>& expected) {
  ASSERT_EQ(N, expected.size()) << table.kind();
  std::vector<std::string> names;
  for (size_t i = 0; i < N; ++i) {
    const auto& [value, name] = expected[i];
    EXPECT_EQ(table.entries()[i].first, value) << name;
    EXPECT_EQ(table.ToString(value), name);
    auto parsed = table.Parse(name);
    ASSERT_TRUE(parsed) << parsed.error().message;
    EXPECT_EQ(*parsed, value) << name;
    EXPECT_EQ(table.Find(name), value) << name;
    names.push_back(name);
  }
  EXPECT_EQ(table.Names(), names);
}

TEST(EnumNames, CategoryPropertiesRoundTrip) {
  using categories::ActionType, categories::RewardDensity, categories::Distractor,
      categories::Centring, categories::Augmentation;
  using categories::kActionTypeNames, categories::kRewardDensityNames, categories::kDistractorNames,
      categories::kCentringNames, categories::kAugmentationNames;
  ExpectRoundTrip(kActionTypeNames, Expected<ActionType>{{ActionType::kDiscrete, "discrete"},
                                                         {ActionType::kContinuous, "continuous"}});
  ExpectRoundTrip(kRewardDensityNames,
                  Expected<RewardDensity>{{RewardDensity::kDense, "dense"},
                                          {RewardDensity::kDensePlus, "dense+"},
                                          {RewardDensity::kSparse, "sparse"}});
  ExpectRoundTrip(kDistractorNames,
                  Expected<Distractor>{{Distractor::kNone, "none"},
                                       {Distractor::kNaturalVideo, "natural-video"}});
  ExpectRoundTrip(kCentringNames, Expected<Centring>{{Centring::kCentred, "centred"},
                                                     {Centring::kOffCentre, "off-centre"},
                                                     {Centring::kZoomedOut, "zoomed-out"}});
  ExpectRoundTrip(kAugmentationNames,
                  Expected<Augmentation>{{Augmentation::kNone, "none"},
                                         {Augmentation::kCrop, "crop"},
                                         {Augmentation::kFlip, "flip"},
                                         {Augmentation::kRotate, "rotate"},
                                         {Augmentation::kShift, "shift"},
                                         {Augmentation::kIntensity, "intensity"},
                                         {Augmentation::kShiftIntensity, "shift+intensity"}});
}

TEST(EnumNames, CategoryFunctionsUseTheTables) {
  using categories::kActionTypeNames, categories::kRewardDensityNames, categories::kDistractorNames,
      categories::kCentringNames, categories::kAugmentationNames;
  using categories::ToString;
  for (const auto& [v, name] : kActionTypeNames.entries()) {
    EXPECT_EQ(ToString(v), name);
    EXPECT_EQ(categories::ParseActionType(std::string(name)), v);
  }
  for (const auto& [v, name] : kRewardDensityNames.entries()) {
    EXPECT_EQ(ToString(v), name);
    EXPECT_EQ(categories::ParseRewardDensity(std::string(name)), v);
  }
  for (const auto& [v, name] : kDistractorNames.entries()) {
    EXPECT_EQ(ToString(v), name);
    EXPECT_EQ(categories::ParseDistractor(std::string(name)), v);
  }
  for (const auto& [v, name] : kCentringNames.entries()) {
    EXPECT_EQ(ToString(v), name);
    EXPECT_EQ(categories::ParseCentring(std::string(name)), v);
  }
  for (const auto& [v, name] : kAugmentationNames.entries()) {
    EXPECT_EQ(ToString(v), name);
    EXPECT_EQ(categories::ParseAugmentation(std::string(name)), v);
  }
}

TEST(EnumNames, OtherLibrariesRoundTrip) {
  using reports::IntervalMethod;
  ExpectRoundTrip(reports::kIntervalMethodNames,
                  Expected<IntervalMethod>{{IntervalMethod::kPercentile, "percentile"},
                                           {IntervalMethod::kBasic, "basic"},
                                           {IntervalMethod::kBca, "bca"}});
  for (const auto& [m, name] : reports::kIntervalMethodNames.entries()) {
    EXPECT_EQ(reports::ToString(m), name);
    EXPECT_EQ(reports::ParseIntervalMethod(std::string(name)), m);
  }

  using db::RunStatus;
  ExpectRoundTrip(db::kRunStatusNames, Expected<RunStatus>{{RunStatus::kPending, "pending"},
                                                           {RunStatus::kRunning, "running"},
                                                           {RunStatus::kDone, "done"},
                                                           {RunStatus::kFailed, "failed"}});
  for (const auto& [s, name] : db::kRunStatusNames.entries()) EXPECT_EQ(db::ToString(s), name);

  using harness::slurm::RunStanding;
  ExpectRoundTrip(harness::slurm::kRunStandingNames,
                  Expected<RunStanding>{{RunStanding::kDone, "done"},
                                        {RunStanding::kRunning, "running"},
                                        {RunStanding::kFailed, "failed"},
                                        {RunStanding::kPending, "pending"}});
  for (const auto& [s, name] : harness::slurm::kRunStandingNames.entries()) {
    EXPECT_EQ(harness::slurm::ToString(s), name);
  }

  using suites::arcade::GameAction;
  ExpectRoundTrip(suites::arcade::kGameActionNames,
                  Expected<GameAction>{{GameAction::kNoop, "noop"},
                                       {GameAction::kLeft, "left"},
                                       {GameAction::kUp, "up"},
                                       {GameAction::kRight, "right"},
                                       {GameAction::kDown, "down"},
                                       {GameAction::kFire, "fire"}});
  for (const auto& [a, name] : suites::arcade::kGameActionNames.entries()) {
    EXPECT_EQ(suites::arcade::ToString(a), name);
  }

  using agents::Mode;
  ExpectRoundTrip(agents::kModeNames,
                  Expected<Mode>{{Mode::kExplore, "explore"}, {Mode::kEval, "eval"}});

  using agents::DerFlavour;
  ExpectRoundTrip(agents::kDerFlavourNames,
                  Expected<DerFlavour>{{DerFlavour::kDer, "der"},
                                       {DerFlavour::kBaseline, "baseline-discrete"},
                                       {DerFlavour::kOtr, "otr"},
                                       {DerFlavour::kDrq, "drq-discrete"},
                                       {DerFlavour::kCurl, "curl-discrete"},
                                       {DerFlavour::kSpr, "spr-discrete"},
                                       {DerFlavour::kSprNoAug, "spr-no-aug-discrete"}});

  ExpectRoundTrip(kAllocatorTuningNames,
                  Expected<AllocatorTuning>{{AllocatorTuning::kApplied, "tuned"},
                                            {AllocatorTuning::kUserChoice, "environment"},
                                            {AllocatorTuning::kUnsupported, "unsupported"}});
}

TEST(EnumNames, PhaseObservationBackendAndFormatRoundTrip) {
  using db::Phase;
  ExpectRoundTrip(db::kPhaseNames,
                  Expected<Phase>{{Phase::kTrain, "train"}, {Phase::kEval, "eval"}});
  for (const auto& [p, name] : db::kPhaseNames.entries()) EXPECT_EQ(db::ToString(p), name);

  using suites::ObservationMode;
  ExpectRoundTrip(suites::kObservationModeNames,
                  Expected<ObservationMode>{{ObservationMode::kPixels, "pixels"},
                                            {ObservationMode::kState, "state"}});

  using harness::Backend;
  ExpectRoundTrip(harness::kBackendNames,
                  Expected<Backend>{{Backend::kLocal, "local"}, {Backend::kSlurm, "slurm"}});

  using harness::OutputFormat;
  ExpectRoundTrip(harness::kOutputFormatNames,
                  Expected<OutputFormat>{{OutputFormat::kTable, "table"},
                                         {OutputFormat::kText, "text"},
                                         {OutputFormat::kJson, "json"},
                                         {OutputFormat::kCsv, "csv"},
                                         {OutputFormat::kMarkdown, "md"},
                                         {OutputFormat::kHtml, "html"}});
  // A command's choices keep the order its help text lists them in.
  EXPECT_EQ(harness::OutputFormatNames({OutputFormat::kMarkdown, OutputFormat::kJson,
                                        OutputFormat::kCsv, OutputFormat::kHtml}),
            (std::vector<std::string>{"md", "json", "csv", "html"}));

  auto b = harness::kBackendNames.Parse("slrum");
  ASSERT_FALSE(b);
  EXPECT_EQ(b.error().message, "unknown backend 'slrum' (did you mean 'slurm'?)");
}

TEST(EnumNames, ErrorCodeNamesAreStable) {
  const Expected<ErrorCode> expected = {{ErrorCode::kInvalidArgument, "invalid-argument"},
                                        {ErrorCode::kNotFound, "not-found"},
                                        {ErrorCode::kUnavailable, "unavailable"},
                                        {ErrorCode::kBusy, "busy"},
                                        {ErrorCode::kDatabase, "database"},
                                        {ErrorCode::kSimulation, "simulation"},
                                        {ErrorCode::kRender, "render"},
                                        {ErrorCode::kAgent, "agent"},
                                        {ErrorCode::kScheduler, "scheduler"},
                                        {ErrorCode::kWrite, "write"},
                                        {ErrorCode::kInternal, "internal"}};
  for (const auto& [code, name] : expected) EXPECT_EQ(ErrorCodeName(code), name);
}

TEST(EnumNames, TypoGetsTheNearestNameWithTheEnumsKind) {
  auto c = categories::ParseCentring("of-centre");
  ASSERT_FALSE(c);
  EXPECT_EQ(c.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(c.error().message, "unknown centring 'of-centre' (did you mean 'off-centre'?)");

  auto m = reports::ParseIntervalMethod("bcaa");
  ASSERT_FALSE(m);
  EXPECT_EQ(m.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(m.error().message, "unknown interval method 'bcaa' (did you mean 'bca'?)");

  auto a = categories::kAugmentationNames.Parse("zzzzzzzzzz");
  ASSERT_FALSE(a);
  EXPECT_EQ(a.error().message,
            "unknown augmentation 'zzzzzzzzzz'; known: none, crop, flip, rotate, shift, intensity, "
            "shift+intensity");
}

enum class Colour { kRed, kGreen, kBlue };

TEST(EnumNames, ValuesMissingFromATableGetItsFallback) {
  constexpr auto kTwo =
      MakeEnumNames<Colour>("colour", {{Colour::kRed, "red"}, {Colour::kGreen, "green"}});
  constexpr auto kTwoOr =
      MakeEnumNames<Colour>("colour", {{Colour::kRed, "red"}, {Colour::kGreen, "green"}}, "red");
  EXPECT_STREQ(kTwo.ToString(Colour::kBlue), "?");
  EXPECT_STREQ(kTwoOr.ToString(Colour::kBlue), "red");
  EXPECT_EQ(kTwo.Find("blue"), std::nullopt);
  EXPECT_EQ(kTwo.Find("Red"), std::nullopt);  // exact match only, like the chains it replaced
  static_assert(kTwo.Find("green") == Colour::kGreen);
  static_assert(std::string_view(kTwo.ToString(Colour::kRed)) == "red");
  EXPECT_EQ(kTwo.kind(), "colour");
}

}  // namespace
}  // namespace eh
