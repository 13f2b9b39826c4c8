// Sweep files: parsing, validation, the design (Latin hypercube or grid) and the scenario of a run.
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include <fmt/format.h>

#include "cranelab/controllers/sliding_mode.h"
#include "cranelab/scenario_table.h"
#include "cranelab/sweep.h"
#include "cranelab/version.h"
#include "sweep_internal.h"
#include "../toml_render.h"

namespace cranelab {

namespace {

using detail::render;

class SweepReader {
 public:
  explicit SweepReader(std::string source) : source_(std::move(source)) {}
  [[noreturn]] void fail(const toml::node* at, std::string_view what) const {
    if (at != nullptr && at->source().begin.line > 0)
      throw SweepError(fmt::format("{}:{}: {}", source_, at->source().begin.line, what));
    throw SweepError(fmt::format("{}: {}", source_, what));
  }
  void check_keys(const toml::table& t, std::string_view prefix,
                  std::initializer_list<std::string_view> allowed) const {
    for (auto&& [k, v] : t) {
      if (std::find(allowed.begin(), allowed.end(), k.str()) != allowed.end()) continue;
      std::string list;
      for (std::string_view a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      fail(&v, fmt::format("unknown key '{}{}'; allowed keys: {}", prefix, k.str(), list));
    }
  }
  double number(const toml::node& n, std::string_view name) const {
    if (const auto* i = n.as_integer()) return static_cast<double>(i->get());
    if (const auto* f = n.as_floating_point(); f != nullptr && std::isfinite(f->get())) return f->get();
    fail(&n, fmt::format("{} = {}: expected a finite number", name, render(n)));
  }
  std::vector<double> numbers(const toml::node& n, std::string_view name, std::size_t min_size) const {
    const auto* a = n.as_array();
    if (a == nullptr || a->size() < min_size)
      fail(&n, fmt::format("{} = {}: expected an array of at least {} numbers", name, render(n), min_size));
    std::vector<double> out;
    for (std::size_t i = 0; i < a->size(); ++i) out.push_back(number(*a->get(i), fmt::format("{}[{}]", name, i)));
    return out;
  }
  std::string string(const toml::node& n, std::string_view name) const {
    const auto* s = n.as_string();
    if (s == nullptr) fail(&n, fmt::format("{} = {}: expected a string", name, render(n)));
    return s->get();
  }
  long long integer(const toml::node& n, std::string_view name, long long lo, long long hi) const {
    const auto* i = n.as_integer();
    if (i == nullptr || i->get() < lo || i->get() > hi)
      fail(&n, fmt::format("{} = {}: expected an integer in {}..{}", name, render(n), lo, hi));
    return i->get();
  }

 private:
  std::string source_;
};

// Deep-merges `over` into `into` (tables merge key by key, everything else replaces).
void merge_into(toml::table& into, const toml::table& over) {
  for (auto&& [k, v] : over) {
    if (const auto* vt = v.as_table()) {
      if (auto* it = into.get_as<toml::table>(k.str())) {
        merge_into(*it, *vt);
        continue;
      }
    }
    into.insert_or_assign(k.str(), v);
  }
}

// The base scenario with a controller's [controller] table and its [simulation] keys.
toml::table with_controller(const toml::table& base, const SweepController& controller) {
  toml::table t = base;
  t.insert_or_assign("controller", controller.table);
  if (!controller.simulation.empty()) {
    if (t.get_as<toml::table>("simulation") == nullptr) t.insert("simulation", toml::table{});
    merge_into(*t.get_as<toml::table>("simulation"), controller.simulation);
  }
  return t;
}

// Split "a.b[2]" into {"a", "b"} and index 2 (-1 when absent).
struct KeyPath {
  std::vector<std::string> parts;
  int index = -1;
};

std::optional<KeyPath> parse_key(std::string_view key) {
  KeyPath p;
  std::string_view rest = key;
  if (const auto lb = rest.find('['); lb != std::string_view::npos) {
    if (rest.back() != ']' || lb + 2 > rest.size() - 1) return std::nullopt;
    const std::string digits(rest.substr(lb + 1, rest.size() - lb - 2));
    if (digits.empty() || digits.size() > 6 || !std::all_of(digits.begin(), digits.end(), ::isdigit))
      return std::nullopt;
    p.index = std::stoi(digits);
    rest = rest.substr(0, lb);
  }
  std::size_t start = 0;
  while (start <= rest.size()) {
    const std::size_t dot = rest.find('.', start);
    const std::string_view part = rest.substr(start, dot == std::string_view::npos ? std::string_view::npos : dot - start);
    if (part.empty()) return std::nullopt;
    p.parts.emplace_back(part);
    if (dot == std::string_view::npos) break;
    start = dot + 1;
  }
  if (p.parts.size() < 2) return std::nullopt;
  return p;
}

// The node a key names in `root` (nullptr if absent).
toml::node* find_node(toml::table& root, const KeyPath& path) {
  toml::table* t = &root;
  for (std::size_t i = 0; i + 1 < path.parts.size(); ++i) {
    t = t->get_as<toml::table>(path.parts[i]);
    if (t == nullptr) return nullptr;
  }
  toml::node* n = t->get(path.parts.back());
  if (n == nullptr || path.index < 0) return n;
  toml::array* a = n->as_array();
  if (a == nullptr || static_cast<std::size_t>(path.index) >= a->size()) return nullptr;
  return a->get(static_cast<std::size_t>(path.index));
}

double node_number(const toml::node& n) {
  if (const auto* i = n.as_integer()) return static_cast<double>(i->get());
  if (const auto* f = n.as_floating_point()) return f->get();
  return std::numeric_limits<double>::quiet_NaN();
}

// FNV-1a, 64 bit: the plan fingerprint (not a security hash; it only detects a changed plan).
std::string fnv1a_hex(std::string_view text) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : text) h = (h ^ c) * 1099511628211ull;
  return fmt::format("{:016x}", h);
}

constexpr std::string_view kFactorKinds = "range = [low, high], log_range = [low, high], scale = [low, high] or levels = [v1, v2, ...]";

}  // namespace

namespace sweep_detail {

double unit_uniform(std::uint64_t& state) {
  return static_cast<double>(splitmix64(state) >> 11) * 0x1.0p-53;
}

std::uint64_t splitmix64(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

std::uint64_t bounded(std::uint64_t& state, std::uint64_t n) {
  // Rejection below 2^64 mod n, then the remainder: unbiased, and the same on every platform.
  const std::uint64_t threshold = (0 - n) % n;
  while (true) {
    const std::uint64_t x = splitmix64(state);
    if (x >= threshold) return x % n;
  }
}

}  // namespace sweep_detail

namespace {

// The factor value at a unit coordinate u in [0, 1).
double factor_value(const SweepFactor& f, double u, double base_value) {
  switch (f.kind) {
    case SweepFactor::Kind::kRange: return f.low + u * (f.high - f.low);
    case SweepFactor::Kind::kLogRange: return std::exp(std::log(f.low) + u * (std::log(f.high) - std::log(f.low)));
    case SweepFactor::Kind::kScale: return base_value * (f.low + u * (f.high - f.low));
    case SweepFactor::Kind::kLevels: {
      const auto k = std::min(f.levels.size() - 1, static_cast<std::size_t>(u * static_cast<double>(f.levels.size())));
      return f.levels[k];
    }
  }
  return base_value;
}

// The grid points of a factor: its levels, or grid_levels points across the range end to end.
std::vector<double> grid_points(const SweepFactor& f, double base_value) {
  if (f.kind == SweepFactor::Kind::kLevels) return f.levels;
  std::vector<double> out;
  for (int i = 0; i < f.grid_levels; ++i) {
    const double u = static_cast<double>(i) / static_cast<double>(f.grid_levels - 1);
    if (f.kind == SweepFactor::Kind::kRange) out.push_back(f.low + u * (f.high - f.low));
    else if (f.kind == SweepFactor::Kind::kLogRange)
      out.push_back(std::exp(std::log(f.low) + u * (std::log(f.high) - std::log(f.low))));
    else out.push_back(base_value * (f.low + u * (f.high - f.low)));
  }
  if (f.kind == SweepFactor::Kind::kLogRange) {  // the ends exactly, not through exp(log(.))
    out.front() = f.low;
    out.back() = f.high;
  }
  return out;
}

// Sets one factor key of a run's table to v (for a scaled array: multiplies every entry by v).
void set_factor_value(toml::table& t, const std::string& key, double v, bool scale, const std::string& source) {
  const KeyPath path = *parse_key(key);
  toml::table* tab = &t;
  for (std::size_t i = 0; i + 1 < path.parts.size(); ++i) {
    toml::table* next = tab->get_as<toml::table>(path.parts[i]);
    if (next == nullptr) {
      tab->insert_or_assign(path.parts[i], toml::table{});
      next = tab->get_as<toml::table>(path.parts[i]);
    }
    tab = next;
  }
  toml::node* existing = tab->get(path.parts.back());
  if (scale && path.index < 0 && existing != nullptr && existing->is_array()) {
    // A gain vector: every entry times the same factor (the plan's value is the factor itself).
    toml::array* a = existing->as_array();
    for (std::size_t k = 0; k < a->size(); ++k)
      a->replace(a->begin() + static_cast<std::ptrdiff_t>(k), node_number(*a->get(k)) * v);
    return;
  }
  if (path.index >= 0) {
    toml::array* a = existing != nullptr ? existing->as_array() : nullptr;
    if (a == nullptr || static_cast<std::size_t>(path.index) >= a->size())
      throw SweepError(fmt::format("{}: factor key \"{}\": no such array entry", source, key));
    if (a->get(static_cast<std::size_t>(path.index))->is_integer() && std::floor(v) == v)
      a->replace(a->begin() + path.index, static_cast<int64_t>(v));
    else
      a->replace(a->begin() + path.index, v);
  } else if ((existing == nullptr || existing->is_integer()) && std::floor(v) == v && std::abs(v) < 9e15) {
    // An integer key keeps integers; so does an absent one (number keys accept integers too).
    tab->insert_or_assign(path.parts.back(), static_cast<int64_t>(v));
  } else {
    tab->insert_or_assign(path.parts.back(), v);
  }
}

}  // namespace

SweepPlan parse_sweep(std::string_view toml_text, std::string_view source_name,
                      const std::filesystem::path& base_dir) {
  const std::string source(source_name.empty() ? "<string>" : source_name);
  const SweepReader rd(source);
  toml::table root;
  try {
    root = toml::parse(toml_text, source_name);
  } catch (const toml::parse_error& e) {
    throw SweepError(fmt::format("{}:{}: TOML syntax error (column {}): {}", source, e.source().begin.line,
                                 e.source().begin.column, e.description()));
  }
  return sweep_from_table(root, source, base_dir);
}

SweepPlan sweep_from_table(const toml::table& root, std::string_view source_name,
                           const std::filesystem::path& base_dir) {
  const std::string source(source_name.empty() ? "<string>" : source_name);
  const SweepReader rd(source);
  rd.check_keys(root, "", {"description", "base", "unset", "set", "design", "factor", "controller", "metrics", "summary"});

  SweepPlan plan;
  plan.source = source;
  plan.name = std::filesystem::path(source).stem().string();
  if (plan.name.empty() || plan.name == "<string>") plan.name = "sweep";
  if (const toml::node* d = root.get("description")) plan.description = rd.string(*d, "description");

  // The base scenario.
  const toml::node* base_node = root.get("base");
  if (base_node == nullptr) rd.fail(nullptr, "base is required: the path of the base scenario file, relative to the sweep file");
  plan.base_path = base_dir / rd.string(*base_node, "base");
  {
    std::ifstream in(plan.base_path, std::ios::binary);
    if (!in) rd.fail(base_node, fmt::format("base = \"{}\": cannot open {}: {}", rd.string(*base_node, "base"),
                                            plan.base_path.string(), std::strerror(errno)));
    std::ostringstream text;
    text << in.rdbuf();
    try {
      plan.base = toml::parse(text.str(), plan.base_path.string());
    } catch (const toml::parse_error& e) {
      throw SweepError(fmt::format("{}:{}: TOML syntax error (column {}): {}", plan.base_path.string(),
                                   e.source().begin.line, e.source().begin.column, e.description()));
    }
  }
  // unset = ["section.key", ...]: keys of the base removed before [set] (e.g. a damping matrix that
  // [set] replaces by a damping ratio).
  if (const toml::node* u = root.get("unset")) {
    const auto* ua = u->as_array();
    if (ua == nullptr) rd.fail(u, fmt::format("unset = {}: expected an array of \"section.key\" strings", render(*u)));
    for (std::size_t i = 0; i < ua->size(); ++i) {
      const std::string key = rd.string(*ua->get(i), fmt::format("unset[{}]", i));
      const auto path = parse_key(key);
      if (!path || path->index >= 0 || path->parts.size() != 2)
        rd.fail(ua->get(i), fmt::format("unset[{}] = \"{}\": expected \"section.key\"", i, key));
      toml::table* sec = plan.base.get_as<toml::table>(path->parts[0]);
      if (sec == nullptr || !sec->contains(path->parts[1]))
        rd.fail(ua->get(i), fmt::format("unset[{}] = \"{}\": the base scenario has no such key", i, key));
      sec->erase(path->parts[1]);
    }
  }
  if (const toml::node* s = root.get("set")) {
    const auto* st = s->as_table();
    if (st == nullptr) rd.fail(s, "[set] must be a table of scenario keys applied to every run");
    merge_into(plan.base, *st);
  }
  if (plan.base.get_as<toml::table>("controller") == nullptr)
    rd.fail(base_node, fmt::format("base = \"{}\" is an open-loop scenario; a sweep compares controllers, so "
                                   "the base needs a [controller]", plan.base_path.string()));
  // The base plant written out in full (the defaults too), so that scale factors have a base value
  // and the design model below is the whole nominal crane.
  {
    Scenario nominal;
    try {
      nominal = scenario_from_table(plan.base, plan.base_path.string() + " (with the sweep's [set])");
    } catch (const ScenarioError& e) {
      throw SweepError(e.what());
    }
    if (!nominal.duration_given) {
      throw SweepError(fmt::format(
          "{} (with the sweep's [set]): simulation.duration is required (a number of seconds > 0, "
          "in the base scenario's [simulation] or the sweep's [set.simulation])",
          plan.base_path.string()));
    }
    if (plan.base.get_as<toml::table>("plant") == nullptr) plan.base.insert("plant", toml::table{});
    toml::table& plant = *plan.base.get_as<toml::table>("plant");
    for (const ScalarField& f : plant_scalar_fields())
      if (!plant.contains(f.key)) plant.insert(f.key, nominal.plant.*f.member);
  }
  // The controllers are designed on the nominal crane: fill [controller.design] with the base plant.
  {
    toml::table plant = *plan.base.get_as<toml::table>("plant");
    toml::table& controller = *plan.base.get_as<toml::table>("controller");
    toml::table design = controller.get_as<toml::table>("design") ? *controller.get_as<toml::table>("design") : toml::table{};
    // [controller.design] takes the scalar plant keys (the modes and damping are the plant's own).
    for (const ScalarField& f : plant_scalar_fields())
      if (!design.contains(f.key) && plant.contains(f.key)) design.insert(f.key, *plant.get(f.key));
    controller.insert_or_assign("design", design);
  }

  // The design.
  const toml::table* design = root.get_as<toml::table>("design");
  if (design == nullptr) rd.fail(nullptr, "[design] is required: kind = \"lhs\" (with samples and seed) or \"grid\"");
  rd.check_keys(*design, "design.", {"kind", "samples", "seed", "deltas"});
  if (const toml::node* d = design->get("deltas")) {
    const std::string v = rd.string(*d, "design.deltas");
    if (v != "nominal" && v != "per_run")
      rd.fail(d, fmt::format("design.deltas = \"{}\": allowed: \"nominal\" (computed once on the nominal design), "
                             "\"per_run\" (recomputed on each run's design model)", v));
    plan.nominal_deltas = v == "nominal";
  }
  if (const toml::node* k = design->get("kind")) plan.design = rd.string(*k, "design.kind");
  if (plan.design != "lhs" && plan.design != "grid")
    rd.fail(design->get("kind"), fmt::format("design.kind = \"{}\": allowed: \"lhs\" (Latin hypercube), \"grid\" (full factorial)", plan.design));
  if (const toml::node* s = design->get("seed")) plan.seed = static_cast<std::uint64_t>(rd.integer(*s, "design.seed", 0, std::numeric_limits<long long>::max()));
  if (plan.design == "lhs") {
    const toml::node* n = design->get("samples");
    if (n == nullptr) rd.fail(design, "design.samples is required for design.kind = \"lhs\" (integer >= 1)");
    plan.samples = static_cast<int>(rd.integer(*n, "design.samples", 1, 10'000'000));
  } else if (design->get("samples") != nullptr) {
    rd.fail(design->get("samples"), "design.samples is not used by design.kind = \"grid\": the grid has the product of the factors' levels");
  }

  // Factors.
  if (const toml::node* fn = root.get("factor")) {
    const auto* fa = fn->as_array();
    if (fa == nullptr) rd.fail(fn, "factor must be an array of tables ([[factor]])");
    for (std::size_t i = 0; i < fa->size(); ++i) {
      const auto* ft = fa->get(i)->as_table();
      const std::string prefix = fmt::format("factor[{}].", i);
      if (ft == nullptr) rd.fail(fa->get(i), fmt::format("factor[{}]: expected a table", i));
      rd.check_keys(*ft, prefix, {"key", "also", "name", "range", "log_range", "scale", "levels", "grid_levels"});
      SweepFactor f;
      const toml::node* key = ft->get("key");
      if (key == nullptr) rd.fail(ft, prefix + "key is required: a dotted scenario key such as \"plant.payload_mass\" or \"initial.q_offset[2]\"");
      f.key = rd.string(*key, prefix + "key");
      const auto path = parse_key(f.key);
      if (!path) rd.fail(key, fmt::format("{}key = \"{}\": expected section.key or section.key[index]", prefix, f.key));
      f.name = ft->get("name") ? rd.string(*ft->get("name"), prefix + "name") : f.key;
      if (const toml::node* also = ft->get("also")) {
        const auto* aa = also->as_array();
        if (aa == nullptr) rd.fail(also, fmt::format("{}also = {}: expected an array of keys", prefix, render(*also)));
        for (std::size_t k = 0; k < aa->size(); ++k) {
          const std::string other = rd.string(*aa->get(k), fmt::format("{}also[{}]", prefix, k));
          if (!parse_key(other)) rd.fail(aa->get(k), fmt::format("{}also[{}] = \"{}\": expected section.key or section.key[index]", prefix, k, other));
          f.also.push_back(other);
        }
      }
      int kinds = 0;
      for (auto [kname, kind] : {std::pair{"range", SweepFactor::Kind::kRange}, {"log_range", SweepFactor::Kind::kLogRange},
                                 {"scale", SweepFactor::Kind::kScale}, {"levels", SweepFactor::Kind::kLevels}}) {
        const toml::node* n = ft->get(kname);
        if (n == nullptr) continue;
        ++kinds;
        f.kind = kind;
        const std::string name = prefix + kname;
        if (kind == SweepFactor::Kind::kLevels) {
          f.levels = rd.numbers(*n, name, 1);
        } else {
          const auto v = rd.numbers(*n, name, 2);
          if (v.size() != 2 || !(v[0] <= v[1]))
            rd.fail(n, fmt::format("{} = {}: expected [low, high] with low <= high", name, render(*n)));
          if (kind == SweepFactor::Kind::kLogRange && v[0] <= 0.0)
            rd.fail(n, fmt::format("{} = {}: a log range needs low > 0", name, render(*n)));
          f.low = v[0];
          f.high = v[1];
        }
      }
      if (kinds != 1)
        rd.fail(ft, fmt::format("factor[{}] (key \"{}\"): give exactly one of {}", i, f.key, kFactorKinds));
      if (const toml::node* g = ft->get("grid_levels")) {
        if (plan.design != "grid") rd.fail(g, prefix + "grid_levels is only used by design.kind = \"grid\"");
        if (f.kind == SweepFactor::Kind::kLevels) rd.fail(g, prefix + "grid_levels: a factor with levels takes each level");
        f.grid_levels = static_cast<int>(rd.integer(*g, prefix + "grid_levels", 2, 100000));
      } else if (plan.design == "grid" && f.kind != SweepFactor::Kind::kLevels) {
        rd.fail(ft, fmt::format("factor[{}] (key \"{}\"): the grid design needs grid_levels (integer >= 2) or levels", i, f.key));
      }
      if (f.name.empty() || f.name.find_first_of(",\"\n\r") != std::string::npos)
        rd.fail(ft, fmt::format("{}name = \"{}\": a column name must be non-empty without commas, quotes or "
                                "newlines", prefix, f.name));
      for (std::string_view reserved : {"run", "sample", "controller", "status", "final_time", "reason"})
        if (f.name == reserved)
          rd.fail(ft, fmt::format("{}name = \"{}\": reserved for a runs.csv column; give the factor another name",
                                  prefix, f.name));
      const std::vector<std::string> keys = f.keys();
      for (std::size_t a = 0; a < keys.size(); ++a)
        for (std::size_t b = a + 1; b < keys.size(); ++b)
          if (keys[a] == keys[b]) rd.fail(key, fmt::format("{}key \"{}\" is given twice (key and also)", prefix, keys[a]));
      for (const SweepFactor& other : plan.factors) {
        if (other.name == f.name)
          rd.fail(key, fmt::format("{}name \"{}\": two factors have this name", prefix, f.name));
        for (const std::string& k : keys)
          for (const std::string& ok : other.keys())
            if (k == ok)
              rd.fail(key, fmt::format("{}key \"{}\" is already set by factor \"{}\"; a key takes one factor",
                                       prefix, k, other.name));
      }
      if (f.kind == SweepFactor::Kind::kScale && !f.also.empty())
        rd.fail(key, fmt::format("{}: scale with also is ambiguous (whose base value?); give each key its own "
                                 "factor, or use range for values set on several keys", prefix + "scale"));
      // The key must name a number (or an array entry) the base has, for scale; for the others the
      // scenario's own validation decides (an unknown key fails the trial parse below).
      toml::node* existing = find_node(plan.base, *path);
      if (path->index >= 0 && existing == nullptr)
        rd.fail(key, fmt::format("{}key = \"{}\": the base scenario (with [set]) has no array entry to set; "
                                 "give the whole array in the base or in [set]", prefix, f.key));
      if (f.kind == SweepFactor::Kind::kScale && (existing == nullptr || std::isnan(node_number(*existing))) &&
          !(existing != nullptr && existing->is_array()))
        rd.fail(key, fmt::format("{}key = \"{}\": scale multiplies the base value, and the base scenario (with [set]) "
                                 "gives none; set it in [set]", prefix, f.key));
      if (existing != nullptr && !existing->is_number() && !(f.kind == SweepFactor::Kind::kScale && existing->is_array()))
        rd.fail(key, fmt::format("{}key = \"{}\": the base value {} is not a number", prefix, f.key, render(*existing)));
      if (f.kind == SweepFactor::Kind::kScale && existing != nullptr && existing->is_array())
        for (const toml::node& e : *existing->as_array())
          if (!e.is_number())
            rd.fail(key, fmt::format("{}key = \"{}\": scale multiplies an array of numbers; {} holds {} (a table of "
                                     "rows cannot be scaled)", prefix, f.key, f.key, render(e)));
      plan.factors.push_back(std::move(f));
    }
  }
  if (plan.design == "grid") {
    long long total = 1;
    for (const SweepFactor& f : plan.factors) {
      total *= static_cast<long long>(f.kind == SweepFactor::Kind::kLevels ? f.levels.size() : static_cast<std::size_t>(f.grid_levels));
      if (total > 10'000'000) rd.fail(design, "design.kind = \"grid\": more than 10,000,000 grid points");
    }
    plan.samples = static_cast<int>(total);
  }

  // The design values: [sample][factor].
  plan.values.assign(static_cast<std::size_t>(plan.samples), std::vector<double>(plan.factors.size()));
  for (std::size_t j = 0; j < plan.factors.size(); ++j) {
    const SweepFactor& f = plan.factors[j];
    const auto path = parse_key(f.key);
    const toml::node* existing = find_node(plan.base, *path);
    // A scaled array: the value is the factor itself (base value 1), applied to every entry.
    const double base_value = existing == nullptr ? 0.0 : existing->is_array() ? 1.0 : node_number(*existing);
    if (plan.design == "lhs") {
      // One stratum per sample, in an independent random order per factor (Fisher-Yates).
      std::uint64_t state = plan.seed * 0x100000001b3ull + j + 1;
      std::vector<int> perm(static_cast<std::size_t>(plan.samples));
      for (int i = 0; i < plan.samples; ++i) perm[static_cast<std::size_t>(i)] = i;
      for (int i = plan.samples - 1; i > 0; --i)
        std::swap(perm[static_cast<std::size_t>(i)], perm[sweep_detail::bounded(state, static_cast<std::uint64_t>(i) + 1)]);
      for (int i = 0; i < plan.samples; ++i) {
        const double u = (perm[static_cast<std::size_t>(i)] + sweep_detail::unit_uniform(state)) / plan.samples;
        plan.values[static_cast<std::size_t>(i)][j] = factor_value(f, u, base_value);
      }
    } else {
      // Full factorial, the last factor varying fastest.
      long long stride = 1;
      for (std::size_t m = j + 1; m < plan.factors.size(); ++m) {
        const SweepFactor& g = plan.factors[m];
        stride *= static_cast<long long>(g.kind == SweepFactor::Kind::kLevels ? g.levels.size() : static_cast<std::size_t>(g.grid_levels));
      }
      const std::vector<double> points = grid_points(f, base_value);
      for (int i = 0; i < plan.samples; ++i)
        plan.values[static_cast<std::size_t>(i)][j] = points[static_cast<std::size_t>((i / stride) % static_cast<long long>(points.size()))];
    }
  }

  // Controllers.
  const toml::table& base_controller = *plan.base.get_as<toml::table>("controller");
  if (const toml::node* cn = root.get("controller")) {
    const auto* ca = cn->as_array();
    if (ca == nullptr) rd.fail(cn, "controller must be an array of tables ([[controller]])");
    for (std::size_t i = 0; i < ca->size(); ++i) {
      const auto* ct = ca->get(i)->as_table();
      if (ct == nullptr) rd.fail(ca->get(i), fmt::format("controller[{}]: expected a table", i));
      SweepController c;
      const toml::node* nm = ct->get("name");
      if (nm == nullptr) rd.fail(ct, fmt::format("controller[{}].name is required: the label of its runs", i));
      c.name = rd.string(*nm, fmt::format("controller[{}].name", i));
      if (c.name.empty() || c.name.find_first_of(",\"\n") != std::string::npos)
        rd.fail(nm, fmt::format("controller[{}].name = \"{}\": must be non-empty without commas, quotes or newlines", i, c.name));
      bool inherit = true;
      if (const toml::node* inh = ct->get("inherit")) {
        if (!inh->is_boolean()) rd.fail(inh, fmt::format("controller[{}].inherit = {}: expected true or false", i, render(*inh)));
        inherit = inh->as_boolean()->get();
      }
      c.table = inherit ? base_controller : toml::table{};
      if (!inherit) c.table.insert("design", *base_controller.get_as<toml::table>("design"));
      toml::table own = *ct;
      own.erase("name");
      own.erase("inherit");
      if (const toml::node* sim = ct->get("simulation")) {
        if (!sim->is_table())
          rd.fail(sim, fmt::format("controller[{}].simulation = {}: expected a table of [simulation] keys, "
                                   "e.g. simulation = {{ rtol = 1e-6 }}", i, render(*sim)));
        c.simulation = *sim->as_table();
        own.erase("simulation");
      }
      merge_into(c.table, own);
      for (const SweepController& other : plan.controllers)
        if (other.name == c.name) rd.fail(nm, fmt::format("controller[{}].name = \"{}\" is given twice", i, c.name));
      plan.controllers.push_back(std::move(c));
    }
  }
  if (plan.controllers.empty()) {
    SweepController c;
    const toml::node* law = base_controller.get("law");
    c.name = law != nullptr && law->is_string() ? law->as_string()->get() : "controller";
    c.table = base_controller;
    plan.controllers.push_back(std::move(c));
  }

  // Each controller's nominal scenario must be valid, and the sliding-mode deltas, computed on the
  // nominal design, are written into the controller table once instead of once per run.
  bool design_varies = false;
  for (const SweepFactor& f : plan.factors)
    for (const std::string& k : f.keys())
      if (k.starts_with("controller.")) design_varies = true;
  std::vector<std::string> metric_names;
  for (std::size_t c = 0; c < plan.controllers.size(); ++c) {
    SweepController& ctl = plan.controllers[c];
    Scenario nominal;
    try {
      toml::table t = with_controller(plan.base, ctl);
      nominal = scenario_from_table(t, fmt::format("{} (controller \"{}\", nominal crane)", source, ctl.name));
    } catch (const ScenarioError& e) {
      throw SweepError(e.what());
    }
    const std::string& law = nominal.controller.law;
    if ((!design_varies || plan.nominal_deltas) && law.starts_with("asmc") && law != "asmc_5_1" && law != "asmc_5_2" &&
        (!nominal.controller.sliding.delta_theta || !nominal.controller.sliding.delta_phi)) {
      const Eigen::Vector2d d = resolved_sliding_deltas(nominal.controller.sliding, nominal.controller.design);
      ctl.table.insert_or_assign("delta_theta", d[0]);
      ctl.table.insert_or_assign("delta_phi", d[1]);
    }
    const std::vector<std::string> names = closed_loop_metric_names(nominal);
    if (c == 0) metric_names = names;
    else
      std::erase_if(metric_names, [&](const std::string& m) { return std::find(names.begin(), names.end(), m) == names.end(); });
  }
  // The trial values: the middle of each factor (levels: the first), so that a misspelt key or a
  // law's unknown key fails here, while a sampled value the rules reject is a result.
  std::vector<double> trial;
  for (const SweepFactor& f : plan.factors) {
    const auto path = parse_key(f.key);
    const toml::node* existing = find_node(plan.base, *path);
    const double base_value = existing == nullptr ? 0.0 : existing->is_array() ? 1.0 : node_number(*existing);
    trial.push_back(f.kind == SweepFactor::Kind::kLevels ? f.levels.front() : factor_value(f, 0.5, base_value));
  }
  for (int c = 0; c < static_cast<int>(plan.controllers.size()); ++c) {
    try {
      (void)scenario_with_values(plan, c, trial, fmt::format("{} (controller \"{}\", the middle of every factor)",
                                                             plan.name, plan.controllers[static_cast<std::size_t>(c)].name));
    } catch (const SweepError& e) {
      throw SweepError(fmt::format("{} (check the factor keys and ranges)", e.what()));
    }
  }

  // Metrics.
  if (const toml::node* m = root.get("metrics")) {
    const auto* ma = m->as_array();
    if (ma == nullptr || ma->empty()) rd.fail(m, "metrics must be a non-empty array of metric names");
    for (std::size_t i = 0; i < ma->size(); ++i) {
      const std::string name = rd.string(*ma->get(i), fmt::format("metrics[{}]", i));
      if (std::find(metric_names.begin(), metric_names.end(), name) == metric_names.end()) {
        std::string list;
        for (const std::string& a : metric_names) list += (list.empty() ? "" : ", ") + a;
        rd.fail(ma->get(i), fmt::format("metrics[{}] = \"{}\": not a metric of every controller's runs; allowed: {}", i, name, list));
      }
      plan.metrics.push_back(name);
    }
  } else {
    plan.metrics = metric_names;
  }

  for (const SweepFactor& f : plan.factors)
    if (std::find(plan.metrics.begin(), plan.metrics.end(), f.name) != plan.metrics.end())
      rd.fail(nullptr, fmt::format("factor name \"{}\" is also a metric's name; give the factor another name", f.name));

  // Summary options.
  plan.reference = plan.controllers.front().name;
  if (const toml::node* sn = root.get("summary")) {
    const auto* st = sn->as_table();
    if (st == nullptr) rd.fail(sn, "[summary] must be a table");
    rd.check_keys(*st, "summary.", {"reference", "bootstrap_resamples", "confidence", "seed"});
    if (const toml::node* r = st->get("reference")) {
      plan.reference = rd.string(*r, "summary.reference");
      if (std::none_of(plan.controllers.begin(), plan.controllers.end(), [&](const SweepController& c) { return c.name == plan.reference; }))
        rd.fail(r, fmt::format("summary.reference = \"{}\": not one of the controllers' names", plan.reference));
    }
    if (const toml::node* b = st->get("bootstrap_resamples"))
      plan.bootstrap_resamples = static_cast<int>(rd.integer(*b, "summary.bootstrap_resamples", 100, 1'000'000));
    if (const toml::node* c = st->get("confidence")) {
      plan.confidence = rd.number(*c, "summary.confidence");
      if (!(plan.confidence > 0.5 && plan.confidence < 1.0))
        rd.fail(c, fmt::format("summary.confidence = {}: allowed: 0.5 < confidence < 1", plan.confidence));
    }
    if (st->get("seed") != nullptr) rd.fail(st->get("seed"), "summary.seed: the bootstrap uses design.seed");
  }

  // The fingerprint: everything that changes a run's numbers or the rows' layout.
  std::ostringstream fp;
  fp << kVersion << '\n' << plan.base << '\n' << plan.design << ' ' << plan.seed << ' ' << plan.samples << '\n';
  for (const SweepFactor& f : plan.factors)
    for (const std::string& k : f.keys()) fp << f.name << '=' << k << ';';
  for (const SweepController& c : plan.controllers) {
    fp << '\n' << c.name << '\n' << c.table;
    if (!c.simulation.empty()) fp << "\nsimulation\n" << c.simulation;
  }
  for (const std::string& m : plan.metrics) fp << m << ',';
  for (const auto& row : plan.values)
    for (double v : row) fp << fmt::format("{},", v);
  plan.fingerprint = fnv1a_hex(fp.str());
  return plan;
}

SweepPlan load_sweep(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw SweepError(fmt::format("{}: is a directory, not a sweep file", path.string()));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SweepError(fmt::format("{}: cannot open the sweep file: {}", path.string(), std::strerror(errno)));
  std::ostringstream text;
  text << in.rdbuf();
  return parse_sweep(text.str(), path.string(), path.parent_path());
}

Scenario scenario_with_values(const SweepPlan& plan, int controller, const std::vector<double>& values,
                              const std::string& label, std::uint64_t noise_sample) {
  toml::table t = with_controller(plan.base, plan.controllers[static_cast<std::size_t>(controller)]);
  bool seeds_sensing = false;
  for (std::size_t j = 0; j < plan.factors.size(); ++j) {
    const SweepFactor& f = plan.factors[j];
    for (const std::string& key : f.keys()) {
      if (key == "sensing.seed") seeds_sensing = true;
      set_factor_value(t, key, values[j], f.kind == SweepFactor::Kind::kScale, plan.name);
    }
  }
  // Paired noise: every controller of a sample sees the same sensor noise sequence.
  if (!seeds_sensing) {
    toml::table* sensing = t.get_as<toml::table>("sensing");
    if (sensing != nullptr && sensing->get_as<std::string>("kind") != nullptr &&
        sensing->get_as<std::string>("kind")->get() == "rig") {
      std::uint64_t s = plan.seed ^ (0x5851f42d4c957f2dull * (noise_sample + 1));
      sensing->insert_or_assign("seed", static_cast<int64_t>(sweep_detail::splitmix64(s) >> 33));
    }
  }
  try {
    return scenario_from_table(t, label);
  } catch (const ScenarioError& e) {
    throw SweepError(e.what());
  }
}

Scenario sweep_scenario(const SweepPlan& plan, int run) {
  const int controllers = static_cast<int>(plan.controllers.size());
  if (run < 0 || run >= plan.runs())
    throw SweepError(fmt::format("{}: run {} is outside 0..{}", plan.name, run, plan.runs() - 1));
  const int sample = run / controllers, c = run % controllers;
  // Messages name the sweep (its file stem), not its path, so that the rows do not depend on how
  // the file was named on the command line.
  return scenario_with_values(plan, c, plan.values[static_cast<std::size_t>(sample)],
                              fmt::format("{} (run {}: sample {}, controller \"{}\")", plan.name, run, sample,
                                          plan.controllers[static_cast<std::size_t>(c)].name),
                              static_cast<std::uint64_t>(sample));
}

}  // namespace cranelab
