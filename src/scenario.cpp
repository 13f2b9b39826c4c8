// Scenario loader: TOML -> Scenario. Every key is checked for type, range and membership of its
// section; errors name the file, line, key, value and what is allowed (docs/scenarios.md).
#include "cranelab/scenario.h"
#include "cranelab/scenario_table.h"
#include "toml_render.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <numbers>
#include <optional>
#include <span>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <fmt/format.h>
#include <toml++/toml.h>

namespace cranelab {

using detail::quote_string;
using detail::render;
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Range of a scalar key; bounds are inclusive unless marked exclusive.
struct Range {
  double min = -kInf;
  double max = kInf;
  bool min_exclusive = false;
  bool max_exclusive = false;

  bool contains(double v) const {
    const bool lo = min_exclusive ? v > min : v >= min;
    const bool hi = max_exclusive ? v < max : v <= max;
    return lo && hi;
  }
  std::string text() const {
    const auto bound = [](double b) {
      return std::isinf(b) ? std::string(b < 0 ? "-inf" : "inf") : fmt::format("{}", b);
    };
    return fmt::format("{}{}, {}{}", min_exclusive || std::isinf(min) ? "(" : "[", bound(min),
                       bound(max), max_exclusive || std::isinf(max) ? ")" : "]");
  }
};

constexpr Range kAny{};
constexpr Range kPositive{0.0, kInf, true, false};
constexpr Range kNonNegative{0.0, kInf, false, false};

std::string join(std::span<const std::string_view> items, std::string_view sep = ", ") {
  std::string out;
  for (std::size_t i = 0; i < items.size(); ++i) {
    if (i) out += sep;
    out += items[i];
  }
  return out;
}

std::string unit_suffix(std::string_view unit) {
  return unit.empty() ? std::string() : fmt::format(" [{}]", unit);
}

// Formats "FILE:LINE: " (or "FILE: " when the line is unknown) and throws.
class Reporter {
 public:
  explicit Reporter(std::string source) : source_(std::move(source)) {}
  const std::string& source() const { return source_; }

  std::string where(const toml::node* at) const {
    if (at != nullptr && at->source().begin.line > 0) {
      return fmt::format("{}:{}: ", source_, at->source().begin.line);
    }
    return source_ + ": ";
  }
  [[noreturn]] void fail(const toml::node* at, std::string_view what) const {
    throw ScenarioError(where(at) + std::string(what));
  }
  [[noreturn]] void fail_at_line(std::size_t line, std::string_view what) const {
    if (line == 0) throw ScenarioError(fmt::format("{}: {}", source_, what));
    throw ScenarioError(fmt::format("{}:{}: {}", source_, line, what));
  }

 private:
  std::string source_;
};

// One table of the scenario (possibly absent) and typed access to its keys.
class Section {
 public:
  Section(const Reporter& rep, const toml::table* table, std::string prefix)
      : rep_(rep), table_(table), prefix_(std::move(prefix)) {}

  const toml::table* table() const { return table_; }
  const std::string& prefix() const { return prefix_; }
  std::string name(std::string_view key) const { return fmt::format("{}.{}", prefix_, key); }
  const toml::node* find(std::string_view key) const {
    return table_ == nullptr ? nullptr : table_->get(key);
  }
  [[noreturn]] void fail(const toml::node* at, std::string_view what) const {
    rep_.fail(at != nullptr ? at : table_, what);
  }

  // Rejects the first (by line) key not in `allowed`. `context` follows the key in the message.
  void check_keys(std::span<const std::string_view> allowed, std::string_view context = "") const {
    if (table_ == nullptr) return;
    std::size_t best_line = std::numeric_limits<std::size_t>::max();
    std::string best_key;
    for (auto&& [k, v] : *table_) {
      if (std::find(allowed.begin(), allowed.end(), k.str()) != allowed.end()) continue;
      std::size_t line = k.source().begin.line;
      if (line == 0) line = v.source().begin.line;
      if (best_key.empty() || line < best_line) {
        best_line = line;
        best_key = std::string(k.str());
      }
    }
    if (!best_key.empty()) {
      rep_.fail_at_line(best_line == std::numeric_limits<std::size_t>::max() ? 0 : best_line,
                        fmt::format("unknown key '{}'{}; allowed keys: {}", name(best_key), context,
                                    join(allowed)));
    }
  }

  [[noreturn]] void required(std::string_view key, std::string_view context = "") const {
    fail(nullptr, fmt::format("{} is required{}", name(key), context));
  }

  // The value of `key` as written, or "(unset)".
  std::string value_text(std::string_view key) const {
    const toml::node* n = find(key);
    return n == nullptr ? std::string("(unset)") : render(*n);
  }

  std::optional<double> number(std::string_view key, Range range = kAny,
                               std::string_view unit = "") const {
    const toml::node* n = find(key);
    if (n == nullptr) return std::nullopt;
    const double v = to_number(*n, name(key));
    if (!range.contains(v)) {
      fail(n, fmt::format("{} = {}{} is out of range; allowed: {}", name(key), render(*n),
                          unit_suffix(unit), range.text()));
    }
    return v;
  }
  double number_or(std::string_view key, double fallback, Range range = kAny,
                   std::string_view unit = "") const {
    return number(key, range, unit).value_or(fallback);
  }
  double required_number(std::string_view key, Range range = kAny, std::string_view unit = "",
                         std::string_view context = "") const {
    const auto v = number(key, range, unit);
    if (!v) required(key, context);
    return *v;
  }

  std::optional<long long> integer(std::string_view key, long long min, long long max) const {
    const toml::node* n = find(key);
    if (n == nullptr) return std::nullopt;
    const auto* i = n->as_integer();
    if (i == nullptr) fail(n, fmt::format("{} = {}: expected an integer", name(key), render(*n)));
    const long long v = i->get();
    if (v < min || v > max) {
      fail(n,
           fmt::format("{} = {} is out of range; allowed: integer {}..{}", name(key), v, min, max));
    }
    return v;
  }

  std::optional<bool> boolean(std::string_view key) const {
    const toml::node* n = find(key);
    if (n == nullptr) return std::nullopt;
    const auto* b = n->as_boolean();
    if (b == nullptr) {
      fail(n, fmt::format("{} = {}: expected a boolean (true or false)", name(key), render(*n)));
    }
    return b->get();
  }

  std::optional<std::string> string(std::string_view key) const {
    const toml::node* n = find(key);
    if (n == nullptr) return std::nullopt;
    const auto* s = n->as_string();
    if (s == nullptr) fail(n, fmt::format("{} = {}: expected a string", name(key), render(*n)));
    return s->get();
  }

  // An array of finite numbers; `size` < 0 accepts any length. `size_note` explains the size.
  std::optional<Eigen::VectorXd> vector(std::string_view key, int size = -1,
                                        std::string_view size_note = "") const {
    const toml::node* n = find(key);
    if (n == nullptr) return std::nullopt;
    const auto* a = n->as_array();
    if (a == nullptr) {
      fail(n, fmt::format("{} = {}: expected an array of numbers", name(key), render(*n)));
    }
    if (size >= 0 && static_cast<int>(a->size()) != size) {
      fail(n, fmt::format("{} = {}: found {} entries; required: {}{}", name(key), render(*n),
                          a->size(), size, size_note));
    }
    Eigen::VectorXd out(static_cast<Eigen::Index>(a->size()));
    for (std::size_t i = 0; i < a->size(); ++i) {
      out(static_cast<Eigen::Index>(i)) =
          to_number(*a->get(i), fmt::format("{}[{}]", name(key), i));
    }
    return out;
  }

 private:
  double to_number(const toml::node& n, const std::string& full_name) const {
    double v = 0.0;
    if (const auto* i = n.as_integer()) {
      v = static_cast<double>(i->get());
    } else if (const auto* f = n.as_floating_point()) {
      v = f->get();
    } else {
      fail(&n, fmt::format("{} = {}: expected a number", full_name, render(n)));
    }
    if (!std::isfinite(v)) {
      fail(&n, fmt::format("{} = {}: expected a finite number", full_name, render(n)));
    }
    return v;
  }

  const Reporter& rep_;
  const toml::table* table_;
  std::string prefix_;
};

// A top-level section, which must be a table if present.
const toml::table* section_table(const Reporter& rep, const toml::table& root,
                                 std::string_view key) {
  const toml::node* n = root.get(key);
  if (n == nullptr) return nullptr;
  const auto* t = n->as_table();
  if (t == nullptr) {
    rep.fail(n, fmt::format("{} = {}: expected a table ([{}])", key, render(*n), key));
  }
  return t;
}

constexpr std::string_view kSections[] = {"plant",      "initial",    "input",   "simulation",
                                          "output",     "trajectory", "controller", "sensing",
                                          "actuator"};

void check_top_level(const Reporter& rep, const toml::table& root) {
  const toml::node* first = nullptr;
  std::string first_key;
  for (auto&& [k, v] : root) {
    const std::string_view key = k.str();
    if (key == "description" ||
        std::find(std::begin(kSections), std::end(kSections), key) != std::end(kSections)) {
      continue;
    }
    if (first == nullptr || v.source().begin.line < first->source().begin.line) {
      first = &v;
      first_key = std::string(key);
    }
  }
  if (first == nullptr) return;
  const std::string sections =
      "[plant], [initial], [input], [simulation], [output], [trajectory], [controller], [sensing], "
      "[actuator]";
  if (first->is_table()) {
    rep.fail(first,
             fmt::format("unknown section '[{}]'; allowed sections: {}", first_key, sections));
  }
  rep.fail(first, fmt::format("unknown key '{}'; allowed top-level keys: description, and the "
                              "sections {}",
                              first_key, sections));
}

// ---------------------------------------------------------------------------------------------
// [plant]

void read_plant(const Reporter& rep, const toml::table* table, CraneParams& p) {
  const Section s(rep, table, "plant");
  std::vector<std::string_view> allowed;
  for (const ScalarField& f : plant_scalar_fields()) allowed.push_back(f.key);
  for (std::string_view k :
       {"modes", "basis", "cable_damping", "cable_damping_ratio", "cable_damping_length",
        "allow_indefinite_damping"}) {
    allowed.push_back(k);
  }
  s.check_keys(allowed);

  // Ranges of the scalars are checked by CraneParams::validate() below (one field table).
  for (const ScalarField& f : plant_scalar_fields()) {
    if (const auto v = s.number(f.key)) p.*f.member = *v;
  }
  if (const auto m = s.integer("modes", 0, kMaxModes)) p.modes = static_cast<int>(*m);
  if (const auto name = s.string("basis")) {
    try {
      p.basis = parse_ritz_basis_kind(*name);
    } catch (const std::invalid_argument& e) {
      s.fail(s.find("basis"), e.what());
    }
  }
  if (const auto z = s.number("cable_damping_ratio", Range{0.0, 1.0, false, true})) {
    p.cable_damping_ratio = *z;
  }
  if (const auto dl = s.number("cable_damping_length", Range{0.0, 1e300, true, false})) {
    p.cable_damping_length = *dl;
  }
  if (const auto b = s.boolean("allow_indefinite_damping")) p.allow_indefinite_damping = *b;

  if (const toml::node* n = s.find("cable_damping")) {
    const int nm = p.modes;
    const std::string shape = fmt::format(
        "plant.cable_damping must be an array of {0} arrays of {0} numbers (plant.modes = {0})",
        nm);
    const auto* rows = n->as_array();
    if (rows == nullptr) s.fail(n, fmt::format("{}; found {}", shape, render(*n)));
    if (static_cast<int>(rows->size()) != nm) {
      s.fail(n, fmt::format("{}; found {} rows: plant.cable_damping = {}", shape, rows->size(),
                            render(*n)));
    }
    p.cable_damping.resize(nm, nm);
    for (int i = 0; i < nm; ++i) {
      const toml::node& row_node = *rows->get(static_cast<std::size_t>(i));
      const auto* row = row_node.as_array();
      if (row == nullptr || static_cast<int>(row->size()) != nm) {
        s.fail(&row_node, fmt::format("{}; found row {} = {}", shape, i, render(row_node)));
      }
      for (int j = 0; j < nm; ++j) {
        const toml::node& e = *row->get(static_cast<std::size_t>(j));
        double v = 0.0;
        if (const auto* vi = e.as_integer()) {
          v = static_cast<double>(vi->get());
        } else if (const auto* vf = e.as_floating_point()) {
          v = vf->get();
        } else {
          s.fail(&e, fmt::format("plant.cable_damping[{}][{}] = {}: expected a number", i, j,
                                 render(e)));
        }
        if (!std::isfinite(v)) {
          s.fail(&e, fmt::format("plant.cable_damping[{}][{}] = {}: expected a finite number", i, j,
                                 render(e)));
        }
        p.cable_damping(i, j) = v;
      }
    }
  }

  try {
    p.validate();
  } catch (const std::invalid_argument& e) {
    // The message starts with "plant.<key>": point at that key's line when the file has it.
    const std::string_view msg = e.what();
    const toml::node* at = nullptr;
    constexpr std::string_view kPrefix = "plant.";
    if (msg.starts_with(kPrefix)) {
      const std::size_t end =
          msg.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_", kPrefix.size());
      at = s.find(msg.substr(kPrefix.size(), end == std::string_view::npos ? std::string_view::npos
                                                                           : end - kPrefix.size()));
    }
    if (at == nullptr) throw ScenarioError(fmt::format("{}: {}", rep.source(), msg));
    rep.fail(at, msg);
  }
}

// ---------------------------------------------------------------------------------------------
// [initial]

std::string dof_note(int modes) {
  return fmt::format(" (3 + plant.modes, plant.modes = {})", modes);
}

// Range of validity of a configuration: phi >= 0, l = L - r phi > 0, |theta| < pi/2. Returns an
// empty string when valid, else "<name> = <value> rad is out of range; allowed: ...".
std::string configuration_problem(const CraneParams& p, double phi, double theta,
                                  std::string_view phi_name, std::string_view theta_name) {
  const double phi_max = p.nominal_length / p.winch_radius;
  const double l = p.nominal_length - p.winch_radius * phi;
  if (!(phi >= 0.0) || !(l > 0.0)) {
    return fmt::format(
        "{} = {} rad is out of range; allowed: [0, L/r) = [0, {}) ({})", phi_name, phi, phi_max,
        phi < 0.0 ? "phi < 0 would pay out more than the nominal length L"
                  : fmt::format("the hoist length l = L - r phi = {} m must be positive", l));
  }
  if (!(std::abs(theta) < std::numbers::pi / 2)) {
    return fmt::format("{} = {} rad is out of range; allowed: |theta| < pi/2", theta_name, theta);
  }
  return {};
}

void read_initial(const Reporter& rep, const toml::table* table, const CraneParams& p,
                  InitialCondition& ic) {
  const Section s(rep, table, "initial");
  const int dof = 3 + p.modes;
  const std::string note = dof_note(p.modes);

  std::string type = "hanging_equilibrium";
  if (const auto t = s.string("type")) type = *t;
  if (type == "hanging_equilibrium") {
    constexpr std::string_view kAllowed[] = {"type", "phi", "q_offset", "qdot"};
    s.check_keys(kAllowed, " for initial.type = \"hanging_equilibrium\"");
    ic.kind = InitialCondition::Kind::kHangingEquilibrium;
    ic.phi = s.number_or("phi", 0.0, kAny, "rad");
    if (const std::string why = configuration_problem(p, ic.phi, 0.0, "initial.phi", "");
        !why.empty()) {
      s.fail(s.find("phi"), why);
    }
    ic.q = s.vector("q_offset", dof, note).value_or(Eigen::VectorXd::Zero(dof));
    if (const std::string why = configuration_problem(
            p, ic.phi + ic.q(coord::kPhi), ic.q(coord::kTheta), "phi + q_offset[1]", "q_offset[2]");
        !why.empty()) {
      s.fail(s.find("q_offset"),
             fmt::format("initial.q_offset = {}: {}", s.value_text("q_offset"), why));
    }
  } else if (type == "state") {
    constexpr std::string_view kAllowed[] = {"type", "q", "qdot"};
    s.check_keys(kAllowed, " for initial.type = \"state\"");
    ic.kind = InitialCondition::Kind::kState;
    ic.phi = 0.0;
    const auto q = s.vector("q", dof, note);
    if (!q) s.required("q", " for initial.type = \"state\"");
    ic.q = *q;
    if (const std::string why =
            configuration_problem(p, ic.q(coord::kPhi), ic.q(coord::kTheta), "q[1]", "q[2]");
        !why.empty()) {
      s.fail(s.find("q"), fmt::format("initial.q = {}: {}", s.value_text("q"), why));
    }
  } else if (type == "trajectory_start") {
    constexpr std::string_view kAllowed[] = {"type", "q_offset", "qdot"};
    s.check_keys(kAllowed, " for initial.type = \"trajectory_start\"");
    ic.kind = InitialCondition::Kind::kTrajectoryStart;
    ic.q = s.vector("q_offset", dof, note).value_or(Eigen::VectorXd::Zero(dof));
  } else {
    s.fail(s.find("type"), fmt::format("initial.type = {}: allowed: \"hanging_equilibrium\", "
                                       "\"state\", \"trajectory_start\"",
                                       s.value_text("type")));
  }
  ic.qdot = s.vector("qdot", dof, note).value_or(Eigen::VectorXd::Zero(dof));
}

// ---------------------------------------------------------------------------------------------
// [input]

SignalTerm read_term(const Reporter& rep, const toml::table& table, const std::string& prefix,
                     bool is_tau) {
  const Section s(rep, &table, prefix);
  const std::string_view unit = is_tau ? "N m" : "N";
  const std::string types = is_tau ? "\"constant\", \"step\", \"sine\", \"table\", \"holding\""
                                   : "\"constant\", \"step\", \"sine\", \"table\"";
  const auto type = s.string("type");
  if (!type) s.required("type", fmt::format("; allowed: {}", types));
  const std::string context = fmt::format(" for {}.type = {}", prefix, quote_string(*type));

  SignalTerm term;
  if (*type == "constant") {
    constexpr std::string_view kAllowed[] = {"type", "value"};
    s.check_keys(kAllowed, context);
    term.kind = SignalTerm::Kind::kConstant;
    term.value = s.required_number("value", kAny, unit, context);
  } else if (*type == "step") {
    constexpr std::string_view kAllowed[] = {"type", "before", "after", "time"};
    s.check_keys(kAllowed, context);
    term.kind = SignalTerm::Kind::kStep;
    term.before = s.number_or("before", 0.0, kAny, unit);
    term.after = s.required_number("after", kAny, unit, context);
    term.time = s.required_number("time", kNonNegative, "s", context);
  } else if (*type == "sine") {
    constexpr std::string_view kAllowed[] = {"type", "amplitude", "frequency", "phase", "offset"};
    s.check_keys(kAllowed, context);
    term.kind = SignalTerm::Kind::kSine;
    term.amplitude = s.required_number("amplitude", kAny, unit, context);
    term.frequency = s.required_number("frequency", kNonNegative, "Hz", context);
    term.phase = s.number_or("phase", 0.0, kAny, "rad");
    term.offset = s.number_or("offset", 0.0, kAny, unit);
  } else if (*type == "table") {
    constexpr std::string_view kAllowed[] = {"type", "times", "values"};
    s.check_keys(kAllowed, context);
    term.kind = SignalTerm::Kind::kTable;
    const auto times = s.vector("times");
    if (!times) s.required("times", context);
    if (times->size() == 0) {
      s.fail(s.find("times"), fmt::format("{} = []: expected at least one entry", s.name("times")));
    }
    for (Eigen::Index i = 1; i < times->size(); ++i) {
      if (!((*times)(i) > (*times)(i - 1))) {
        s.fail(s.find("times"),
               fmt::format("{} = {}: entry {} ({}) is not greater than entry {} ({}); allowed: "
                           "strictly increasing times [s]",
                           s.name("times"), s.value_text("times"), i, (*times)(i), i - 1,
                           (*times)(i - 1)));
      }
    }
    const auto values = s.vector("values", static_cast<int>(times->size()),
                                 fmt::format(" (the length of {})", s.name("times")));
    if (!values) s.required("values", context);
    term.times.assign(times->begin(), times->end());
    term.values.assign(values->begin(), values->end());
  } else if (*type == "holding" && is_tau) {
    constexpr std::string_view kAllowed[] = {"type", "scale"};
    s.check_keys(kAllowed, context);
    term.kind = SignalTerm::Kind::kHolding;
    term.scale = s.number_or("scale", 1.0);
  } else {
    const toml::node* n = s.find("type");
    s.fail(n, fmt::format(
                  "{}.type = {}: allowed: {}{}", prefix, render(*n), types,
                  *type == "holding" ? " (the holding torque applies to input.tau only)" : ""));
  }
  return term;
}

void read_input(const Reporter& rep, const toml::table* table, OpenLoopInput& input) {
  const Section s(rep, table, "input");
  constexpr std::string_view kAllowed[] = {"f", "tau"};
  s.check_keys(kAllowed);
  for (const bool is_tau : {false, true}) {
    const std::string_view key = is_tau ? "tau" : "f";
    Signal& signal = is_tau ? input.tau : input.f;
    signal.terms.clear();
    const toml::node* n = s.find(key);
    if (n == nullptr) continue;
    const std::string name = s.name(key);
    if (const auto* t = n->as_table()) {
      signal.terms.push_back(read_term(rep, *t, name, is_tau));
    } else if (const auto* a = n->as_array()) {
      for (std::size_t i = 0; i < a->size(); ++i) {
        const toml::node& e = *a->get(i);
        const std::string term_name = fmt::format("{}[{}]", name, i);
        const auto* et = e.as_table();
        if (et == nullptr) {
          rep.fail(&e,
                   fmt::format("{} = {}: expected a table (a signal term)", term_name, render(e)));
        }
        signal.terms.push_back(read_term(rep, *et, term_name, is_tau));
      }
    } else {
      rep.fail(n, fmt::format("{} = {}: expected a table (one term) or an array of tables "
                              "(terms that are summed)",
                              name, render(*n)));
    }
  }
}

// ---------------------------------------------------------------------------------------------
// [simulation], [output]

// Returns whether the duration was given (only a simulation needs it).
bool read_simulation(const Reporter& rep, const toml::table* table, const CraneParams& p,
                     SimulationOptions& sim) {
  const Section s(rep, table, "simulation");
  constexpr std::string_view kAllowed[] = {
      "duration",        "integrator",       "rtol",         "atol",
      "fixed_step",      "initial_step",     "max_step",     "max_steps",
      "cvode_max_order", "cvode_stability_limit_detection", "quadrature_error_control",
      "radau5_patient_newton", "radau5_jacobian_reuse", "min_hoist_length", "slack_tension"};
  s.check_keys(kAllowed);
  const std::optional<double> duration = s.number("duration", kPositive, "s");
  if (duration) sim.duration = *duration;
  if (const auto name = s.string("integrator")) {
    try {
      sim.integrator = parse_integrator_kind(*name);
    } catch (const std::invalid_argument& e) {
      s.fail(s.find("integrator"),
             fmt::format("simulation.integrator = {}: {}", quote_string(*name), e.what()));
    }
  }
  IntegratorOptions& o = sim.integrator_options;
  o.rtol = s.number_or("rtol", o.rtol, Range{0.0, 1.0, true, true});
  o.atol = s.number_or("atol", o.atol, kPositive);
  o.fixed_step = s.number_or("fixed_step", o.fixed_step, kPositive, "s");
  o.initial_step = s.number_or("initial_step", o.initial_step, kNonNegative, "s");
  o.max_step = s.number_or("max_step", o.max_step, kNonNegative, "s");
  if (const auto v = s.integer("max_steps", 1, std::numeric_limits<long>::max())) {
    o.max_steps = static_cast<long>(*v);
  }
  if (const auto v = s.integer("cvode_max_order", 1, 5)) o.cvode_max_order = static_cast<int>(*v);
  // Default: on exactly when there are axial modes (the lightly damped modes it guards against).
  o.cvode_stability_limit_detection =
      s.boolean("cvode_stability_limit_detection").value_or(p.modes > 0);
  o.quadrature_error_control =
      s.boolean("quadrature_error_control").value_or(o.quadrature_error_control);
  o.radau5_patient_newton = s.boolean("radau5_patient_newton").value_or(o.radau5_patient_newton);
  o.radau5_jacobian_reuse = s.number_or("radau5_jacobian_reuse", o.radau5_jacobian_reuse,
                                        Range{0.0, 1.0, false, true});
  sim.min_hoist_length = s.number_or("min_hoist_length", sim.min_hoist_length,
                                     Range{0.0, p.nominal_length, true, true}, "m");
  sim.slack_tension = s.number_or("slack_tension", sim.slack_tension, kNonNegative, "N");
  return duration.has_value();
}

void read_output(const Reporter& rep, const toml::table* table, const std::string& name,
                 SimulationOptions& sim, OutputOptions& out) {
  const Section s(rep, table, "output");
  constexpr std::string_view kAllowed[] = {"interval", "directory"};
  s.check_keys(kAllowed);
  sim.output_interval = s.number_or("interval", sim.output_interval, kPositive, "s");
  out.directory = "out/" + name;
  if (const auto dir = s.string("directory")) {
    if (dir->empty()) {
      s.fail(s.find("directory"), "output.directory = \"\": expected a non-empty path");
    }
    out.directory = *dir;
  }
}

// ---------------------------------------------------------------------------------------------
// [trajectory], [controller], [sensing], [actuator]

// An n x n matrix given as n numbers (the diagonal) or n arrays of n numbers; a bare number is
// that multiple of the identity when allow_scalar.
std::optional<Eigen::MatrixXd> read_matrix(const Section& s, std::string_view key, int n,
                                           bool allow_scalar) {
  const toml::node* node = s.find(key);
  if (node == nullptr) return std::nullopt;
  const std::string shape = fmt::format(
      "{} must be {}an array of {} numbers (the diagonal) or of {} arrays of {} numbers", s.name(key),
      allow_scalar ? "a number (times the identity), " : "", n, n, n);
  auto number = [&](const toml::node& e, const std::string& where) {
    double v = 0.0;
    if (const auto* i = e.as_integer()) {
      v = static_cast<double>(i->get());
    } else if (const auto* f = e.as_floating_point()) {
      v = f->get();
    } else {
      s.fail(&e, fmt::format("{} = {}: expected a number", where, render(e)));
    }
    if (!std::isfinite(v)) s.fail(&e, fmt::format("{} = {}: expected a finite number", where, render(e)));
    return v;
  };
  if (node->is_number()) {
    if (!allow_scalar) s.fail(node, fmt::format("{}; found {} = {}", shape, s.name(key), render(*node)));
    return Eigen::MatrixXd(number(*node, s.name(key)) * Eigen::MatrixXd::Identity(n, n));
  }
  const auto* a = node->as_array();
  if (a == nullptr || static_cast<int>(a->size()) != n)
    s.fail(node, fmt::format("{}; found {} = {}", shape, s.name(key), render(*node)));
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(n, n);
  if (a->get(0)->is_array()) {
    for (int i = 0; i < n; ++i) {
      const toml::node& rn = *a->get(static_cast<std::size_t>(i));
      const auto* row = rn.as_array();
      if (row == nullptr || static_cast<int>(row->size()) != n)
        s.fail(&rn, fmt::format("{}; found row {} = {}", shape, i, render(rn)));
      for (int j = 0; j < n; ++j)
        m(i, j) = number(*row->get(static_cast<std::size_t>(j)), fmt::format("{}[{}][{}]", s.name(key), i, j));
    }
  } else {
    for (int i = 0; i < n; ++i)
      m(i, i) = number(*a->get(static_cast<std::size_t>(i)), fmt::format("{}[{}]", s.name(key), i));
  }
  return m;
}

// Symmetric and positive definite (or semidefinite), else an error naming the key.
void require_definite(const Section& s, std::string_view key, const Eigen::MatrixXd& m,
                      bool semidefinite_ok) {
  const double asym = (m - m.transpose()).cwiseAbs().maxCoeff();
  if (asym > 1e-12 * std::max(1.0, m.cwiseAbs().maxCoeff()))
    s.fail(s.find(key), fmt::format("{} = {} is not symmetric; allowed: a symmetric positive {}definite "
                                    "matrix",
                                    s.name(key), s.value_text(key), semidefinite_ok ? "semi" : ""));
  const double lmin = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(m).eigenvalues().minCoeff();
  if (semidefinite_ok ? lmin < 0.0 : !(lmin > 0.0))
    s.fail(s.find(key), fmt::format("{} = {} has smallest eigenvalue {:.6g}; allowed: a symmetric "
                                    "positive {}definite matrix",
                                    s.name(key), s.value_text(key), lmin,
                                    semidefinite_ok ? "semi" : ""));
}

void read_trajectory(const Reporter& rep, const toml::table* table, const CraneParams& plant,
                     Scenario& sc) {
  const Section s(rep, table, "trajectory");
  constexpr std::string_view kAllowed[] = {"table", "stretch"};
  s.check_keys(kAllowed);
  const toml::node* n = s.find("table");
  if (n == nullptr) s.required("table", " (rows [t_start, t_end, rho_i_x, rho_i_y, rho_f_x, rho_f_y])");
  const auto* rows = n->as_array();
  const std::string shape =
      "trajectory.table must be an array of rows [t_start, t_end, rho_i_x, rho_i_y, rho_f_x, "
      "rho_f_y] ([s, s, m, m, m, m])";
  if (rows == nullptr || rows->empty()) s.fail(n, fmt::format("{}; found {}", shape, render(*n)));
  sc.trajectory.clear();
  for (std::size_t i = 0; i < rows->size(); ++i) {
    const toml::node& rn = *rows->get(i);
    const auto* row = rn.as_array();
    if (row == nullptr || row->size() != 6)
      s.fail(&rn, fmt::format("{}; found row {} = {}", shape, i + 1, render(rn)));
    double v[6];
    for (std::size_t j = 0; j < 6; ++j) {
      const toml::node& e = *row->get(j);
      if (const auto* vi = e.as_integer()) v[j] = static_cast<double>(vi->get());
      else if (const auto* vf = e.as_floating_point()) v[j] = vf->get();
      else s.fail(&e, fmt::format("trajectory.table row {} entry {} = {}: expected a number", i + 1, j + 1, render(e)));
    }
    sc.trajectory.push_back({v[0], v[1], {v[2], v[3]}, {v[4], v[5]}});
  }
  try {
    sc.loop.reference.emplace(sc.trajectory);
  } catch (const TrajectoryError& e) {
    s.fail(n, fmt::format("trajectory.table: {}", e.what()));
  }
  sc.stretch = plant.modes > 0 ? StretchModel::kStatic : StretchModel::kNone;
  if (const auto st = s.string("stretch")) {
    if (*st == "none") sc.stretch = StretchModel::kNone;
    else if (*st == "static") sc.stretch = StretchModel::kStatic;
    else s.fail(s.find("stretch"), fmt::format("trajectory.stretch = {}: allowed: \"none\" (rigid cable), "
                                               "\"static\" (the static stretch of the hanging cable)",
                                               s.value_text("stretch")));
  }
}

constexpr std::string_view kLaws[] = {"mu_tip",     "pd1",           "pd2",      "pd3",     "asmc_qa",
                                      "asmc_rho_a", "asmc_boundary", "asmc_5_1", "asmc_5_2"};

void read_controller(const Reporter& rep, const toml::table* table, Scenario& sc) {
  const Section s(rep, table, "controller");
  const auto law = s.string("law");
  if (!law) s.required("law", fmt::format("; allowed: {}", join(kLaws)));
  if (std::find(std::begin(kLaws), std::end(kLaws), *law) == std::end(kLaws))
    s.fail(s.find("law"), fmt::format("controller.law = {}: unknown controller; allowed: {}",
                                      s.value_text("law"), join(kLaws)));
  ControllerSpec& c = sc.controller;
  c.law = *law;
  const bool mu_tip = c.law == "mu_tip";
  const bool pd = c.law.starts_with("pd");
  const bool asmc = c.law.starts_with("asmc");
  std::vector<std::string_view> allowed = {"law", "mode", "sample_rate", "design", "lambda", "kd"};
  if (mu_tip) allowed.insert(allowed.end(), {"mu", "jacobian"});
  if (asmc) allowed.insert(allowed.end(), {"alpha", "gamma", "initial_estimate"});
  if (asmc && c.law != "asmc_5_1" && c.law != "asmc_5_2")
    allowed.insert(allowed.end(), {"delta_theta", "delta_phi", "delta_rate"});
  if (c.law == "asmc_boundary") allowed.push_back("epsilon");
  if (c.law == "asmc_5_1") std::erase(allowed, std::string_view("gamma")), std::erase(allowed, std::string_view("initial_estimate"));
  s.check_keys(allowed, fmt::format(" for controller.law = {}", quote_string(c.law)));

  if (const auto mode = s.string("mode")) {
    if (*mode == "continuous") sc.loop.mode = ControlMode::kContinuous;
    else if (*mode == "sampled") sc.loop.mode = ControlMode::kSampled;
    else s.fail(s.find("mode"), fmt::format("controller.mode = {}: allowed: \"continuous\", \"sampled\"",
                                            s.value_text("mode")));
  }
  if (const auto rate = s.number("sample_rate", kPositive, "Hz")) {
    if (sc.loop.mode != ControlMode::kSampled)
      s.fail(s.find("sample_rate"), "controller.sample_rate is only used with controller.mode = \"sampled\"");
    sc.loop.sample_period = 1.0 / *rate;
  } else if (sc.loop.mode == ControlMode::kSampled) {
    s.required("sample_rate", " [Hz] for controller.mode = \"sampled\"");
  }

  // The design model: the plant, with overrides.
  c.design = sc.plant;
  if (const toml::node* dn = s.find("design")) {
    const auto* dt = dn->as_table();
    if (dt == nullptr) s.fail(dn, fmt::format("controller.design = {}: expected a table of plant keys", render(*dn)));
    const Section ds(rep, dt, "controller.design");
    std::vector<std::string_view> keys;
    for (const ScalarField& f : plant_scalar_fields()) keys.push_back(f.key);
    ds.check_keys(keys);
    for (const ScalarField& f : plant_scalar_fields())
      if (const auto v = ds.number(f.key)) c.design.*f.member = *v;
    try {
      c.design.validate();
    } catch (const std::invalid_argument& e) {
      ds.fail(nullptr, fmt::format("controller.design: {}", e.what()));
    }
  }

  auto gain2 = [&](std::string_view key, Eigen::Matrix2d& target) {
    if (const auto m = read_matrix(s, key, 2, false)) {
      require_definite(s, key, *m, false);
      target = *m;
    }
  };
  if (mu_tip) {
    MuTipConfig& m = c.mu_tip;
    m.mu = s.number_or("mu", m.mu, Range{0.0, 1.0, false, true});
    gain2("lambda", m.lambda);
    gain2("kd", m.kd);
    if (const auto j = s.string("jacobian")) {
      if (*j == "consistent") m.jacobian = FlexJacobianForm::kConsistent;
      else if (*j == "printed") m.jacobian = FlexJacobianForm::kPrinted;
      else s.fail(s.find("jacobian"), fmt::format("controller.jacobian = {}: allowed: \"consistent\", \"printed\"",
                                                  s.value_text("jacobian")));
    }
  } else if (pd) {
    PdConfig& m = c.pd;
    m.feedforward = c.law == "pd1" ? PdFeedforward::kReference
                    : c.law == "pd2" ? PdFeedforward::kDesired : PdFeedforward::kGravity;
    gain2("lambda", m.lambda);
    gain2("kd", m.kd);
  } else {
    SlidingModeConfig& m = c.sliding;
    m.coordinates = c.law == "asmc_rho_a" ? SlidingCoordinates::kRhoA : SlidingCoordinates::kQa;
    m.feedforward = c.law == "asmc_5_1" ? SlidingFeedforward::kNone
                    : c.law == "asmc_5_2" ? SlidingFeedforward::kGravity : SlidingFeedforward::kFull;
    if (c.law == "asmc_5_2") {
      m.gamma.setZero();
      m.gamma(10, 10) = m.gamma(11, 11) = 10.0;
    }
    if (const auto l = read_matrix(s, "lambda", 2, false)) {
      if (((*l) - Eigen::Matrix2d(l->diagonal().asDiagonal())).cwiseAbs().maxCoeff() != 0.0 ||
          !(l->diagonal().minCoeff() > 0.0))
        s.fail(s.find("lambda"), fmt::format("controller.lambda = {}: the sliding surface needs lambda = "
                                             "diag(lambda_1, lambda_2) with both > 0",
                                             s.value_text("lambda")));
      m.lambda = l->diagonal();
    }
    m.alpha = s.number_or("alpha", m.alpha, kAny, "m/(s rad)");
    gain2("kd", m.kd);
    if (const auto g = read_matrix(s, "gamma", 12, true)) {
      require_definite(s, "gamma", *g, c.law == "asmc_5_2");
      m.gamma = *g;
    }
    if (c.law == "asmc_boundary") {
      m.epsilon = s.required_number("epsilon", kPositive, "", " for controller.law = \"asmc_boundary\"");
    }
    if (const auto ie = s.string("initial_estimate")) {
      if (*ie == "nominal") m.initial_estimate = AdaptiveInit::kNominal;
      else if (*ie == "zero") m.initial_estimate = AdaptiveInit::kZero;
      else s.fail(s.find("initial_estimate"), fmt::format("controller.initial_estimate = {}: allowed: \"nominal\", \"zero\"",
                                                          s.value_text("initial_estimate")));
    }
    if (const auto v = s.number("delta_theta", kNonNegative)) m.delta_theta = *v;
    if (const auto v = s.number("delta_phi", kNonNegative)) m.delta_phi = *v;
    if (const auto dr = s.string("delta_rate")) {
      if (*dr == "absolute") m.delta_rate = DeltaRate::kAbsolute;
      else if (*dr == "signed") m.delta_rate = DeltaRate::kSigned;
      else s.fail(s.find("delta_rate"), fmt::format("controller.delta_rate = {}: allowed: \"absolute\" "
                                                    "(|thetadot|, |phidot|), \"signed\" (as printed in (4.13))",
                                                    s.value_text("delta_rate")));
    }
  }
}

void read_sensing(const Reporter& rep, const toml::table* table, ClosedLoopOptions& loop) {
  const Section s(rep, table, "sensing");
  constexpr std::string_view kAllowed[] = {"kind", "resolution", "noise_std", "position_cutoff_hz",
                                           "rate_cutoff_hz", "seed"};
  s.check_keys(kAllowed);
  SensingOptions& o = loop.sensing;
  if (const auto k = s.string("kind")) {
    if (*k == "ideal") o.kind = SensingOptions::Kind::kIdeal;
    else if (*k == "rig") o.kind = SensingOptions::Kind::kRig;
    else s.fail(s.find("kind"), fmt::format("sensing.kind = {}: allowed: \"ideal\", \"rig\"", s.value_text("kind")));
  }
  const bool rig = o.kind == SensingOptions::Kind::kRig;
  if (!rig && (s.find("resolution") || s.find("noise_std") || s.find("position_cutoff_hz") ||
               s.find("rate_cutoff_hz") || s.find("seed")))
    s.fail(table, "sensing: resolution, noise_std, cutoffs and seed need sensing.kind = \"rig\"");
  const std::string note = " (x_a [m], phi [rad], theta [rad])";
  auto nonneg3 = [&](std::string_view key, Eigen::Vector3d& target) {
    if (const auto v = s.vector(key, 3, note)) {
      if (v->minCoeff() < 0.0)
        s.fail(s.find(key), fmt::format("{} = {}: entries must be >= 0", s.name(key), s.value_text(key)));
      target = *v;
    }
  };
  nonneg3("resolution", o.resolution);
  nonneg3("noise_std", o.noise_std);
  o.position_cutoff_hz = s.number_or("position_cutoff_hz", o.position_cutoff_hz, kNonNegative, "Hz");
  o.rate_cutoff_hz = s.number_or("rate_cutoff_hz", o.rate_cutoff_hz, kPositive, "Hz");
  if (const auto seed = s.integer("seed", 0, std::numeric_limits<unsigned>::max())) o.seed = static_cast<unsigned>(*seed);
  if (rig && loop.mode != ControlMode::kSampled)
    s.fail(table, "sensing.kind = \"rig\" needs controller.mode = \"sampled\" (a rig samples its encoders)");
  if (rig) {
    const double nyquist = 0.5 / loop.sample_period;
    for (std::string_view key : {std::string_view("position_cutoff_hz"), std::string_view("rate_cutoff_hz")}) {
      const double f = key == "rate_cutoff_hz" ? o.rate_cutoff_hz : o.position_cutoff_hz;
      if (f >= nyquist)
        s.fail(s.find(key), fmt::format("{} = {} Hz: must be below the Nyquist frequency {} Hz of the "
                                        "controller's sample rate", s.name(key), f, nyquist));
    }
  }
}

void read_actuator(const Reporter& rep, const toml::table* table, ClosedLoopOptions& loop) {
  const Section s(rep, table, "actuator");
  constexpr std::string_view kAllowed[] = {"max_force", "max_torque"};
  s.check_keys(kAllowed);
  loop.limits.max_force = s.number_or("max_force", loop.limits.max_force, kPositive, "N");
  loop.limits.max_torque = s.number_or("max_torque", loop.limits.max_torque, kPositive, "N m");
}

std::string stem_of(std::string_view source_name) {
  if (source_name.empty() || source_name.front() == '<') return "scenario";
  const std::string stem = std::filesystem::path(source_name).stem().string();
  return stem.empty() ? "scenario" : stem;
}

}  // namespace

Scenario parse_scenario(std::string_view toml_text, std::string_view source_name) {
  const Reporter rep{std::string(source_name.empty() ? "<string>" : source_name)};
  toml::table root;
  try {
    root = toml::parse(toml_text, source_name);
  } catch (const toml::parse_error& e) {
    rep.fail_at_line(e.source().begin.line, fmt::format("TOML syntax error (column {}): {}",
                                                        e.source().begin.column, e.description()));
  }
  return scenario_from_table(root, source_name);
}

Scenario scenario_from_table(const toml::table& root, std::string_view source_name) {
  const Reporter rep{std::string(source_name.empty() ? "<string>" : source_name)};
  Scenario sc;
  sc.source = rep.source();
  sc.name = stem_of(source_name);
  check_top_level(rep, root);
  if (const toml::node* d = root.get("description")) {
    const auto* s = d->as_string();
    if (s == nullptr) rep.fail(d, fmt::format("description = {}: expected a string", render(*d)));
    sc.description = s->get();
  }
  read_plant(rep, section_table(rep, root, "plant"), sc.plant);
  read_initial(rep, section_table(rep, root, "initial"), sc.plant, sc.initial);
  read_input(rep, section_table(rep, root, "input"), sc.input);
  sc.duration_given =
      read_simulation(rep, section_table(rep, root, "simulation"), sc.plant, sc.simulation);
  read_output(rep, section_table(rep, root, "output"), sc.name, sc.simulation, sc.output);

  const toml::table* controller = section_table(rep, root, "controller");
  const toml::table* trajectory = section_table(rep, root, "trajectory");
  const toml::table* input = section_table(rep, root, "input");
  for (std::string_view key : {"sensing", "actuator"})
    if (controller == nullptr && root.get(key) != nullptr)
      rep.fail(root.get(key), fmt::format("[{}] needs a [controller]", key));
  if (controller == nullptr) {
    if (trajectory != nullptr) rep.fail(trajectory, "[trajectory] needs a [controller] to track it");
    if (sc.initial.kind == InitialCondition::Kind::kTrajectoryStart)
      rep.fail(section_table(rep, root, "initial"), "initial.type = \"trajectory_start\" needs a [trajectory]");
    return sc;
  }
  if (input != nullptr)
    rep.fail(input, "[input] (open-loop inputs) and [controller] exclude each other: the controller "
                    "sets f and tau");
  if (trajectory == nullptr) rep.fail(controller, "[controller] needs a [trajectory] to track");
  read_trajectory(rep, trajectory, sc.plant, sc);
  read_controller(rep, controller, sc);
  read_sensing(rep, section_table(rep, root, "sensing"), sc.loop);
  read_actuator(rep, section_table(rep, root, "actuator"), sc.loop);
  if (sc.stretch == StretchModel::kStatic && sc.controller.design.modes == 0)
    rep.fail(trajectory, "trajectory.stretch = \"static\" needs a flexible cable (plant.modes >= 1)");
  return sc;
}

Scenario load_scenario(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw ScenarioError(fmt::format("{}: is a directory, not a scenario file", path.string()));
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw ScenarioError(
        fmt::format("{}: cannot open the scenario file: {}", path.string(), std::strerror(errno)));
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) {
    throw ScenarioError(fmt::format("{}: cannot read the scenario file", path.string()));
  }
  return parse_scenario(text.str(), path.string());
}

void initial_state(const Scenario& scenario, const CraneModel& model, Eigen::VectorXd& q0,
                   Eigen::VectorXd& qdot0) {
  const InitialCondition& ic = scenario.initial;
  const int dof = model.dof();
  const bool hanging = ic.kind != InitialCondition::Kind::kState;
  const std::string q_key = hanging ? "initial.q_offset" : "initial.q";
  const auto check_size = [&](const Eigen::VectorXd& v, const std::string& key) {
    if (v.size() != dof) {
      throw ScenarioError(fmt::format("{}: {} has {} entries; required: {}{}", scenario.source, key,
                                      v.size(), dof, dof_note(model.modes())));
    }
  };
  if (hanging) {
    double phi = ic.phi, x_a = 0.0;
    if (ic.kind == InitialCondition::Kind::kTrajectoryStart) {
      if (scenario.trajectory.empty())
        throw ScenarioError(fmt::format("{}: initial.type = \"trajectory_start\" needs a [trajectory]",
                                        scenario.source));
      // The plant's own equilibrium: its static stretch if the cable is elastic.
      const DesiredMap map(model.params(),
                           model.modes() > 0 ? StretchModel::kStatic : StretchModel::kNone);
      DesiredState start;
      map.evaluate(QuinticTrajectory(scenario.trajectory).evaluate(0.0), start);
      phi = start.qa(1);
      x_a = start.qa(0);
    }
    if (const std::string why = configuration_problem(
            model.params(), phi, 0.0,
            ic.kind == InitialCondition::Kind::kTrajectoryStart ? "phi_d(0) of the trajectory"
                                                                : "initial.phi",
            "");
        !why.empty()) {
      throw ScenarioError(fmt::format("{}: {}", scenario.source, why));
    }
    q0 = model.hanging_equilibrium(phi).q;
    q0(coord::kXa) = x_a;
    if (ic.q.size() != 0) {
      check_size(ic.q, q_key);
      q0 += ic.q;
    }
  } else {
    check_size(ic.q, q_key);
    q0 = ic.q;
  }
  if (ic.qdot.size() != 0) {
    check_size(ic.qdot, "initial.qdot");
    qdot0 = ic.qdot;
  } else {
    qdot0 = Eigen::VectorXd::Zero(dof);
  }
  if (const std::string why =
          configuration_problem(model.params(), q0(coord::kPhi), q0(coord::kTheta),
                                hanging ? "phi + initial.q_offset[1]" : "initial.q[1]",
                                hanging ? "initial.q_offset[2]" : "initial.q[2]");
      !why.empty()) {
    throw ScenarioError(fmt::format("{}: {}", scenario.source, why));
  }
}

}  // namespace cranelab
