// Private: TOML values as the user (approximately) wrote them, for error messages of the scenario
// and sweep readers.
#pragma once

#include <string>
#include <string_view>

#include <toml++/toml.h>

namespace cranelab::detail {

// A TOML basic string with escapes: "a \"b\"".
std::string quote_string(std::string_view s);
// The node as written (2.0 stays visibly a float; arrays and tables in brief), at most 120 chars.
std::string render(const toml::node& n);

}  // namespace cranelab::detail
