// UTF-8 validity, checked where outside bytes enter the database or a JSON document:
// nlohmann::json throws when it serialises a string that is not UTF-8, so text from CSV files,
// command lines and stored rows is checked (or its bad bytes replaced) before it gets there.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

namespace eh {

/// The byte offset of the first byte that does not start or continue a well-formed UTF-8
/// sequence (RFC 3629: no overlong forms, no surrogates, nothing above U+10FFFF), or nullopt
/// when all of `text` is valid.
std::optional<size_t> FirstInvalidUtf8(std::string_view text);

/// "line L, column C (byte B)" for byte offset `offset` of `text`, lines and columns from 1, so an
/// error can point a user at the byte in their editor.
std::string DescribeOffset(std::string_view text, size_t offset);

/// `text` with every invalid UTF-8 byte replaced by U+FFFD, for showing stored text that came
/// from elsewhere (it never fails, and leaves valid text unchanged).
std::string SanitizeUtf8(std::string_view text);

}  // namespace eh
