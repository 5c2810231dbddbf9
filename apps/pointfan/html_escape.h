#pragma once
// Text put into HTML: the one escape of the pages (the report, the viewer, the sweep), header-only
// so that the viewer's library (pointfan_viewer, which links only the core) has it too.

#include <string>

namespace pf::cli {

/// `text` with &, <, > and " escaped for HTML text and attribute values.
inline std::string htmlEscape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

}  // namespace pf::cli
