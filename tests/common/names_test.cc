#include "common/names.h"

#include <gtest/gtest.h>

namespace eh {
namespace {

// U+202E as UTF-8, built from bytes: in a string literal it would reverse the source's text.
const std::string kRightToLeftOverride = {'\xe2', '\x80', '\xae'};

TEST(EditDistance, CountsEditsCaseInsensitively) {
  EXPECT_EQ(EditDistance("kitten", "sitting"), 3);
  EXPECT_EQ(EditDistance("C8", "c8"), 0);
  EXPECT_EQ(EditDistance("", "abc"), 3);
}

TEST(NearestName, FindsTyposAndUnqualifiedTaskNames) {
  const std::vector<std::string> names = {"dmc/cartpole-swingup", "dmc/cheetah-run", "ale/Alien"};
  EXPECT_EQ(NearestName("cartpole-swingup", names), "dmc/cartpole-swingup");
  EXPECT_EQ(NearestName("dmc/cheeta-run", names), "dmc/cheetah-run");
  EXPECT_EQ(NearestName("zzzzzzzzzzzz", names), std::nullopt);
}

TEST(UnknownNameMessage, SuggestsOrListsKnownNames) {
  EXPECT_EQ(UnknownNameMessage("agent", "randm", {"random"}),
            "unknown agent 'randm' (did you mean 'random'?)");
  EXPECT_EQ(UnknownNameMessage("agent", "qqqqqqqq", {"random", "sac"}),
            "unknown agent 'qqqqqqqq'; known: random, sac");
  // Nothing to suggest or list (no agent registered yet): said so, not an empty list.
  EXPECT_EQ(UnknownNameMessage("registered agent", "nope", {}),
            "unknown registered agent 'nope'; there are none");
}

TEST(CheckName, OneRulePerKind) {
  EXPECT_TRUE(CheckName("agent name", "py-random_2.0", NameKind::kIdentifier));
  EXPECT_FALSE(CheckName("agent name", "dmc/x", NameKind::kIdentifier));
  EXPECT_TRUE(CheckName("task", "dmc/cartpole-swingup", NameKind::kTask));
  EXPECT_TRUE(CheckName("family", "State metric", NameKind::kLabel));
  EXPECT_TRUE(CheckName("agent", "SAC+AE", NameKind::kLabel));
  EXPECT_TRUE(CheckName("agent", "Dreamer — v2", NameKind::kLabel));  // UTF-8 text is fine
  for (const std::string& bad :
       {std::string(""), std::string(65, 'a'), std::string("x;rm -rf"), std::string("a b")}) {
    EXPECT_FALSE(CheckName("agent name", bad, NameKind::kIdentifier)) << bad;
  }
  // Control characters, bidi overrides and bad UTF-8 are no label's.
  for (const std::string& bad :
       {std::string("random\0", 7), std::string("\x1b[2J"), "abc" + kRightToLeftOverride,
        std::string("\xff"), std::string("tab\there")}) {
    auto st = CheckName("family", bad, NameKind::kLabel);
    ASSERT_FALSE(st);
    EXPECT_EQ(st.error().message.find('\x1b'), std::string::npos);  // the message is safe too
  }
  EXPECT_TRUE(CheckName("import source", std::string(4096, 'p'), NameKind::kText));
  EXPECT_FALSE(CheckName("import source", std::string(4097, 'p'), NameKind::kText));
}

TEST(Printable, EscapesWhatWouldControlATerminal) {
  EXPECT_EQ(Printable("plain text — é"), "plain text — é");
  EXPECT_EQ(Printable("\x1b]0;title\x07"), "\\x1b]0;title\\x07");  // OSC window title
  EXPECT_EQ(Printable("a\nb\r"), "a\\x0ab\\x0d");
  EXPECT_EQ(Printable("x" + kRightToLeftOverride + "evil"),
            "x\\u202eevil");                       // right-to-left override
  EXPECT_EQ(Printable("\xc2\x9b"), "\\u009b");     // C1 control (CSI)
  EXPECT_EQ(Printable("\xff\xfe"), "\\xff\\xfe");  // not UTF-8
  EXPECT_EQ(Printable(std::string("nul\0", 4)), "nul\\x00");
}

TEST(NearestName, AHugeNameGetsNoSuggestionAndAShortMessage) {
  const std::string huge(1 << 20, 'r');
  EXPECT_EQ(NearestName(huge, {"random"}), std::nullopt);
  const std::string message = UnknownNameMessage("agent", huge, {"random"});
  EXPECT_LT(message.size(), 200u);
  EXPECT_NE(message.find("(1048576 bytes)"), std::string::npos);
}

}  // namespace
}  // namespace eh
