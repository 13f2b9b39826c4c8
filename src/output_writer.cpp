#include "cranelab/output_writer.h"

#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include <unistd.h>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "cranelab/crane_params.h"
#include "cranelab/version.h"

namespace cranelab {
namespace {

toml::array vector_array(const Eigen::Ref<const Eigen::VectorXd>& v) {
  toml::array a;
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v(i));
  return a;
}

toml::array matrix_array(const Eigen::MatrixXd& m) {
  toml::array rows;
  for (Eigen::Index i = 0; i < m.rows(); ++i) rows.push_back(vector_array(m.row(i).transpose()));
  return rows;
}

toml::table plant_table(const CraneParams& p) {
  toml::table t;
  for (const ScalarField& f : plant_scalar_fields()) t.insert(f.key, p.*f.member);
  t.insert("modes", static_cast<int64_t>(p.modes));
  t.insert("basis", std::string(to_string(p.basis)));
  t.insert("cable_damping", matrix_array(p.cable_damping));
  if (p.cable_damping_ratio >= 0.0) t.insert("cable_damping_ratio", p.cable_damping_ratio);
  if (p.cable_damping_length > 0.0) t.insert("cable_damping_length", p.cable_damping_length);
  t.insert("allow_indefinite_damping", p.allow_indefinite_damping);
  return t;
}

// E(T) - E(0) - W_in + W_diss from the series' energy columns; empty if they are absent.
std::optional<toml::table> energy_balance(const TimeSeries& s) {
  const int e = s.column("energy"), w = s.column("work_in"), d = s.column("dissipated");
  if (e < 0 || w < 0 || d < 0 || s.rows() == 0) return std::nullopt;
  const int last = s.rows() - 1;
  const double e0 = s.at(0, e), e1 = s.at(last, e);
  const double work = s.at(last, w) - s.at(0, w);
  const double diss = s.at(last, d) - s.at(0, d);
  toml::table t;
  t.insert("initial_energy", e0);
  t.insert("final_energy", e1);
  t.insert("work_in", work);
  t.insert("dissipated", diss);
  t.insert("residual", e1 - e0 - work + diss);
  return t;
}

[[noreturn]] void throw_io(const std::string& what, const std::filesystem::path& path, int err) {
  throw std::runtime_error(
      fmt::format("cannot {} '{}': {}", what, path.string(), std::strerror(err)));
}

}  // namespace

void write_file_atomically(const std::filesystem::path& path, const std::string& contents) {
  std::filesystem::path tmp = path;
  tmp += fmt::format(".tmp.{}", static_cast<long>(::getpid()));
  {
    errno = 0;
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw_io("create", tmp, errno != 0 ? errno : EIO);
    out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
    out.flush();
    out.close();
    if (out.fail()) {
      const int err = errno != 0 ? errno : EIO;
      std::error_code ignored;
      std::filesystem::remove(tmp, ignored);
      throw_io("write", tmp, err);
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw std::runtime_error(
        fmt::format("cannot rename '{}' to '{}': {}", tmp.string(), path.string(), ec.message()));
  }
}

std::string format_timeseries_csv(const TimeSeries& series) {
  fmt::memory_buffer buf;
  auto out = std::back_inserter(buf);
  for (int c = 0; c < series.columns(); ++c) {
    const std::string& unit = c < static_cast<int>(series.units.size()) ? series.units[c] : "";
    fmt::format_to(out, "{}{}", c ? "," : "", series.names[c]);
    if (!unit.empty()) fmt::format_to(out, " [{}]", unit);
  }
  fmt::format_to(out, "\n");
  for (int r = 0; r < series.rows(); ++r) {
    for (int c = 0; c < series.columns(); ++c) {
      // 17 significant digits: every double survives the text round trip exactly.
      fmt::format_to(out, "{}{:.17g}", c ? "," : "", series.at(r, c));
    }
    fmt::format_to(out, "\n");
  }
  return fmt::to_string(buf);
}

std::string format_summary_json(const Scenario& scenario, const SimulationResult& result) {
  const SimulationOptions& sim = scenario.simulation;
  const IntegratorOptions& io = sim.integrator_options;
  toml::table t;
  t.insert("status", std::string(to_string(result.status)));
  t.insert("reason", result.reason);
  t.insert("final_time", result.final_time);
  t.insert("final_state", vector_array(result.final_state));
  t.insert("steps", static_cast<int64_t>(result.stats.steps));
  t.insert("rejected_steps", static_cast<int64_t>(result.stats.rejected_steps));
  t.insert("rhs_evaluations", static_cast<int64_t>(result.stats.rhs_evaluations));
  t.insert("jacobian_evaluations", static_cast<int64_t>(result.stats.jacobian_evaluations));
  t.insert("wall_time_s", result.wall_time_s);
  t.insert("samples", static_cast<int64_t>(result.series.rows()));
  t.insert("version", std::string(kVersion));
  t.insert("scenario", scenario.name);
  t.insert("source", scenario.source);
  if (!scenario.description.empty()) t.insert("description", scenario.description);
  t.insert("integrator", std::string(to_string(sim.integrator)));
  t.insert("rtol", io.rtol);
  t.insert("atol", io.atol);
  toml::table options;
  options.insert("fixed_step", io.fixed_step);
  options.insert("initial_step", io.initial_step);
  options.insert("max_step", io.max_step);
  options.insert("min_step", io.min_step);
  options.insert("max_steps", static_cast<int64_t>(io.max_steps));
  options.insert("cvode_max_order", static_cast<int64_t>(io.cvode_max_order));
  options.insert("cvode_stability_limit_detection", io.cvode_stability_limit_detection);
  options.insert("quadrature_error_control", io.quadrature_error_control);
  options.insert("radau5_patient_newton", io.radau5_patient_newton);
  options.insert("radau5_jacobian_reuse", io.radau5_jacobian_reuse);
  t.insert("integrator_options", std::move(options));
  t.insert("duration", sim.duration);
  t.insert("output_interval", sim.output_interval);
  // The resolved value: a negative option means 1 % of L (see SimulationOptions).
  t.insert("min_hoist_length", sim.min_hoist_length > 0.0 ? sim.min_hoist_length
                                                         : 0.01 * scenario.plant.nominal_length);
  t.insert("slack_tension", sim.slack_tension);
  t.insert("plant", plant_table(scenario.plant));
  if (auto balance = energy_balance(result.series)) t.insert("energy_balance", std::move(*balance));
  if (scenario.closed_loop()) {
    const ControllerSpec& c = scenario.controller;
    toml::table ctl;
    ctl.insert("law", c.law);
    ctl.insert("mode", scenario.loop.mode == ControlMode::kSampled ? "sampled" : "continuous");
    if (scenario.loop.mode == ControlMode::kSampled)
      ctl.insert("sample_period", scenario.loop.sample_period);
    ctl.insert("sensing", scenario.loop.sensing.kind == SensingOptions::Kind::kRig ? "rig" : "ideal");
    ctl.insert("stretch", scenario.stretch == StretchModel::kStatic ? "static" : "none");
    ctl.insert("design", plant_table(c.design));
    t.insert("controller", std::move(ctl));
    toml::table metrics;
    for (const auto& [key, value] : result.metrics) metrics.insert(key, value);
    t.insert("metrics", std::move(metrics));
  }

  std::ostringstream os;
  os << toml::json_formatter{t} << '\n';  // non-finite numbers come out quoted ("nan")
  return os.str();
}

void write_results(const std::filesystem::path& dir, const Scenario& scenario,
                   const SimulationResult& result) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) {
    throw std::runtime_error(
        fmt::format("cannot create the output directory '{}': {}", dir.string(), ec.message()));
  }
  write_file_atomically(dir / "timeseries.csv", format_timeseries_csv(result.series));
  write_file_atomically(dir / "summary.json", format_summary_json(scenario, result));
}

}  // namespace cranelab
