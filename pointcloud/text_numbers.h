#pragma once
// Numbers in the text formats (OFF, XYZ, PCD, ASCII PLY): a whole token parsed exactly as
// std::from_chars does, with the leading '+' that from_chars refuses but the formats' writers
// emit; and the shortest text that reads back to the same value.

#include <charconv>
#include <string>
#include <string_view>
#include <system_error>

namespace pf::pointcloud {

/// Parses the whole of `token` (an optional leading '+' allowed) into `value` as
/// std::from_chars does for T (double, float or an integer type): true only when every
/// character was used and the value is in T's range.
template <typename T>
bool parseWholeNumber(std::string_view token, T& value) {
  const char* b = token.data();
  const char* e = b + token.size();
  if (b < e && *b == '+') ++b;
  const auto r = std::from_chars(b, e, value);
  return r.ec == std::errc() && r.ptr == e;
}

/// Appends the shortest decimal text that reads back to exactly `v` as a T (a float's text is
/// shorter than the same value's as a double).
template <typename T>
void appendShortest(std::string& out, T v) {
  char b[32];
  const auto r = std::to_chars(b, b + sizeof b, v);
  out.append(b, r.ptr);
}

}  // namespace pf::pointcloud
