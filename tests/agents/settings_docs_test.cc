// Every learner setting is documented: docs/agents.md names every key of every family's
// settings table.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "agents/der/der_settings.h"
#include "agents/dreamer/dreamer_settings.h"
#include "agents/sac/sac_settings.h"

namespace eh::agents {
namespace {

TEST(SettingsTables, EverySettingIsDocumented) {
  // docs/agents.md's hyperparameter tables name every key of every family's settings tables,
  // so a new row cannot land undocumented.
  std::ifstream in(std::string(EVALHARNESS_SOURCE_DIR) + "/docs/agents.md");
  ASSERT_TRUE(in);
  std::stringstream doc;
  doc << in.rdbuf();
  for (const auto& s : sac::Settings()) {
    EXPECT_NE(doc.str().find(std::string("`") + s.key + "`"), std::string::npos) << s.key;
  }
  for (const auto& s : der::Settings()) {
    EXPECT_NE(doc.str().find(std::string("`") + s.key + "`"), std::string::npos) << s.key;
  }
  for (const auto& s : dreamer::Settings()) {
    EXPECT_NE(doc.str().find(std::string("`") + s.key + "`"), std::string::npos) << s.key;
  }
}

}  // namespace
}  // namespace eh::agents
