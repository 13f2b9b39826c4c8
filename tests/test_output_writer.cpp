// Result files: atomic writes, a CSV that round-trips every double exactly, and a summary.json
// that is valid JSON with the documented keys.
#include "cranelab/output_writer.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <numbers>
#include <sstream>
#include <string>
#include <variant>
#include <vector>

#include <unistd.h>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "cranelab/version.h"

namespace cranelab {
namespace {

namespace fs = std::filesystem;

// A fresh directory under the system temporary directory, removed at the end of the test.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() /
            fmt::format("cranelab_{}_{}_{}", info->test_suite_name(), info->name(), ::getpid());
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::permissions(path_, fs::perms::owner_all, fs::perm_options::add, ec);
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }
  std::vector<std::string> entries() const {
    std::vector<std::string> out;
    for (const auto& e : fs::directory_iterator(path_)) out.push_back(e.path().filename());
    std::sort(out.begin(), out.end());
    return out;
  }

 private:
  fs::path path_;
};

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// ---------------------------------------------------------------------------------------------
// A minimal strict JSON reader (RFC 8259 subset: no surrogate pairs), enough to prove that
// summary.json parses and to look values up.
struct Json;
using JsonObject = std::map<std::string, Json>;
using JsonArray = std::vector<Json>;
struct Json {
  std::variant<std::nullptr_t, bool, double, std::string, std::shared_ptr<JsonArray>,
               std::shared_ptr<JsonObject>>
      v;
  bool is_number() const { return std::holds_alternative<double>(v); }
  double number() const { return std::get<double>(v); }
  const std::string& string() const { return std::get<std::string>(v); }
  const JsonArray& array() const { return *std::get<std::shared_ptr<JsonArray>>(v); }
  const JsonObject& object() const { return *std::get<std::shared_ptr<JsonObject>>(v); }
  const Json& operator[](const std::string& key) const { return object().at(key); }
  bool has(const std::string& key) const { return object().count(key) != 0; }
};

class JsonReader {
 public:
  explicit JsonReader(std::string_view text) : s_(text) {}
  Json document() {
    Json j = value();
    ws();
    if (i_ != s_.size()) fail("trailing characters");
    return j;
  }

 private:
  [[noreturn]] void fail(const std::string& what) {
    throw std::runtime_error(fmt::format("JSON error at offset {}: {}", i_, what));
  }
  void ws() {
    while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\n' || s_[i_] == '\r' || s_[i_] == '\t'))
      ++i_;
  }
  bool eat(char c) {
    ws();
    if (i_ < s_.size() && s_[i_] == c) {
      ++i_;
      return true;
    }
    return false;
  }
  void expect(char c) {
    if (!eat(c)) fail(fmt::format("expected '{}'", c));
  }
  Json value() {
    ws();
    if (i_ >= s_.size()) fail("unexpected end");
    const char c = s_[i_];
    if (c == '{') {
      ++i_;
      auto obj = std::make_shared<JsonObject>();
      if (!eat('}')) {
        do {
          ws();
          const std::string key = string();
          expect(':');
          if (!obj->emplace(key, value()).second) fail("duplicate key " + key);
        } while (eat(','));
        expect('}');
      }
      return Json{obj};
    }
    if (c == '[') {
      ++i_;
      auto arr = std::make_shared<JsonArray>();
      if (!eat(']')) {
        do arr->push_back(value());
        while (eat(','));
        expect(']');
      }
      return Json{arr};
    }
    if (c == '"') return Json{string()};
    for (const auto& [word, j] : {std::pair<std::string_view, Json>{"true", Json{true}},
                                  {"false", Json{false}},
                                  {"null", Json{nullptr}}}) {
      if (s_.substr(i_, word.size()) == word) {
        i_ += word.size();
        return j;
      }
    }
    // Number: -?(0|[1-9][0-9]*)(\.[0-9]+)?([eE][+-]?[0-9]+)?
    const std::size_t start = i_;
    if (s_[i_] == '-') ++i_;
    const auto digits = [&] {
      const std::size_t d0 = i_;
      while (i_ < s_.size() && std::isdigit(static_cast<unsigned char>(s_[i_]))) ++i_;
      if (i_ == d0) fail("expected a digit");
    };
    if (i_ < s_.size() && s_[i_] == '0') {
      ++i_;
    } else {
      digits();
    }
    if (i_ < s_.size() && s_[i_] == '.') {
      ++i_;
      digits();
    }
    if (i_ < s_.size() && (s_[i_] == 'e' || s_[i_] == 'E')) {
      ++i_;
      if (i_ < s_.size() && (s_[i_] == '+' || s_[i_] == '-')) ++i_;
      digits();
    }
    return Json{std::strtod(std::string(s_.substr(start, i_ - start)).c_str(), nullptr)};
  }
  std::string string() {
    if (i_ >= s_.size() || s_[i_] != '"') fail("expected a string");
    ++i_;
    std::string out;
    while (true) {
      if (i_ >= s_.size()) fail("unterminated string");
      const char c = s_[i_++];
      if (c == '"') return out;
      if (static_cast<unsigned char>(c) < 0x20) fail("control character in string");
      if (c != '\\') {
        out += c;
        continue;
      }
      if (i_ >= s_.size()) fail("unterminated escape");
      const char e = s_[i_++];
      switch (e) {
        case '"':
          out += '"';
          break;
        case '\\':
          out += '\\';
          break;
        case '/':
          out += '/';
          break;
        case 'b':
          out += '\b';
          break;
        case 'f':
          out += '\f';
          break;
        case 'n':
          out += '\n';
          break;
        case 'r':
          out += '\r';
          break;
        case 't':
          out += '\t';
          break;
        case 'u': {
          if (i_ + 4 > s_.size()) fail("short \\u escape");
          const unsigned cp = std::stoul(std::string(s_.substr(i_, 4)), nullptr, 16);
          i_ += 4;
          if (cp >= 0x80) fail("non-ASCII \\u escape not supported by this test reader");
          out += static_cast<char>(cp);
          break;
        }
        default:
          fail(fmt::format("bad escape \\{}", e));
      }
    }
  }

  std::string_view s_;
  std::size_t i_ = 0;
};

Json parse_json(const std::string& text) { return JsonReader(text).document(); }

// ---------------------------------------------------------------------------------------------

TEST(WriteFileAtomically, WritesTheContentsAndLeavesNoTemporaryFile) {
  const TempDir dir;
  const fs::path target = dir.path() / "a.txt";
  write_file_atomically(target, "hello\nworld\n");
  EXPECT_EQ(read_file(target), "hello\nworld\n");
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"a.txt"});
}

TEST(WriteFileAtomically, OverwritesAnExistingFile) {
  const TempDir dir;
  const fs::path target = dir.path() / "a.txt";
  write_file_atomically(target, std::string(10000, 'x'));
  write_file_atomically(target, "short");
  EXPECT_EQ(read_file(target), "short");
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"a.txt"});
}

TEST(WriteFileAtomically, NonexistentDirectoryThrowsAndWritesNothing) {
  const TempDir dir;
  const fs::path target = dir.path() / "missing" / "a.txt";
  EXPECT_THROW(write_file_atomically(target, "data"), std::runtime_error);
  EXPECT_FALSE(fs::exists(target));
  EXPECT_TRUE(dir.entries().empty());
}

TEST(WriteFileAtomically, FailedRenameRemovesTheTemporaryFile) {
  // The target is a non-empty directory, so the final rename fails after the temporary file is
  // complete: the temporary must go and the directory must be untouched.
  const TempDir dir;
  const fs::path target = dir.path() / "a.txt";
  fs::create_directories(target / "inside");
  EXPECT_THROW(write_file_atomically(target, "data"), std::runtime_error);
  EXPECT_TRUE(fs::is_directory(target / "inside"));
  EXPECT_EQ(dir.entries(), std::vector<std::string>{"a.txt"});
}

TEST(WriteFileAtomically, UnwritableDirectoryThrowsAndWritesNothing) {
  if (::geteuid() == 0) GTEST_SKIP() << "root ignores directory permissions";
  const TempDir dir;
  fs::permissions(dir.path(), fs::perms::owner_read | fs::perms::owner_exec);
  EXPECT_THROW(write_file_atomically(dir.path() / "a.txt", "data"), std::runtime_error);
  fs::permissions(dir.path(), fs::perms::owner_all);
  EXPECT_TRUE(dir.entries().empty());
}

TimeSeries awkward_series() {
  TimeSeries s;
  s.names = {"t", "x_a", "phi", "energy", "work_in", "dissipated"};
  s.units = {"s", "m", "rad", "J", "J", "J"};
  // Values chosen to need all 17 significant digits, the extremes of the range, subnormals and
  // negative zero.
  const std::vector<std::vector<double>> rows = {
      {0.0, std::numbers::pi, 1.0 / 3.0, -2452.5, 0.0, 0.0},
      {0.1, -0.1, 5e-324, -2452.5 + 1e-9, 0.1 + 0.2, 1e-300},
      {0.2, std::numeric_limits<double>::max(), -0.0, -2400.0, 52.5, 0.125},
      {0.30000000000000004, std::numeric_limits<double>::min(), 2.0 / 3.0, -2399.75, 53.0, 0.5},
  };
  for (const auto& r : rows) s.data.insert(s.data.end(), r.begin(), r.end());
  return s;
}

TEST(TimeSeriesCsv, HeaderNamesUnitsAndRowsRoundTripExactly) {
  const TimeSeries s = awkward_series();
  const std::string csv = format_timeseries_csv(s);
  std::istringstream in(csv);
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_EQ(line, "t [s],x_a [m],phi [rad],energy [J],work_in [J],dissipated [J]");
  int row = 0;
  while (std::getline(in, line)) {
    ASSERT_LT(row, s.rows());
    std::istringstream cells(line);
    std::string cell;
    int col = 0;
    while (std::getline(cells, cell, ',')) {
      ASSERT_LT(col, s.columns());
      const double v = std::strtod(cell.c_str(), nullptr);
      // Tolerance 0: 17 significant digits round-trip every finite double exactly.
      EXPECT_EQ(v, s.at(row, col)) << "row " << row << " column " << s.names[col] << ": " << cell;
      EXPECT_EQ(std::signbit(v), std::signbit(s.at(row, col)));
      ++col;
    }
    EXPECT_EQ(col, s.columns());
    ++row;
  }
  EXPECT_EQ(row, s.rows());
}

SimulationResult sample_result() {
  SimulationResult r;
  r.status = SimulationStatus::kCableSlack;
  r.reason = "cable went slack at t = 0.3 s: \"tension_payload\" = -1 N\n(second line)";
  r.final_time = 0.30000000000000004;
  r.final_state = Eigen::VectorXd::LinSpaced(10, -1.0, 1.0);
  r.final_state(3) = std::numeric_limits<double>::quiet_NaN();
  r.stats.steps = 1234;
  r.stats.rejected_steps = 5;
  r.stats.rhs_evaluations = 7410;
  r.wall_time_s = 0.0125;
  r.series = awkward_series();
  return r;
}

Scenario sample_scenario() {
  Scenario sc;
  sc.name = "demo";
  sc.source = "scenarios/demo.toml";
  sc.description = "a \"quoted\" description\twith a tab";
  sc.plant.cable_damping = Eigen::MatrixXd{{12.4842, 11.5019}, {0.5751, 1.2484}};
  sc.plant.allow_indefinite_damping = true;
  sc.simulation.integrator_options.rtol = 1e-7;
  sc.simulation.integrator_options.atol = 1e-11;
  return sc;
}

TEST(SummaryJson, IsValidJsonWithTheDocumentedKeys) {
  const Scenario sc = sample_scenario();
  const SimulationResult r = sample_result();
  const std::string text = format_summary_json(sc, r);
  Json j;
  ASSERT_NO_THROW(j = parse_json(text)) << text;
  EXPECT_EQ(j["status"].string(), std::string(to_string(r.status)));
  EXPECT_EQ(j["reason"].string(), r.reason);
  EXPECT_EQ(j["final_time"].number(), r.final_time);
  EXPECT_EQ(j["steps"].number(), 1234);
  EXPECT_EQ(j["rejected_steps"].number(), 5);
  EXPECT_EQ(j["rhs_evaluations"].number(), 7410);
  EXPECT_EQ(j["wall_time_s"].number(), 0.0125);
  EXPECT_EQ(j["version"].string(), kVersion);
  EXPECT_EQ(j["scenario"].string(), "demo");
  EXPECT_EQ(j["source"].string(), "scenarios/demo.toml");
  EXPECT_EQ(j["description"].string(), sc.description);
  EXPECT_EQ(j["integrator"].string(), std::string(to_string(sc.simulation.integrator)));
  EXPECT_EQ(j["rtol"].number(), 1e-7);
  EXPECT_EQ(j["atol"].number(), 1e-11);
  // A NaN in the final state must not break the JSON (it is written as a string).
  EXPECT_EQ(j["final_state"].array().size(), 10u);
  EXPECT_FALSE(j["final_state"].array()[3].is_number());

  const Json& plant = j["plant"];
  for (const ScalarField& f : plant_scalar_fields()) {
    ASSERT_TRUE(plant.has(std::string(f.key))) << f.key;
    EXPECT_EQ(plant[std::string(f.key)].number(), sc.plant.*f.member) << f.key;
  }
  EXPECT_EQ(plant["modes"].number(), sc.plant.modes);
  const JsonArray& d = plant["cable_damping"].array();
  ASSERT_EQ(d.size(), 2u);
  EXPECT_EQ(d[0].array()[1].number(), 11.5019);
  EXPECT_EQ(d[1].array()[0].number(), 0.5751);
  EXPECT_FALSE(plant.has("cable_damping_ratio"));  // unset

  const Json& e = j["energy_balance"];
  const TimeSeries& s = r.series;
  const int last = s.rows() - 1;
  const double e0 = s.at(0, 3), e1 = s.at(last, 3), w = s.at(last, 4), diss = s.at(last, 5);
  EXPECT_EQ(e["initial_energy"].number(), e0);
  EXPECT_EQ(e["final_energy"].number(), e1);
  EXPECT_EQ(e["work_in"].number(), w);
  EXPECT_EQ(e["dissipated"].number(), diss);
  EXPECT_EQ(e["residual"].number(), e1 - e0 - w + diss);
}

TEST(SummaryJson, RatioIsWrittenWhenSetAndBalanceOmittedWithoutEnergyColumns) {
  Scenario sc = sample_scenario();
  sc.plant.cable_damping.resize(0, 0);
  sc.plant.cable_damping_ratio = 0.05;
  SimulationResult r = sample_result();
  r.series.names = {"t"};
  r.series.units = {"s"};
  r.series.data = {0.0, 0.1};
  const Json j = parse_json(format_summary_json(sc, r));
  EXPECT_EQ(j["plant"]["cable_damping_ratio"].number(), 0.05);
  EXPECT_TRUE(j["plant"]["cable_damping"].array().empty());
  EXPECT_FALSE(j.has("energy_balance"));
}

TEST(WriteResults, CreatesTheDirectoryAndBothFiles) {
  const TempDir dir;
  const fs::path out = dir.path() / "nested" / "run";
  const Scenario sc = sample_scenario();
  const SimulationResult r = sample_result();
  write_results(out, sc, r);
  EXPECT_EQ(read_file(out / "timeseries.csv"), format_timeseries_csv(r.series));
  EXPECT_EQ(read_file(out / "summary.json"), format_summary_json(sc, r));
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(out)) names.push_back(e.path().filename());
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"summary.json", "timeseries.csv"}));
}

TEST(WriteResults, UncreatableDirectoryThrows) {
  const TempDir dir;
  write_file_atomically(dir.path() / "file", "x");
  EXPECT_THROW(write_results(dir.path() / "file" / "run", sample_scenario(), sample_result()),
               std::runtime_error);
}

}  // namespace
}  // namespace cranelab
