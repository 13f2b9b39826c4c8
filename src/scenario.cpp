// Scenario loader: TOML -> Scenario. Every key is checked for type, range and membership of its
// section; errors name the file, line, key, value and what is allowed (docs/scenarios.md).
#include "cranelab/scenario.h"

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

#include <fmt/format.h>
#include <toml++/toml.h>

namespace cranelab {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr std::size_t kMaxRenderedChars = 120;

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

constexpr std::string_view kSections[] = {"plant", "initial", "input", "simulation", "output"};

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
  const std::string sections = "[plant], [initial], [input], [simulation], [output]";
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
       {"modes", "cable_damping", "cable_damping_ratio", "cable_damping_length",
        "allow_indefinite_damping"}) {
    allowed.push_back(k);
  }
  s.check_keys(allowed);

  // Ranges of the scalars are checked by CraneParams::validate() below (one field table).
  for (const ScalarField& f : plant_scalar_fields()) {
    if (const auto v = s.number(f.key)) p.*f.member = *v;
  }
  if (const auto m = s.integer("modes", 0, kMaxModes)) p.modes = static_cast<int>(*m);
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
  } else {
    s.fail(s.find("type"), fmt::format("initial.type = {}: allowed: \"hanging_equilibrium\", "
                                       "\"state\"",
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

void read_simulation(const Reporter& rep, const toml::table* table, const CraneParams& p,
                     SimulationOptions& sim) {
  const Section s(rep, table, "simulation");
  constexpr std::string_view kAllowed[] = {
      "duration",        "integrator",       "rtol",         "atol",
      "fixed_step",      "initial_step",     "max_step",     "max_steps",
      "cvode_max_order", "min_hoist_length", "slack_tension"};
  s.check_keys(kAllowed);
  sim.duration = s.required_number("duration", kPositive, "s");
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
  sim.min_hoist_length = s.number_or("min_hoist_length", sim.min_hoist_length,
                                     Range{0.0, p.nominal_length, true, true}, "m");
  sim.slack_tension = s.number_or("slack_tension", sim.slack_tension, kNonNegative, "N");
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
  read_simulation(rep, section_table(rep, root, "simulation"), sc.plant, sc.simulation);
  read_output(rep, section_table(rep, root, "output"), sc.name, sc.simulation, sc.output);
  return sc;
}

Scenario load_scenario(const std::filesystem::path& path) {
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
  const bool hanging = ic.kind == InitialCondition::Kind::kHangingEquilibrium;
  const std::string q_key = hanging ? "initial.q_offset" : "initial.q";
  const auto check_size = [&](const Eigen::VectorXd& v, const std::string& key) {
    if (v.size() != dof) {
      throw ScenarioError(fmt::format("{}: {} has {} entries; required: {}{}", scenario.source, key,
                                      v.size(), dof, dof_note(model.modes())));
    }
  };
  if (hanging) {
    if (const std::string why =
            configuration_problem(model.params(), ic.phi, 0.0, "initial.phi", "");
        !why.empty()) {
      throw ScenarioError(fmt::format("{}: {}", scenario.source, why));
    }
    q0 = model.hanging_equilibrium(ic.phi).q;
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
                                hanging ? "initial.phi + initial.q_offset[1]" : "initial.q[1]",
                                hanging ? "initial.q_offset[2]" : "initial.q[2]");
      !why.empty()) {
    throw ScenarioError(fmt::format("{}: {}", scenario.source, why));
  }
}

}  // namespace cranelab
