// A scenario from an already parsed TOML table: for callers that build or modify the document
// (sweeps setting factor values, Python dicts) instead of writing TOML text. Same validation and
// messages as parse_scenario; nodes without a source position are reported without a line.
#pragma once

#include <string_view>

#include <toml++/toml.h>

#include "cranelab/scenario.h"

namespace cranelab {

Scenario scenario_from_table(const toml::table& root, std::string_view source_name);

}  // namespace cranelab
