// `cranelab analyze {mass-bounds,modes,mu} SCENARIO`: the thesis' design computations on the
// scenario's [plant] (docs/analysis.md). Each prints a table (or, with --json, one JSON object),
// writes CSV files and results.json atomically into the output directory, and renders PNG plots with
// scripts/plot_analysis.py (skipped with a warning when python or the script is missing).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <fmt/format.h>
#include <toml++/toml.h>

#include "commands.h"
#include "cranelab/analysis/linearize.h"
#include "cranelab/analysis/mass_bounds.h"
#include "cranelab/analysis/modal_analysis.h"
#include "cranelab/analysis/positive_real.h"
#include "cranelab/crane_model.h"
#include "cranelab/output_writer.h"
#include "cranelab/scenario.h"

namespace cranelab::app {
namespace {

namespace fs = std::filesystem;

// Thesis Section 4.5 values and Section 3.4's mu.
constexpr double kThesisDeltaTheta = 550.0, kThesisDeltaPhi = 1.5e-4;
constexpr double kThesisDeltaThetaRho = 750.0, kThesisDeltaPhiRho = 1.5e-3;
constexpr double kThesisMu = 0.95;

std::string num(double v) { return fmt::format("{:.17g}", v); }

toml::array to_array(const std::vector<double>& v) {
  toml::array a;
  for (double x : v) a.push_back(x);
  return a;
}

toml::table extreme(const ExtremeEigenvalue& e) {
  return toml::table{{"value", e.value}, {"theta_rad", e.theta}, {"phi_rad", e.phi}};
}

std::string json_of(const toml::table& t) {
  std::ostringstream os;
  os << toml::json_formatter{t} << '\n';  // non-finite numbers come out quoted ("nan")
  return os.str();
}

// Returns the status string recorded in results.json.
std::string render_plots(const AnalyzeArgs& args, const fs::path& dir) {
  if (args.no_plots) return "skipped (--no-plots)";
  const fs::path python = "/usr/bin/python3";
  const fs::path script = find_script("plot_analysis.py", "CRANELAB_PLOT_SCRIPT");
  if (!fs::exists(python) || script.empty()) {
    const std::string why = !fs::exists(python) ? "/usr/bin/python3 not found"
                                                : "scripts/plot_analysis.py not found (set CRANELAB_PLOT_SCRIPT)";
    fmt::print(stderr, "cranelab: warning: no PNG plots: {}\n", why);
    return fmt::format("skipped: {}", why);
  }
  const std::string cmd = fmt::format("'{}' '{}' {} '{}' > '{}' 2>&1", python.string(), script.string(),
                                      args.command, dir.string(), (dir / "plot.log").string());
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    fmt::print(stderr, "cranelab: warning: plotting failed (exit {}), see {}\n", rc, (dir / "plot.log").string());
    return fmt::format("failed (exit {}), see plot.log", rc);
  }
  return "ok";
}

void finish(const AnalyzeArgs& args, const fs::path& dir, toml::table& out, const std::string& table) {
  out.insert_or_assign("output_directory", dir.string());
  write_file_atomically(dir / "results.json", json_of(out));
  const std::string plots = render_plots(args, dir);
  out.insert_or_assign("plots", plots);
  write_file_atomically(dir / "results.json", json_of(out));
  if (args.json) {
    std::cout << json_of(out);
  } else {
    std::cout << table << fmt::format("wrote {} (plots: {})\n", dir.string(), plots);
  }
}

// ---------------------------------------------------------------------------------------------
int run_mass_bounds(const AnalyzeArgs& args, const Scenario& sc, const fs::path& dir) {
  const CraneParams& p = sc.plant;
  MassBoundsOptions o;
  if (args.theta_points > 0) o.theta_points = args.theta_points;
  if (args.phi_points > 0) o.phi_points = args.phi_points;
  o.validate();
  const MassBounds b = compute_mass_bounds(p, o);

  const Eigen::VectorXd th = mass_bounds_theta_grid(o), ph = mass_bounds_phi_grid(p, o);
  std::string csv =
      "theta [rad],phi [rad],l [m],min_eig_Mbar,dMbar_dtheta_min,dMbar_dtheta_max,dMbar_dphi_min,"
      "dMbar_dphi_max,dMrho_dtheta_min,dMrho_dtheta_max,dMrho_dphi_min,dMrho_dphi_max\n";
  for (int i = 0; i < th.size(); ++i)
    for (int j = 0; j < ph.size(); ++j) {
      const MassBoundsPoint e = mass_bounds_at(p, ph(j), th(i));
      csv += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{}\n", num(th(i)), num(ph(j)),
                         num(p.nominal_length - p.winch_radius * ph(j)), num(e.min_eig_mbar),
                         num(e.eig_dmbar_dtheta(0)), num(e.eig_dmbar_dtheta(1)), num(e.eig_dmbar_dphi(0)),
                         num(e.eig_dmbar_dphi(1)), num(e.eig_dmrho_dtheta(0)), num(e.eig_dmrho_dtheta(1)),
                         num(e.eig_dmrho_dphi(0)), num(e.eig_dmrho_dphi(1)));
    }
  fs::create_directories(dir);
  write_file_atomically(dir / "mass_bounds_grid.csv", csv);

  struct Row {
    const char* name;
    const ExtremeEigenvalue* e;
  };
  const Row rows[] = {{"min lambda(M_bar)", &b.min_eig_mbar},
                      {"max lambda(dM_bar/dtheta)", &b.max_eig_dmbar_dtheta},
                      {"min lambda(dM_bar/dtheta)", &b.min_eig_dmbar_dtheta},
                      {"max lambda(dM_bar/dphi)", &b.max_eig_dmbar_dphi},
                      {"min lambda(dM_bar/dphi)", &b.min_eig_dmbar_dphi},
                      {"max lambda(dM_rhorho/dtheta)", &b.max_eig_dmrho_dtheta},
                      {"min lambda(dM_rhorho/dtheta)", &b.min_eig_dmrho_dtheta},
                      {"max lambda(dM_rhorho/dphi)", &b.max_eig_dmrho_dphi},
                      {"min lambda(dM_rhorho/dphi)", &b.min_eig_dmrho_dphi}};
  std::string ext = "quantity,value,theta [rad],phi [rad]\n";
  std::string table = fmt::format(
      "mass bounds over -pi/2 < theta < pi/2, 0 < phi < L/r = {:g} rad: {} x {} interior grid, "
      "extrema refined by compass search on the closed range; closed-form derivatives\n",
      p.nominal_length / p.winch_radius, o.theta_points, o.phi_points);
  table += fmt::format("{:<30} {:>14} {:>11} {:>11}\n", "quantity", "value", "theta [rad]", "phi [rad]");
  for (const Row& r : rows) {
    ext += fmt::format("{},{},{},{}\n", r.name, num(r.e->value), num(r.e->theta), num(r.e->phi));
    table += fmt::format("{:<30} {:>14.6g} {:>11.5f} {:>11.5f}\n", r.name, r.e->value, r.e->theta, r.e->phi);
  }
  write_file_atomically(dir / "extrema.csv", ext);
  struct Delta {
    const char* key;
    double value, thesis;
  };
  const Delta deltas[] = {{"delta_theta", b.delta_theta, kThesisDeltaTheta},
                          {"delta_phi", b.delta_phi, kThesisDeltaPhi},
                          {"delta_theta_rho", b.delta_theta_rho, kThesisDeltaThetaRho},
                          {"delta_phi_rho", b.delta_phi_rho, kThesisDeltaPhiRho}};
  table += fmt::format("\n{:<16} {:>14} {:>12} {}\n", "constant", "needed", "thesis 4.5", "thesis value bounds it?");
  toml::table thesis;
  for (const Delta& d : deltas) {
    table += fmt::format("{:<16} {:>14.6g} {:>12.6g} {}\n", d.key, d.value, d.thesis, d.thesis >= d.value ? "yes" : "NO");
    thesis.insert(d.key, toml::table{{"value", d.thesis}, {"bounds", d.thesis >= d.value}});
  }
  table += "(the thesis values are for m1 = 5, m2 = 500, mw = 20 kg, r = 0.1 m, L = 5 m, rho_c = 1000, r_c = 0.002)\n";

  toml::table out{
      {"command", "mass-bounds"},
      {"scenario", sc.source},
      {"grid", toml::table{{"theta_points", o.theta_points}, {"phi_points", o.phi_points},
                           {"theta_range_rad", toml::array{-0.5 * std::numbers::pi, 0.5 * std::numbers::pi}},
                           {"phi_range_rad", toml::array{0.0, p.nominal_length / p.winch_radius}},
                           {"layout", "interior points of a uniform partition (open range)"}}},
      {"method", "closed-form M_bar and derivatives (tested against automatic differentiation and "
                 "finite differences); 2x2 eigenvalues in closed form; each extremum refined from the "
                 "best discrete local extrema by projected compass search on the closed range"},
      {"evaluations", b.evaluations},
      {"min_eig_Mbar", b.min_eig_mbar.value},
      {"min_eig_Mbar_at", extreme(b.min_eig_mbar)},
      {"dMbar_dtheta", toml::table{{"max", extreme(b.max_eig_dmbar_dtheta)}, {"min", extreme(b.min_eig_dmbar_dtheta)}}},
      {"dMbar_dphi", toml::table{{"max", extreme(b.max_eig_dmbar_dphi)}, {"min", extreme(b.min_eig_dmbar_dphi)}}},
      {"dMrho_dtheta", toml::table{{"max", extreme(b.max_eig_dmrho_dtheta)}, {"min", extreme(b.min_eig_dmrho_dtheta)}}},
      {"dMrho_dphi", toml::table{{"max", extreme(b.max_eig_dmrho_dphi)}, {"min", extreme(b.min_eig_dmrho_dphi)}}},
      {"delta_theta", b.delta_theta},
      {"delta_phi", b.delta_phi},
      {"delta_theta_rho", b.delta_theta_rho},
      {"delta_phi_rho", b.delta_phi_rho},
      {"delta_definition", "delta = max(lambda_max, -lambda_min) of the derivative over the range, so that "
                           "s' Mdot s <= (delta_theta |thetadot| + delta_phi |phidot|) |s|^2 for both signs of the rates"},
      {"thesis", thesis},
  };
  finish(args, dir, out, table);
  return kExitFinished;
}

// ---------------------------------------------------------------------------------------------
// Sway if theta moves (it is decoupled from the axial motion at rest); otherwise the axial coordinate
// with the largest entry (the winch and trolley follow the cable there); trolley / winch alone for
// N = 0. Entries are compared in SI units (m, rad).
std::string mode_label(const Mode& m, const LinearModel& lm) {
  const double amax = m.shape.cwiseAbs().maxCoeff();
  int best = -1;
  double best_v = -1.0;
  for (int k = 0; k < static_cast<int>(lm.coordinates.size()); ++k) {
    const int c = lm.coordinates[k];
    const double v = std::abs(m.shape(k));
    if (c == coord::kTheta && v > 1e-6 * amax) return "sway";
    if (c >= coord::kQe && v > best_v) {
      best_v = v;
      best = c;
    }
  }
  if (best >= 0) return fmt::format("axial (q_e{})", best - 2);
  int imax = 0;
  m.shape.cwiseAbs().maxCoeff(&imax);
  return lm.coordinates[imax] == coord::kXa ? "trolley" : "winch";
}

bool is_axial(const Mode& m, const LinearModel& lm) {
  for (int k = 0; k < static_cast<int>(lm.coordinates.size()); ++k)
    if (lm.coordinates[k] == coord::kTheta) return std::abs(m.shape(k)) < 1e-6;  // theta decoupled at rest
  return true;
}

CraneParams with_modes(const CraneParams& p, int n) {
  CraneParams q = p;
  q.modes = n;
  if (q.cable_damping.size() > 0) {
    // The leading N x N block of the given D_ee for the smaller models (docs/analysis.md).
    if (n == 0) q.cable_damping.resize(0, 0);
    else q.cable_damping = Eigen::MatrixXd(p.cable_damping.topLeftCorner(n, n));
  }
  if (n == 0) q.cable_damping_ratio = -1.0;
  return q;
}

int run_modes(const AnalyzeArgs& args, const Scenario& sc, const fs::path& dir) {
  const CraneParams& p = sc.plant;
  const double l = std::isnan(args.length) ? p.nominal_length : args.length;
  if (!(l > 0.0 && l <= p.nominal_length))
    throw std::invalid_argument(fmt::format("--length = {} m: allowed (0, L = {} m]", l, p.nominal_length));
  const double phi = (p.nominal_length - l) / p.winch_radius;
  const int n_max = p.modes;
  fs::create_directories(dir);

  const BoundaryCondition bcs[] = {BoundaryCondition::kFree, BoundaryCondition::kHeld, BoundaryCondition::kClamped};
  std::string modes_csv = "N,boundary,index,label,frequency [rad/s],damping_ratio,re_lambda [1/s],im_lambda [rad/s]";
  const int dof_max = 3 + n_max;
  const char* names[] = {"x_a", "phi", "theta"};
  for (int i = 0; i < dof_max; ++i)
    modes_csv += i < 3 ? fmt::format(",shape_{}", names[i]) : fmt::format(",shape_q_e{}", i - 2);
  modes_csv += "\n";
  std::string conv_csv = "N,k,omega_ritz [rad/s],omega_continuum [rad/s],relative_error\n";
  toml::array convergence;
  toml::table out{{"command", "modes"}, {"scenario", sc.source}, {"free_length_m", l}, {"phi_rad", phi}};
  std::string table;
  const bool massive_cable = p.cable_mass_per_length() > 0.0;
  std::vector<double> continuum;
  if (massive_cable && n_max > 0) continuum = axial_continuum_frequencies(p, l, n_max);

  for (int n = (n_max == 0 ? 0 : 1); n <= n_max; ++n) {
    const CraneModel model(with_modes(p, n));
    const HangingEquilibrium eq = model.hanging_equilibrium(phi);
    const Eigen::VectorXd qd0 = Eigen::VectorXd::Zero(model.dof());
    const Eigen::Vector2d u0(0.0, eq.holding_torque);
    const SecondOrderLinearization lin = linearize_second_order(model, eq.q, qd0, u0);
    for (BoundaryCondition bc : bcs) {
      const LinearModel lm = apply_boundary_conditions(lin, bc, bc);
      const ModalResult r = modal_analysis(lm);
      std::vector<double> w, z, axial;
      for (std::size_t k = 0; k < r.modes.size(); ++k) {
        const Mode& md = r.modes[k];
        w.push_back(md.frequency_rad_s);
        z.push_back(md.damping_ratio);
        modes_csv += fmt::format("{},{},{},{},{},{},{},{}", n, to_string(bc), k, mode_label(md, lm),
                                 num(md.frequency_rad_s), num(md.damping_ratio), num(md.eigenvalue.real()),
                                 num(md.eigenvalue.imag()));
        for (int i = 0; i < dof_max; ++i) {
          double v = 0.0;
          for (int c = 0; c < static_cast<int>(lm.coordinates.size()); ++c)
            if (lm.coordinates[c] == i) v = md.shape(c).real();  // real part after normalisation
          modes_csv += fmt::format(",{}", num(v));
        }
        modes_csv += "\n";
        if (is_axial(md, lm)) axial.push_back(md.frequency_rad_s);
      }
      if (bc == BoundaryCondition::kClamped && massive_cable && n > 0) {
        // Against the undamped continuum: the same model without D (non-proportional damping moves
        // |lambda| off the undamped frequency by O(zeta^2)).
        CraneParams undamped = with_modes(p, n);
        undamped.cable_damping.resize(0, 0);
        undamped.cable_damping_ratio = -1.0;
        undamped.sway_damping = 0.0;
        const CraneModel um(undamped);
        const HangingEquilibrium ueq = um.hanging_equilibrium(phi);
        const LinearModel ulm = linearize(um, ueq.q, Eigen::VectorXd::Zero(um.dof()),
                                          Eigen::Vector2d(0.0, ueq.holding_torque), bc, bc);
        axial.clear();
        for (const Mode& md : modal_analysis(ulm).modes)
          if (is_axial(md, ulm)) axial.push_back(md.frequency_rad_s);
        toml::array errs;
        for (std::size_t k = 0; k < axial.size() && k < continuum.size(); ++k) {
          const double e = (axial[k] - continuum[k]) / continuum[k];
          conv_csv += fmt::format("{},{},{},{},{}\n", n, k + 1, num(axial[k]), num(continuum[k]), num(e));
          errs.push_back(e);
        }
        convergence.push_back(toml::table{{"N", n}, {"axial_frequencies_rad_s", to_array(axial)},
                                          {"relative_errors", errs}});
      }
      if (n == n_max) {
        toml::table t{{"frequencies_rad_s", to_array(w)},
                      {"damping_ratios", to_array(z)},
                      {"zero_eigenvalues", r.zero_eigenvalues},
                      {"real_poles", to_array(r.real_poles)},
                      {"states", [&] { toml::array a; for (auto& s : lm.states) a.push_back(s); return a; }()},
                      {"inputs", [&] { toml::array a; for (auto& s : lm.inputs) a.push_back(s); return a; }()}};
        toml::array labels;
        for (const Mode& md : r.modes) labels.push_back(mode_label(md, lm));
        t.insert("labels", labels);
        out.insert(to_string(bc), t);
        // A and B for the full model.
        std::string a_csv, b_csv;
        for (int i = 0; i < lm.a.rows(); ++i) {
          for (int j = 0; j < lm.a.cols(); ++j) a_csv += fmt::format("{}{}", j ? "," : "", num(lm.a(i, j)));
          a_csv += "\n";
          for (int j = 0; j < lm.b.cols(); ++j) b_csv += fmt::format("{}{}", j ? "," : "", num(lm.b(i, j)));
          b_csv += "\n";
        }
        write_file_atomically(dir / fmt::format("A_{}.csv", to_string(bc)), a_csv);
        write_file_atomically(dir / fmt::format("B_{}.csv", to_string(bc)), b_csv);
        table += fmt::format("\n{} (trolley and winch {}): {} rigid-body eigenvalue(s){}\n", to_string(bc),
                             to_string(bc), r.zero_eigenvalues,
                             r.real_poles.empty() ? "" : fmt::format(", real poles {}", fmt::join(r.real_poles, " ")));
        table += fmt::format("  {:>3} {:<14} {:>16} {:>12}\n", "#", "mode", "omega [rad/s]", "zeta");
        for (std::size_t k = 0; k < r.modes.size(); ++k)
          table += fmt::format("  {:>3} {:<14} {:>16.8g} {:>12.4e}\n", k + 1, mode_label(r.modes[k], lm),
                               r.modes[k].frequency_rad_s, r.modes[k].damping_ratio);
      }
    }
    if (n == n_max) {
      out.insert("holding_torque", eq.holding_torque);
      out.insert("static_stretch_q_e", to_array(std::vector<double>(eq.q.data() + 3, eq.q.data() + eq.q.size())));
      const double tip = n > 0 ? model.basis().psi_tip().dot(eq.q.tail(n)) : 0.0;
      out.insert("static_tip_stretch_m", tip);
      out.insert("payload_tension_N", eq.payload_tension);
      table = fmt::format(
                  "hanging equilibrium at l = {:g} m (phi = {:g} rad), N = {}: holding torque {:.8g} N m, "
                  "static tip stretch {:.6g} m\nlinearisation: closed-form potential Hessian and "
                  "mass-matrix derivatives (docs/analysis.md); modes from the eigenvalues of A\n",
                  l, phi, n, eq.holding_torque, tip) + table;
    }
  }
  write_file_atomically(dir / "modes.csv", modes_csv);
  write_file_atomically(dir / "convergence.csv", conv_csv);
  out.insert("convergence", convergence);
  out.insert("continuum_axial_frequencies_rad_s", to_array(continuum));
  if (!continuum.empty()) {
    table += "\naxial frequencies (clamped) against the fixed bar with a tip mass, beta tan(beta) = rho_c A l / m2:\n";
    table += fmt::format("  {:>2} {:>2} {:>18} {:>18} {:>12}\n", "N", "k", "Ritz [rad/s]", "continuum", "rel. error");
    std::istringstream is(conv_csv);
    std::string line;
    std::getline(is, line);
    while (std::getline(is, line)) {
      std::vector<std::string> f;
      std::stringstream ls(line);
      for (std::string x; std::getline(ls, x, ',');) f.push_back(x);
      table += fmt::format("  {:>2} {:>2} {:>18.12g} {:>18.12g} {:>12.3e}\n", f[0], f[1], std::stod(f[2]),
                           std::stod(f[3]), std::stod(f[4]));
    }
  }
  // The thesis' "< 5 %" claim: axial damping ratios of the full model, all boundary conditions.
  double zmax = 0.0, zmin = 1.0;
  {
    const CraneModel model(p);
    const HangingEquilibrium eq = model.hanging_equilibrium(phi);
    const SecondOrderLinearization lin =
        linearize_second_order(model, eq.q, Eigen::VectorXd::Zero(model.dof()), Eigen::Vector2d(0.0, eq.holding_torque));
    for (BoundaryCondition bc : bcs) {
      const LinearModel lm = apply_boundary_conditions(lin, bc, bc);
      for (const Mode& md : modal_analysis(lm).modes)
        if (is_axial(md, lm)) {  // every mode without sway: the cable's axial modes (with the winch if free)
          zmax = std::max(zmax, md.damping_ratio);
          zmin = std::min(zmin, md.damping_ratio);
        }
    }
    double dsym = 0.0;
    if (p.modes > 0) {
      const Eigen::MatrixXd d = model.damping_matrix().bottomRightCorner(p.modes, p.modes);
      dsym = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(0.5 * (d + d.transpose())).eigenvalues()(0);
    }
    out.insert("damping_check",
               toml::table{{"max_axial_damping_ratio", zmax}, {"min_axial_damping_ratio", p.modes > 0 ? zmin : 0.0},
                           {"below_5_percent", zmax < 0.05}, {"D_ee_symmetric_part_min_eig", dsym}});
    table += fmt::format("\naxial damping ratios at l = {:g} m: {:.4g} .. {:.4g} ({} 5 %); symmetric part of D_ee: "
                         "min eigenvalue {:.6g} N s/m{}\n",
                         l, p.modes > 0 ? zmin : 0.0, zmax, zmax < 0.05 ? "below" : "NOT below", dsym,
                         dsym < 0 ? " (indefinite: can feed energy into the cable)" : "");
  }
  out.insert("boundary_conditions",
             "free: coordinate moves under its force/torque input; held: its motion is prescribed "
             "(acceleration input, double integrator in the state); clamped: coordinate removed");
  finish(args, dir, out, table);
  return kExitFinished;
}

// ---------------------------------------------------------------------------------------------
int run_mu(const AnalyzeArgs& args, const Scenario& sc, const fs::path& dir) {
  CraneParams p = sc.plant;
  if (p.modes == 0) throw std::invalid_argument("analyze mu: plant.modes = 0: the mu-tip rate needs axial modes (>= 1)");
  if (args.damping_ratio >= 0.0) {
    p.cable_damping.resize(0, 0);
    p.cable_damping_ratio = args.damping_ratio;
  }
  const CraneModel model(p);
  MuAnalysisOptions o;
  if (args.margin >= 0.0) o.margin = args.margin;
  if (args.mu_points > 0) o.mu_points = args.mu_points;
  if (args.length_points > 0) o.length_points = args.length_points;
  if (args.min_length > 0.0) o.min_length = args.min_length;
  o.compensate_gravity = !args.no_gravity_compensation;
  const MuAnalysis a = analyze_mu(model, o);
  fs::create_directories(dir);

  std::string scan = "mu,positive_real,min_eig [m/(N s)],min_normalized,phi_at_min [rad],omega_at_min [rad/s]\n";
  for (const MuScanPoint& s : a.scan)
    scan += fmt::format("{},{},{},{},{},{}\n", num(s.mu), s.positive_real ? 1 : 0, num(s.min_eigenvalue),
                        num(s.min_normalized), num(s.phi_at_min), num(s.omega_at_min));
  write_file_atomically(dir / "mu_scan.csv", scan);

  // Bode data at the shortest and longest hanging points for a few mu.
  std::vector<double> mus{0.0, kThesisMu, 1.0};
  if (std::isfinite(a.mu_max)) {
    mus.push_back(a.mu_max);
    mus.push_back(a.mu_recommended);
  }
  std::string bode = "phi [rad],l [m],mu,omega [rad/s]";
  for (const char* g : {"G11", "G12", "G21", "G22"}) bode += fmt::format(",{0}_mag_dB,{0}_phase_deg", g);
  bode += ",lambda_min_herm,lambda_min_normalized\n";
  const std::vector<double> bode_phis{a.phis.front(), a.phis.back()};
  for (double phi : bode_phis)
    for (double mu : mus) {
      const StateSpace sys = mu_tip_linear_map(model, phi, mu, FlexJacobianForm::kConsistent, o.compensate_gravity);
      for (int i = 0; i < 400; ++i) {
        const double w = 1e-2 * std::pow(1e7, i / 399.0);
        const Eigen::MatrixXcd g = frequency_response(sys, {0.0, w});
        const double e = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXcd>(g + g.adjoint(), Eigen::EigenvaluesOnly).eigenvalues()(0);
        bode += fmt::format("{},{},{},{}", num(phi), num(p.nominal_length - p.winch_radius * phi), num(mu), num(w));
        for (int r = 0; r < 2; ++r)
          for (int c = 0; c < 2; ++c)
            bode += fmt::format(",{},{}", num(20 * std::log10(std::max(std::abs(g(r, c)), 1e-300))),
                                num(std::arg(g(r, c)) * 180 / std::numbers::pi));
        bode += fmt::format(",{},{}\n", num(e), num(e / g.norm()));
      }
    }
  write_file_atomically(dir / "bode.csv", bode);

  bool thesis_pr = true;
  for (double phi : a.phis)
    thesis_pr = thesis_pr && check_positive_real(mu_tip_linear_map(model, phi, kThesisMu, FlexJacobianForm::kConsistent,
                                                                   o.compensate_gravity), o.pr).positive_real;
  double dsym = 0.0;
  {
    const Eigen::MatrixXd d = model.damping_matrix().bottomRightCorner(p.modes, p.modes);
    dsym = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(0.5 * (d + d.transpose())).eigenvalues()(0);
  }
  std::string table = fmt::format(
      "mu-tip map tau_hat_c -> rhodot_mu linearised at {} hanging points l = {:g} .. {:g} m, trolley and winch "
      "free{}; PR test: lambda_min(G + G^H) on Re s = sigma (1e-4 x smallest nonzero |pole|), {} log-spaced "
      "frequencies in [{:g}, {:g}] rad/s plus the poles' neighbourhoods; mu grid of {} points on [0, 1], "
      "threshold refined by bisection\n",
      a.phis.size(), p.nominal_length - p.winch_radius * a.phis.front(), p.nominal_length - p.winch_radius * a.phis.back(),
      o.compensate_gravity ? ", gravity feedforward G_r(q) included" : "", o.pr.omega_points, o.pr.omega_min,
      o.pr.omega_max, o.mu_points);
  table += fmt::format("{:>6} {:>4} {:>14} {:>10} {:>12}\n", "mu", "PR", "min/|G|", "l [m]", "omega");
  for (const MuScanPoint& s : a.scan)
    table += fmt::format("{:>6.3f} {:>4} {:>14.4e} {:>10.4g} {:>12.5g}\n", s.mu, s.positive_real ? "yes" : "no",
                         s.min_normalized, p.nominal_length - p.winch_radius * s.phi_at_min, s.omega_at_min);
  if (std::isfinite(a.mu_max))
    table += fmt::format("mu_max = {:.6f}, mu_recommended = {:.6f} (margin {:g}); thesis mu = {:g}: {}\n", a.mu_max,
                         a.mu_recommended, a.margin, kThesisMu, thesis_pr ? "positive real" : "NOT positive real");
  else
    table += fmt::format("not positive real at mu = 0: no admissible mu{}\n",
                         dsym < 0 ? fmt::format(" (D_ee's symmetric part is indefinite, min eigenvalue {:.6g}: the "
                                                "plant is not passive; try --damping-ratio)", dsym)
                                  : "");
  toml::array phis, ls;
  for (double phi : a.phis) {
    phis.push_back(phi);
    ls.push_back(p.nominal_length - p.winch_radius * phi);
  }
  toml::table out{
      {"command", "mu"},
      {"scenario", sc.source},
      {"mu_max", a.mu_max},
      {"mu_recommended", a.mu_recommended},
      {"margin", a.margin},
      {"positive_real_at_mu_zero", a.scan.front().positive_real},
      {"thesis_mu", kThesisMu},
      {"thesis_mu_positive_real", thesis_pr},
      {"gravity_compensation", o.compensate_gravity},
      {"damping_override_ratio", args.damping_ratio},
      {"D_ee_symmetric_part_min_eig", dsym},
      {"hanging_phis_rad", phis},
      {"hanging_lengths_m", ls},
      {"method", "G(s) = C (sI - A)^-1 B of the linearisation at rest; PR iff no pole in Re s > sigma/2 and "
                 "lambda_min(G + G^H) >= -1e-8 |G|_F on Re s = sigma"},
  };
  finish(args, dir, out, table);
  return kExitFinished;
}

}  // namespace

int run_analyze(const AnalyzeArgs& args) {
  const Scenario sc = load_scenario(args.scenario);
  const fs::path dir = args.output_dir.empty()
                           ? fs::path("out") / "analysis" / fs::path(args.scenario).stem() / args.command
                           : fs::path(args.output_dir);
  if (args.command == "mass-bounds") return run_mass_bounds(args, sc, dir);
  if (args.command == "modes") return run_modes(args, sc, dir);
  if (args.command == "mu") return run_mu(args, sc, dir);
  throw std::invalid_argument(fmt::format("analyze: unknown analysis '{}': allowed are mass-bounds, modes, mu", args.command));
}

}  // namespace cranelab::app
