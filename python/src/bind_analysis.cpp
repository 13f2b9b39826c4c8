// The analyses of include/cranelab/analysis/ (docs/analysis.md): mass bounds, linearisation, modes,
// positive realness and the choice of mu. Results are dicts of floats and numpy arrays; the long
// computations run with the GIL released.
#include <complex>
#include <optional>

#include <fmt/format.h>
#include <pybind11/complex.h>

#include "common.h"
#include "cranelab/analysis/linearize.h"
#include "cranelab/analysis/mass_bounds.h"
#include "cranelab/analysis/modal_analysis.h"
#include "cranelab/analysis/positive_real.h"
#include "cranelab/crane_model.h"

namespace cranelab::python {
namespace {

using namespace py::literals;

// A model argument: a CraneModel, or anything params_from() takes (built here, kept by the holder).
struct ModelArg {
  std::optional<CraneModel> owned;
  const CraneModel* model = nullptr;
  explicit ModelArg(const py::object& obj) {
    if (py::isinstance<CraneModel>(obj)) {
      model = &obj.cast<const CraneModel&>();
    } else {
      owned.emplace(params_from(obj));
      model = &*owned;
    }
  }
  const CraneModel& operator*() const { return *model; }
};

Eigen::VectorXd coords(const CraneModel& model, const Array& a, const char* name) {
  return vector_arg(a, name, model.dof(), fmt::format("dof = 3 + modes = {}", model.dof()));
}

// qdot, or zeros (at rest) when None.
Eigen::VectorXd rates(const CraneModel& model, const std::optional<Array>& qdot) {
  return qdot ? coords(model, *qdot, "qdot") : Eigen::VectorXd::Zero(model.dof());
}

py::dict extreme(const ExtremeEigenvalue& e) {
  return py::dict("value"_a = e.value, "theta"_a = e.theta, "phi"_a = e.phi);
}

FlexJacobianForm flex_form(const std::string& name) {
  if (name == "consistent") return FlexJacobianForm::kConsistent;
  if (name == "printed") return FlexJacobianForm::kPrinted;
  throw std::invalid_argument(fmt::format("form = '{}': allowed are consistent, printed", name));
}

py::dict linear_model_dict(const LinearModel& l) {
  return py::dict("a"_a = l.a, "b"_a = l.b, "states"_a = l.states, "inputs"_a = l.inputs,
                  "coordinates"_a = l.coordinates, "trolley"_a = to_string(l.trolley), "winch"_a = to_string(l.winch));
}

constexpr const char* kModelNote =
    "Python: model is a CraneModel, or a CraneParams, Scenario or dict of [plant] keys (a CraneModel is built).";

PositiveRealOptions pr_options(double sigma, double omega_min, double omega_max, int omega_points, double tolerance) {
  PositiveRealOptions o;
  o.sigma = sigma;
  o.omega_min = omega_min;
  o.omega_max = omega_max;
  o.omega_points = omega_points;
  o.tolerance = tolerance;
  return o;
}

std::string pr_options_doc() {
  return fmt::format(
      "Options (PositiveRealOptions): sigma ({}); omega_min, omega_max [rad/s]; omega_points ({}); tolerance ({}).",
      doc::PositiveRealOptions_sigma, doc::PositiveRealOptions_omega_points, doc::PositiveRealOptions_tolerance);
}

}  // namespace

void bind_analysis(py::module_& m) {
  // ---- mass bounds ----------------------------------------------------------------------------------
  const MassBoundsOptions mb;
  m.def(
      "mass_bounds",
      [](const py::object& params, int theta_points, int phi_points, bool refine) {
        const CraneParams p = params_from(params);
        MassBoundsOptions o;
        o.theta_points = theta_points;
        o.phi_points = phi_points;
        o.refine = refine;
        o.validate();
        MassBounds b;
        {
          py::gil_scoped_release release;
          b = compute_mass_bounds(p, o);
        }
        return py::dict("min_eig_mbar"_a = extreme(b.min_eig_mbar),
                        "max_eig_dmbar_dtheta"_a = extreme(b.max_eig_dmbar_dtheta),
                        "min_eig_dmbar_dtheta"_a = extreme(b.min_eig_dmbar_dtheta),
                        "max_eig_dmbar_dphi"_a = extreme(b.max_eig_dmbar_dphi),
                        "min_eig_dmbar_dphi"_a = extreme(b.min_eig_dmbar_dphi),
                        "max_eig_dmrho_dtheta"_a = extreme(b.max_eig_dmrho_dtheta),
                        "min_eig_dmrho_dtheta"_a = extreme(b.min_eig_dmrho_dtheta),
                        "max_eig_dmrho_dphi"_a = extreme(b.max_eig_dmrho_dphi),
                        "min_eig_dmrho_dphi"_a = extreme(b.min_eig_dmrho_dphi), "delta_theta"_a = b.delta_theta,
                        "delta_phi"_a = b.delta_phi, "delta_theta_rho"_a = b.delta_theta_rho,
                        "delta_phi_rho"_a = b.delta_phi_rho, "evaluations"_a = b.evaluations);
      },
      py::arg("params"), py::arg("theta_points") = mb.theta_points, py::arg("phi_points") = mb.phi_points,
      py::arg("refine") = mb.refine,
      with_note(doc::mass_bounds_h,
                fmt::format("Python: compute_mass_bounds(params, options). params as for CraneModel. Options: "
                            "theta_points ({}), phi_points ({}), refine ({}).\nReturns a dict: min_eig_mbar and the "
                            "eight max_/min_eig_d* extremes, each {{value, theta, phi}}; delta_theta, delta_phi, "
                            "delta_theta_rho, delta_phi_rho ({}); evaluations ({}).",
                            doc::MassBoundsOptions_theta_points, doc::MassBoundsOptions_phi_points,
                            doc::MassBoundsOptions_refine, doc::MassBounds_deltas, doc::MassBounds_evaluations))
          .c_str());
  m.def(
      "mass_matrix_derivatives",
      [](const py::object& params, double phi, double theta) {
        const MassMatrixDerivatives d = mass_matrix_derivatives(params_from(params), phi, theta);
        return py::dict("m_bar"_a = d.m_bar, "d_theta"_a = d.d_theta, "d_phi"_a = d.d_phi);
      },
      py::arg("params"), py::arg("phi"), py::arg("theta"),
      with_note(doc::MassMatrixDerivatives, "Python: returns a dict of 2 x 2 arrays m_bar, d_theta, d_phi.").c_str());
  m.def(
      "mass_bounds_at",
      [](const py::object& params, double phi, double theta) {
        const MassBoundsPoint e = mass_bounds_at(params_from(params), phi, theta);
        return py::dict("min_eig_mbar"_a = e.min_eig_mbar, "eig_dmbar_dtheta"_a = Eigen::Vector2d(e.eig_dmbar_dtheta),
                        "eig_dmbar_dphi"_a = Eigen::Vector2d(e.eig_dmbar_dphi),
                        "eig_dmrho_dtheta"_a = Eigen::Vector2d(e.eig_dmrho_dtheta),
                        "eig_dmrho_dphi"_a = Eigen::Vector2d(e.eig_dmrho_dphi));
      },
      py::arg("params"), py::arg("phi"), py::arg("theta"),
      with_note(doc::MassBoundsPoint, "Python: returns a dict (eigenvalue pairs as arrays of 2).").c_str());
  m.def(
      "mass_bounds_theta_grid",
      [](int theta_points) {
        MassBoundsOptions o;
        o.theta_points = theta_points;
        o.validate();
        return mass_bounds_theta_grid(o);
      },
      py::arg("theta_points") = mb.theta_points, doc::mass_bounds_grid);
  m.def(
      "mass_bounds_phi_grid",
      [](const py::object& params, int phi_points) {
        MassBoundsOptions o;
        o.phi_points = phi_points;
        o.validate();
        return mass_bounds_phi_grid(params_from(params), o);
      },
      py::arg("params"), py::arg("phi_points") = mb.phi_points, doc::mass_bounds_grid);
  m.def(
      "to_rho_coordinates",
      [](const Array& mat, double winch_radius) {
        return to_rho_coordinates(Eigen::Matrix2d(matrix_arg(mat, "m", 2, 2)), winch_radius);
      },
      py::arg("m"), py::arg("winch_radius"), doc::to_rho_coordinates);

  // ---- linearisation and modes ---------------------------------------------------------------------
  py::class_<LinearModel>(m, "LinearModel", doc::LinearModel)
      .def_readonly("a", &LinearModel::a, "A, shape (n, n).")
      .def_readonly("b", &LinearModel::b, "B, shape (n, inputs).")
      .def_readonly("states", &LinearModel::states, "State names, e.g. x_a, phi, ..., xdot_a, ...")
      .def_readonly("inputs", &LinearModel::inputs, "Input names: f, tau, xddot_a, phiddot.")
      .def_readonly("coordinates", &LinearModel::coordinates, "The retained generalised coordinates (indices into q).")
      .def_property_readonly("trolley", [](const LinearModel& l) { return to_string(l.trolley); }, "free, held or clamped.")
      .def_property_readonly("winch", [](const LinearModel& l) { return to_string(l.winch); }, "free, held or clamped.")
      .def("to_dict", &linear_model_dict, "a, b, states, inputs, coordinates, trolley, winch as a dict.")
      .def("__repr__", [](const LinearModel& l) {
        return fmt::format("LinearModel(states={}, inputs={}, trolley='{}', winch='{}')", l.a.rows(), l.b.cols(),
                           to_string(l.trolley), to_string(l.winch));
      });

  m.def(
      "potential_hessian",
      [](const py::object& model, const Array& q) {
        const ModelArg c(model);
        return potential_hessian(*c, coords(*c, q, "q"));
      },
      py::arg("model"), py::arg("q"), with_note(doc::potential_hessian, kModelNote).c_str());
  m.def(
      "linearize_second_order",
      [](const py::object& model, const Array& q, const std::optional<Array>& qdot, const Array& u) {
        const ModelArg c(model);
        const Eigen::VectorXd qv = coords(*c, q, "q"), qdv = rates(*c, qdot);
        const Eigen::Vector2d uv = vector_arg(u, "u", 2, "[f, tau]");
        SecondOrderLinearization l;
        {
          py::gil_scoped_release release;
          l = linearize_second_order(*c, qv, qdv, uv);
        }
        return py::dict("mass"_a = l.mass, "damping"_a = l.damping, "stiffness"_a = l.stiffness, "input"_a = l.input,
                        "qddot"_a = l.qddot);
      },
      py::arg("model"), py::arg("q"), py::arg("qdot") = py::none(), py::arg("u") = py::make_tuple(0.0, 0.0),
      with_note(doc::linearize_h, fmt::format("Python: linearize_second_order(model, q, qdot=None (at rest), u=(0, 0)); {} Returns a dict: "
                                              "mass, damping, stiffness (dof x dof), input (dof x 2), qddot (dof).",
                                              kModelNote))
          .c_str());
  m.def(
      "linearize",
      [](const py::object& model, const Array& q, const std::optional<Array>& qdot, const Array& u,
         const std::string& trolley, const std::string& winch) {
        const ModelArg c(model);
        const Eigen::VectorXd qv = coords(*c, q, "q"), qdv = rates(*c, qdot);
        const Eigen::Vector2d uv = vector_arg(u, "u", 2, "[f, tau]");
        const BoundaryCondition bt = boundary_condition_from_string(trolley), bw = boundary_condition_from_string(winch);
        py::gil_scoped_release release;
        return linearize(*c, qv, qdv, uv, bt, bw);
      },
      py::arg("model"), py::arg("q"), py::arg("qdot") = py::none(), py::arg("u") = py::make_tuple(0.0, 0.0),
      py::arg("trolley") = "free", py::arg("winch") = "free",
      with_note(doc::linearize,
                fmt::format("{}\n\nPython: qdot=None is rest; trolley and winch are 'free', 'held' or 'clamped' "
                            "(linearize_second_order's docstring has their meaning). {} Returns a LinearModel.",
                            doc::LinearModel, kModelNote))
          .c_str());
  py::class_<StateSpace>(m, "StateSpace", "G(s) = C (sI - A)^-1 B + D.")
      .def(py::init([](const Array& a, const Array& b, const Array& c, const std::optional<Array>& d) {
             StateSpace s;
             s.a = matrix_arg(a, "a", -1, -1);
             if (s.a.rows() != s.a.cols()) throw std::invalid_argument("a: must be square");
             s.b = matrix_arg(b, "b", s.a.rows(), -1, "n = a.shape[0] rows");
             s.c = matrix_arg(c, "c", -1, s.a.rows(), "n = a.shape[0] columns");
             if (d && d->size() > 0) s.d = matrix_arg(*d, "d", s.c.rows(), s.b.cols(), "outputs x inputs");
             return s;
           }),
           py::arg("a"), py::arg("b"), py::arg("c"), py::arg("d") = py::none())
      .def_readonly("a", &StateSpace::a)
      .def_readonly("b", &StateSpace::b)
      .def_readonly("c", &StateSpace::c)
      .def_readonly("d", &StateSpace::d, "(0, 0) when absent.")
      .def(
          "frequency_response", [](const StateSpace& s, std::complex<double> z) { return frequency_response(s, z); },
          py::arg("s"), "G(s) at one complex s, a complex (outputs, inputs) array.");

  m.def(
      "modal_analysis",
      [](const LinearModel& lin, double zero_tolerance) {
        ModalResult r;
        {
          py::gil_scoped_release release;
          r = modal_analysis(lin, zero_tolerance);
        }
        py::list modes;
        Eigen::VectorXd freq(static_cast<Eigen::Index>(r.modes.size())), zeta(freq.size());
        for (std::size_t k = 0; k < r.modes.size(); ++k) {
          const Mode& md = r.modes[k];
          modes.append(py::dict("eigenvalue"_a = md.eigenvalue, "frequency_rad_s"_a = md.frequency_rad_s,
                                "damping_ratio"_a = md.damping_ratio, "shape"_a = md.shape));
          freq(static_cast<Eigen::Index>(k)) = md.frequency_rad_s;
          zeta(static_cast<Eigen::Index>(k)) = md.damping_ratio;
        }
        return py::dict("modes"_a = modes, "frequencies_rad_s"_a = freq, "damping_ratios"_a = zeta,
                        "real_poles"_a = r.real_poles, "zero_eigenvalues"_a = r.zero_eigenvalues);
      },
      py::arg("linear_model"), py::arg("zero_tolerance") = 0.0,
      with_note(fmt::format("{}\n\n{}", doc::modal_analysis_h, doc::modal_analysis),
                fmt::format("Python: returns a dict: modes, a list of {{eigenvalue ({}), frequency_rad_s ({}), "
                            "damping_ratio ({}), shape ({})}}; frequencies_rad_s and damping_ratios as arrays; "
                            "real_poles ({}); zero_eigenvalues ({}).",
                            doc::Mode_eigenvalue, doc::Mode_frequency_rad_s, doc::Mode_damping_ratio, doc::Mode_shape,
                            doc::ModalResult_real_poles, doc::ModalResult_zero_eigenvalues))
          .c_str());
  m.def(
      "axial_continuum_frequencies",
      [](const py::object& params, double free_length, int count) {
        return axial_continuum_frequencies(params_from(params), free_length, count);
      },
      py::arg("params"), py::arg("free_length"), py::arg("count"),
      with_note(doc::axial_continuum_frequencies, "Python: returns a list of floats [rad/s].").c_str());

  // ---- positive realness and mu ------------------------------------------------------------------
  const PositiveRealOptions pr;
  m.def(
      "check_positive_real",
      [](const StateSpace& sys, double sigma, double omega_min, double omega_max, int omega_points, double tolerance) {
        const PositiveRealOptions o = pr_options(sigma, omega_min, omega_max, omega_points, tolerance);
        PositiveRealResult r;
        {
          py::gil_scoped_release release;
          r = check_positive_real(sys, o);
        }
        return py::dict("positive_real"_a = r.positive_real, "unstable"_a = r.unstable,
                        "min_eigenvalue"_a = r.min_eigenvalue, "omega_at_min"_a = r.omega_at_min,
                        "min_normalized"_a = r.min_normalized, "omega_at_min_normalized"_a = r.omega_at_min_normalized,
                        "sigma"_a = r.sigma);
      },
      py::arg("sys"), py::arg("sigma") = pr.sigma, py::arg("omega_min") = pr.omega_min,
      py::arg("omega_max") = pr.omega_max, py::arg("omega_points") = pr.omega_points,
      py::arg("tolerance") = pr.tolerance,
      with_note(doc::positive_real_h,
                fmt::format("Python: check_positive_real(sys, options) for a StateSpace. {}\nReturns a dict: "
                            "positive_real, unstable ({}), min_eigenvalue ({}), omega_at_min, min_normalized ({}), "
                            "omega_at_min_normalized, sigma.",
                            pr_options_doc(), doc::PositiveRealResult_unstable, doc::PositiveRealResult_min_eigenvalue,
                            doc::PositiveRealResult_min_normalized))
          .c_str());
  m.def(
      "mu_tip_linear_map",
      [](const py::object& model, double phi, double mu, const std::string& form, bool compensate_gravity) {
        const ModelArg c(model);
        return mu_tip_linear_map(*c, phi, mu, flex_form(form), compensate_gravity);
      },
      py::arg("model"), py::arg("phi"), py::arg("mu"), py::arg("form") = "consistent",
      py::arg("compensate_gravity") = false,
      with_note(doc::mu_tip_linear_map,
                fmt::format("Python: form is 'consistent' or 'printed' ({}). {} Returns a StateSpace.",
                            doc::FlexJacobianForm, kModelNote))
          .c_str());
  const MuAnalysisOptions mo;
  m.def(
      "analyze_mu",
      [](const py::object& model, int length_points, double min_length, int mu_points, double margin,
         bool compensate_gravity, double sigma, double omega_min, double omega_max, int omega_points, double tolerance) {
        const ModelArg c(model);
        MuAnalysisOptions o;
        o.length_points = length_points;
        o.min_length = min_length;
        o.mu_points = mu_points;
        o.margin = margin;
        o.compensate_gravity = compensate_gravity;
        o.pr = pr_options(sigma, omega_min, omega_max, omega_points, tolerance);
        MuAnalysis a;
        {
          py::gil_scoped_release release;
          a = analyze_mu(*c, o);
        }
        const auto n = static_cast<Eigen::Index>(a.scan.size());
        Eigen::VectorXd mu(n), min_eig(n), min_norm(n), phi_at(n), omega_at(n);
        py::list pr_flags;
        for (Eigen::Index k = 0; k < n; ++k) {
          const MuScanPoint& p = a.scan[static_cast<std::size_t>(k)];
          mu(k) = p.mu;
          min_eig(k) = p.min_eigenvalue;
          min_norm(k) = p.min_normalized;
          phi_at(k) = p.phi_at_min;
          omega_at(k) = p.omega_at_min;
          pr_flags.append(p.positive_real);
        }
        py::dict scan("mu"_a = mu, "min_eigenvalue"_a = min_eig, "min_normalized"_a = min_norm,
                      "phi_at_min"_a = phi_at, "omega_at_min"_a = omega_at,
                      "positive_real"_a = py::module_::import("numpy").attr("array")(pr_flags, "dtype"_a = "bool"));
        return py::dict("phis"_a = a.phis, "scan"_a = scan, "mu_max"_a = a.mu_max, "mu_recommended"_a = a.mu_recommended,
                        "margin"_a = a.margin);
      },
      py::arg("model"), py::arg("length_points") = mo.length_points, py::arg("min_length") = mo.min_length,
      py::arg("mu_points") = mo.mu_points, py::arg("margin") = mo.margin,
      py::arg("compensate_gravity") = mo.compensate_gravity, py::arg("sigma") = mo.pr.sigma,
      py::arg("omega_min") = mo.pr.omega_min, py::arg("omega_max") = mo.pr.omega_max,
      py::arg("omega_points") = mo.pr.omega_points, py::arg("tolerance") = mo.pr.tolerance,
      with_note(doc::positive_real_h,
                fmt::format("Python: analyze_mu(model, options). {} Options (MuAnalysisOptions): length_points ({}), "
                            "min_length ({}), mu_points ({}), margin ({}), compensate_gravity ({}); {}\nReturns a dict: "
                            "phis (the hanging points [rad]), scan (arrays over ascending mu: mu, min_eigenvalue, "
                            "min_normalized, phi_at_min, omega_at_min, positive_real), mu_max ({}), mu_recommended "
                            "({}), margin.",
                            kModelNote, doc::MuAnalysisOptions_length_points, doc::MuAnalysisOptions_min_length,
                            doc::MuAnalysisOptions_mu_points, doc::MuAnalysisOptions_margin,
                            doc::MuAnalysisOptions_compensate_gravity, pr_options_doc(), doc::MuAnalysis_mu_max,
                            doc::MuAnalysis_mu_recommended))
          .c_str());
}

}  // namespace cranelab::python
