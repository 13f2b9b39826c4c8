#include "toml_render.h"

#include <sstream>

#include <fmt/format.h>

namespace cranelab::detail {

namespace {
constexpr std::size_t kMaxRenderedChars = 120;
}  // namespace

std::string quote_string(std::string_view s) {
  std::string out = "\"";
  for (char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          out += fmt::format("\\u{:04X}", static_cast<unsigned>(c));
        } else {
          out += c;
        }
    }
  }
  return out + '"';
}

// The value as the user (approximately) wrote it, for messages.
std::string render(const toml::node& n) {
  std::string s;
  if (const auto* v = n.as_integer()) {
    s = fmt::format("{}", v->get());
  } else if (const auto* v = n.as_floating_point()) {
    s = fmt::format("{}", v->get());
    if (s.find_first_of(".en") == std::string::npos) s += ".0";  // keep 2.0 visibly a float
  } else if (const auto* v = n.as_string()) {
    s = quote_string(v->get());
  } else if (const auto* v = n.as_boolean()) {
    s = v->get() ? "true" : "false";
  } else if (const auto* a = n.as_array()) {
    s = "[";
    for (std::size_t i = 0; i < a->size() && s.size() < kMaxRenderedChars; ++i) {
      s += (i ? ", " : "") + render(*a->get(i));
    }
    s += "]";
  } else if (const auto* t = n.as_table()) {
    s = "{";
    bool first = true;
    for (auto&& [k, v] : *t) {
      if (s.size() >= kMaxRenderedChars) break;
      s += fmt::format("{}{} = {}", first ? " " : ", ", k.str(), render(v));
      first = false;
    }
    s += first ? "}" : " }";
  } else {
    std::ostringstream os;
    n.visit([&os](auto&& x) { os << x; });
    s = os.str();
  }
  if (s.size() > kMaxRenderedChars) s = s.substr(0, kMaxRenderedChars - 3) + "...";
  return s;
}

}  // namespace cranelab::detail
