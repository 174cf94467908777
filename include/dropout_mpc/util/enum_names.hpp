#pragma once
/// @file enum_names.hpp
/// An enum's names in configs and files: one table per enum gives a choice key's choices, its
/// parse and the name written back.
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace dmpc {

/// An enum's config names: one table per enum, which gives both a key's choices and its parse.
template <class E>
using EnumNames = std::vector<std::pair<std::string, E>>;

template <class E>
std::vector<std::string> enum_choices(const EnumNames<E>& names) {
  std::vector<std::string> c;
  for (const auto& [n, e] : names) c.push_back(n);
  return c;
}
template <class E>
E enum_value(const EnumNames<E>& names, const std::string& name) {
  for (const auto& [n, e] : names)
    if (n == name) return e;
  throw std::logic_error("not a declared name: " + name);  // the reader checked the choices
}
template <class E>
const std::string& enum_name(const EnumNames<E>& names, E value) {
  for (const auto& [n, e] : names)
    if (e == value) return n;
  throw std::logic_error("an enum value without a name");
}

}  // namespace dmpc
