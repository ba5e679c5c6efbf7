// The learner families' flavour tables (agents/sac/sac_flavours, agents/der/der_flavours): a row
// per registered name, and the DER rows' switches and defaults as the references set them.
#include <gtest/gtest.h>

#include <algorithm>

#include "agents/der/der_flavours.h"
#include "agents/sac/sac_flavours.h"

namespace eh::agents {
namespace {

// InfoOf reads the row of any flavour without a check: each table must cover its enum's names,
// once each.
template <class Names, class Rows>
void ExpectOneRowPerName(const Names& names, const Rows& rows) {
  for (const auto& entry : names.entries()) {
    const auto flavour = entry.first;  // a plain variable: lambdas cannot capture bindings
    const auto n = std::count_if(rows.begin(), rows.end(),
                                 [&](const auto& row) { return row.flavour == flavour; });
    EXPECT_EQ(n, 1) << entry.second;
  }
  EXPECT_EQ(rows.size(), names.entries().size());
}

TEST(SacFlavourTable, EveryFlavourHasOneRow) {
  ExpectOneRowPerName(kSacFlavourNames, sac::Flavours());
}

TEST(DerFlavourTable, EveryFlavourHasOneRow) {
  ExpectOneRowPerName(kDerFlavourNames, der::Flavours());
}

TEST(DerFlavourTable, EachRowsEncoderLossAndTraining) {
  using der::EncoderLoss;
  EXPECT_EQ(der::InfoOf(DerFlavour::kDer).encoder_loss, EncoderLoss::kNone);
  EXPECT_EQ(der::InfoOf(DerFlavour::kBaseline).encoder_loss, EncoderLoss::kHeads);
  EXPECT_EQ(der::InfoOf(DerFlavour::kOtr).encoder_loss, EncoderLoss::kNone);
  EXPECT_EQ(der::InfoOf(DerFlavour::kDrq).encoder_loss, EncoderLoss::kNone);
  EXPECT_EQ(der::InfoOf(DerFlavour::kCurl).encoder_loss, EncoderLoss::kContrastive);
  EXPECT_TRUE(der::UsesSpr(DerFlavour::kSpr));
  EXPECT_TRUE(der::UsesSpr(DerFlavour::kSprNoAug));
  EXPECT_FALSE(der::UsesSpr(DerFlavour::kCurl));
  // SPR** alone trains on what acting sees; CURL alone needs pixels (two views of an image).
  for (const auto& row : der::Flavours()) {
    const char* name = kDerFlavourNames.ToString(row.flavour);
    EXPECT_EQ(row.augments_training, row.flavour != DerFlavour::kSprNoAug) << name;
    EXPECT_EQ(*row.pixels_only_because != '\0', row.flavour == DerFlavour::kCurl) << name;
    EXPECT_EQ(row.in_default_set,
              row.flavour == DerFlavour::kDer || row.flavour == DerFlavour::kBaseline)
        << name;
  }
}

TEST(DerFlavourTable, DefaultsAreEachReferencesSettings) {
  // HyperFor is the row's defaults.
  for (const auto& row : der::Flavours()) {
    EXPECT_EQ(der::ToJson(der::HyperFor(row.flavour)), der::ToJson(row.defaults()))
        << kDerFlavourNames.ToString(row.flavour);
  }
  // DER's (der, baseline-discrete, curl-discrete share them), OTRainbow's, DrQ(ε)'s and SPR's
  // distinguishing settings.
  const der::Hyper der = der::HyperFor(DerFlavour::kDer);
  EXPECT_EQ(der.n_step, 20);
  EXPECT_EQ(der.init_steps, 1600);
  EXPECT_EQ(der::ToJson(der::HyperFor(DerFlavour::kCurl)), der::ToJson(der));
  const der::Hyper otr = der::HyperFor(DerFlavour::kOtr);
  EXPECT_EQ(otr.updates_per_step, 8);
  EXPECT_EQ(otr.noisy, 0);
  EXPECT_EQ(otr.dueling, 0);
  const der::Hyper drq = der::HyperFor(DerFlavour::kDrq);
  EXPECT_EQ(drq.distributional, 0);
  EXPECT_EQ(drq.target_update_period, 1);
  const der::Hyper spr = der::HyperFor(DerFlavour::kSpr);
  EXPECT_EQ(spr.noisy_epsilon, 1);
  EXPECT_EQ(spr.updates_per_step, 2);
  EXPECT_EQ(der::ToJson(der::HyperFor(DerFlavour::kSprNoAug)), der::ToJson(spr));
}

}  // namespace
}  // namespace eh::agents
