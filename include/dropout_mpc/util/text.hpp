#pragma once
/// @file text.hpp
/// Small text helpers for messages and headers.
#include <string>
#include <vector>

namespace dmpc {

/// The parts joined by sep: join({"a", "b"}, ", ") is "a, b"; no parts give "".
inline std::string join(const std::vector<std::string>& parts, const std::string& sep) {
  std::string s;
  for (const std::string& p : parts) s += (s.empty() ? "" : sep) + p;
  return s;
}

}  // namespace dmpc
