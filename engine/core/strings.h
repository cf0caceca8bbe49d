// Small string helpers shared by error messages and logs.
#pragma once

#include <string>
#include <vector>

namespace reorient {

/// "a, b, c" (or with another separator); "" for no items.
template <class Range>
std::string join(const Range& items, const std::string& sep = ", ") {
  std::string out;
  bool first = true;
  for (const auto& item : items) {
    if (!first) out += sep;
    out += item;
    first = false;
  }
  return out;
}

}  // namespace reorient
