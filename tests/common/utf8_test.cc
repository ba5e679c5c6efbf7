#include "common/utf8.h"

#include <gtest/gtest.h>

namespace eh {
namespace {

TEST(Utf8, AcceptsWellFormedTextAndFindsTheFirstBadByte) {
  EXPECT_EQ(FirstInvalidUtf8(""), std::nullopt);
  EXPECT_EQ(FirstInvalidUtf8("plain ascii"), std::nullopt);
  EXPECT_EQ(FirstInvalidUtf8("d\xc3\xa4r \xe2\x82\xac \xf0\x9f\x98\x80"), std::nullopt);
  EXPECT_EQ(FirstInvalidUtf8("d\xe4r"), 1u);            // Latin-1, a lead byte with no tail
  EXPECT_EQ(FirstInvalidUtf8("ab\x80"), 2u);            // a lone continuation byte
  EXPECT_EQ(FirstInvalidUtf8("\xc0\xaf"), 0u);          // overlong '/'
  EXPECT_EQ(FirstInvalidUtf8("\xe0\x80\xaf"), 0u);      // overlong, three bytes
  EXPECT_EQ(FirstInvalidUtf8("\xed\xa0\x80"), 0u);      // a UTF-16 surrogate
  EXPECT_EQ(FirstInvalidUtf8("\xf4\x90\x80\x80"), 0u);  // above U+10FFFF
  EXPECT_EQ(FirstInvalidUtf8("x\xf0\x9f\x98"), 1u);     // cut short at the end
  EXPECT_EQ(FirstInvalidUtf8("\xff"), 0u);
}

TEST(Utf8, DescribesAnOffsetByLineAndColumn) {
  EXPECT_EQ(DescribeOffset("ab\ncd", 4), "line 2, column 2 (byte 4)");
  EXPECT_EQ(DescribeOffset("abc", 0), "line 1, column 1 (byte 0)");
}

TEST(Utf8, SanitizeReplacesOnlyTheBadBytes) {
  EXPECT_EQ(SanitizeUtf8("d\xe4r"), "d\xef\xbf\xbdr");
  EXPECT_EQ(SanitizeUtf8("d\xc3\xa4r"), "d\xc3\xa4r");
  EXPECT_EQ(SanitizeUtf8("\xed\xa0\x80"), "\xef\xbf\xbd\xef\xbf\xbd\xef\xbf\xbd");
}

}  // namespace
}  // namespace eh
