// ParseJsonText: a user's JSON file parsed, or where and why it is not JSON.
#include "common/json_depth.h"

#include <gtest/gtest.h>

#include <string>

namespace eh {
namespace {

TEST(JsonText, ParsesAndSaysWhereTextStopsBeingJson) {
  auto ok = ParseJsonText(R"({"a": [1, 2]})");
  ASSERT_TRUE(ok);
  EXPECT_EQ((*ok)["a"][1], 2);
  // A missing value on line 3: the line, the column and the parser's reason, without its
  // exception id.
  auto bad = ParseJsonText("{\n  \"a\": 1,\n  \"b\": }\n");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
  const std::string& m = bad.error().message;
  EXPECT_EQ(m.rfind("not valid JSON: line 3, column 8: ", 0), 0u) << m;
  EXPECT_EQ(m.find("json.exception"), std::string::npos) << m;
  EXPECT_NE(m.find("unexpected '}'"), std::string::npos) << m;
  // Truncated text: the position just past its end.
  auto cut = ParseJsonText("{\"categories\": [");
  ASSERT_FALSE(cut);
  EXPECT_NE(cut.error().message.find("line 1, column 17: unexpected end of input"),
            std::string::npos)
      << cut.error().message;
  // A number no double holds: refused with the parser's words (found by fuzz_import), never
  // thrown past the function.
  auto huge = ParseJsonText("[1e444445]");
  ASSERT_FALSE(huge);
  EXPECT_EQ(huge.error().message, "not valid JSON: number overflow parsing '1e444445'")
      << huge.error().message;
  // Too deep: the bracket that opens the 65th level, before anything is parsed.
  auto deep = ParseJsonText(std::string(100, '[') + std::string(100, ']'));
  ASSERT_FALSE(deep);
  EXPECT_NE(deep.error().message.find("line 1, column 65 (byte 64): nested more than 64"),
            std::string::npos)
      << deep.error().message;
}

}  // namespace
}  // namespace eh
