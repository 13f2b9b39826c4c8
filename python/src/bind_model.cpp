// CraneModel at numpy states: q, qdot of dof() = 3 + modes entries, u = [f, tau].
#include <fmt/format.h>

#include "common.h"
#include "cranelab/crane_model.h"
#include "cranelab/rigid_reduction.h"

namespace cranelab::python {
namespace {

Eigen::VectorXd coords(const CraneModel& model, const Array& a, const char* name) {
  return vector_arg(a, name, model.dof(), fmt::format("dof = 3 + modes = {}", model.dof()));
}

Eigen::Vector2d input(const Array& a) { return vector_arg(a, "u", 2, "[f, tau] in N, N m"); }

constexpr const char* kStateNote =
    "Python: q, qdot are 1-D arrays (or lists) of dof = 3 + modes numbers; u = [f, tau]. A wrong shape "
    "raises ValueError.";

std::string note(const char* doc, std::string_view returns) {
  return with_note(doc, fmt::format("{} Returns {}.", kStateNote, returns));
}

}  // namespace

void bind_model(py::module_& m) {
  py::class_<CableTension>(m, "CableTension", "Cable tension at both ends of the free span.")
      .def_readonly("winch", &CableTension::winch, doc::CableTension_winch)
      .def_readonly("payload", &CableTension::payload, doc::CableTension_payload)
      .def("__repr__", [](const CableTension& t) {
        return fmt::format("CableTension(winch={}, payload={})", t.winch, t.payload);
      });

  py::class_<HangingEquilibrium>(m, "HangingEquilibrium", doc::CraneModel_hanging_equilibrium)
      .def_readonly("q", &HangingEquilibrium::q, doc::HangingEquilibrium_q)
      .def_readonly("holding_torque", &HangingEquilibrium::holding_torque, doc::HangingEquilibrium_holding_torque)
      .def_readonly("payload_tension", &HangingEquilibrium::payload_tension, doc::HangingEquilibrium_payload_tension)
      .def("__repr__", [](const HangingEquilibrium& h) {
        return fmt::format("HangingEquilibrium(q={}, holding_torque={}, payload_tension={})",
                           py::repr(py::cast(h.q)).cast<std::string>(), h.holding_torque, h.payload_tension);
      });

  py::class_<CraneModel> model(m, "CraneModel", doc::crane_model_h);
  model
      .def(py::init([](const py::object& params) { return CraneModel(params_from(params)); }), py::arg("params"),
           with_note(doc::CraneModel_init,
                     "Python: params is a CraneParams, a Scenario (its plant), a CraneModel or a dict of "
                     "[plant] keys; invalid values raise ValueError.")
               .c_str())
      .def_property_readonly(
          "params", [](const CraneModel& c) { return c.params(); }, "The plant parameters (a copy).")
      .def_property_readonly("modes", &CraneModel::modes, doc::CraneParams_modes)
      .def_property_readonly("dof", &CraneModel::dof, "3 + modes: entries of q and of qdot.")
      .def_property_readonly("state_size", &CraneModel::state_size, "2 dof: entries of x = [q, qdot].")
      .def_property_readonly("mass_per_length", &CraneModel::mass_per_length, doc::CraneModel_mass_per_length)
      .def_property_readonly("axial_stiffness", &CraneModel::axial_stiffness, doc::CraneModel_axial_stiffness)
      .def_property_readonly(
          "damping_matrix", [](const CraneModel& c) { return Eigen::MatrixXd(c.damping_matrix()); },
          with_note(doc::CraneModel_damping_matrix, "Python: a (dof, dof) array.").c_str())
      .def(
          "hoist_length", [](const CraneModel& c, const Array& q) { return c.hoist_length(coords(c, q, "q")); },
          py::arg("q"), note(doc::CraneModel_hoist_length, "a float").c_str())
      .def(
          "mass_matrix",
          [](const CraneModel& c, const Array& q) {
            Eigen::MatrixXd out(c.dof(), c.dof());
            CraneModel::Workspace ws = c.make_workspace();
            c.mass_matrix(coords(c, q, "q"), out, ws);
            return out;
          },
          py::arg("q"), note(doc::CraneModel_mass_matrix, "a (dof, dof) array").c_str())
      .def(
          "mass_matrix_rate",
          [](const CraneModel& c, const Array& q, const Array& qdot) {
            Eigen::MatrixXd out(c.dof(), c.dof());
            CraneModel::Workspace ws = c.make_workspace();
            c.mass_matrix_rate(coords(c, q, "q"), coords(c, qdot, "qdot"), out, ws);
            return out;
          },
          py::arg("q"), py::arg("qdot"), note(doc::CraneModel_mass_matrix_rate, "a (dof, dof) array").c_str())
      .def(
          "mass_matrix_second_rate",
          [](const CraneModel& c, const Array& q, const Array& v, const Array& w) {
            Eigen::MatrixXd out(c.dof(), c.dof());
            c.mass_matrix_second_rate(coords(c, q, "q"), coords(c, v, "v"), coords(c, w, "w"), out);
            return out;
          },
          py::arg("q"), py::arg("v"), py::arg("w"),
          note(doc::CraneModel_mass_matrix_second_rate, "a (dof, dof) array").c_str())
      .def(
          "stiffness_matrix",
          [](const CraneModel& c, const Array& q) {
            Eigen::MatrixXd out(c.dof(), c.dof());
            c.stiffness_matrix(coords(c, q, "q"), out);
            return out;
          },
          py::arg("q"), note(doc::CraneModel_stiffness_matrix, "a (dof, dof) array").c_str())
      .def(
          "nonlinear_forces",
          [](const CraneModel& c, const Array& q, const Array& qdot) {
            Eigen::VectorXd out(c.dof());
            CraneModel::Workspace ws = c.make_workspace();
            c.nonlinear_forces(coords(c, q, "q"), coords(c, qdot, "qdot"), out, ws);
            return out;
          },
          py::arg("q"), py::arg("qdot"), note(doc::CraneModel_nonlinear_forces, "an array of dof").c_str())
      .def(
          "forward_dynamics",
          [](const CraneModel& c, const Array& q, const Array& qdot, const Array& u) {
            Eigen::VectorXd out(c.dof());
            CraneModel::Workspace ws = c.make_workspace();
            c.forward_dynamics(coords(c, q, "q"), coords(c, qdot, "qdot"), input(u), out, ws);
            return out;
          },
          py::arg("q"), py::arg("qdot"), py::arg("u") = py::make_tuple(0.0, 0.0),
          note(doc::CraneModel_forward_dynamics, "qddot, an array of dof").c_str())
      .def(
          "kinetic_energy",
          [](const CraneModel& c, const Array& q, const Array& qdot) {
            CraneModel::Workspace ws = c.make_workspace();
            return c.kinetic_energy(coords(c, q, "q"), coords(c, qdot, "qdot"), ws);
          },
          py::arg("q"), py::arg("qdot"), note("T(q, qdot) = 1/2 qdot' M(q) qdot [J].", "a float").c_str())
      .def(
          "elastic_energy", [](const CraneModel& c, const Array& q) { return c.elastic_energy(coords(c, q, "q")); },
          py::arg("q"), note(doc::CraneModel_elastic_energy, "a float [J]").c_str())
      .def(
          "gravity_energy", [](const CraneModel& c, const Array& q) { return c.gravity_energy(coords(c, q, "q")); },
          py::arg("q"), note(doc::CraneModel_gravity_energy, "a float [J]").c_str())
      .def(
          "potential_energy", [](const CraneModel& c, const Array& q) { return c.potential_energy(coords(c, q, "q")); },
          py::arg("q"), note("V(q) = elastic_energy(q) + gravity_energy(q) [J].", "a float").c_str())
      .def(
          "total_energy",
          [](const CraneModel& c, const Array& q, const Array& qdot) {
            CraneModel::Workspace ws = c.make_workspace();
            const Eigen::VectorXd qv = coords(c, q, "q");
            return c.kinetic_energy(qv, coords(c, qdot, "qdot"), ws) + c.potential_energy(qv);
          },
          py::arg("q"), py::arg("qdot"),
          note("E = kinetic_energy(q, qdot) + potential_energy(q) [J] (the simulator's energy column).", "a float")
              .c_str())
      .def(
          "input_power",
          [](const CraneModel& c, const Array& qdot, const Array& u) {
            return c.input_power(coords(c, qdot, "qdot"), input(u));
          },
          py::arg("qdot"), py::arg("u"), note(doc::CraneModel_input_power, "a float [W]").c_str())
      .def(
          "dissipation_power",
          [](const CraneModel& c, const Array& qdot) { return c.dissipation_power(coords(c, qdot, "qdot")); },
          py::arg("qdot"), note(doc::CraneModel_dissipation_power, "a float [W]").c_str())
      .def(
          "payload_position",
          [](const CraneModel& c, const Array& q) { return Eigen::Vector2d(c.payload_position(coords(c, q, "q"))); },
          py::arg("q"), note(doc::CraneModel_payload_position, "an array of 2 [m]").c_str())
      .def(
          "payload_velocity",
          [](const CraneModel& c, const Array& q, const Array& qdot) {
            return Eigen::Vector2d(c.payload_velocity(coords(c, q, "q"), coords(c, qdot, "qdot")));
          },
          py::arg("q"), py::arg("qdot"), note(doc::CraneModel_payload_velocity, "an array of 2 [m/s]").c_str())
      .def(
          "tension",
          [](const CraneModel& c, const Array& q, const Array& qdot, const Array& qddot) {
            return c.tension(coords(c, q, "q"), coords(c, qdot, "qdot"), coords(c, qddot, "qddot"));
          },
          py::arg("q"), py::arg("qdot"), py::arg("qddot"),
          note(doc::CraneModel_tension, "a CableTension (winch, payload) [N]").c_str())
      .def("hanging_equilibrium", &CraneModel::hanging_equilibrium, py::arg("phi"),
           with_note(doc::CraneModel_hanging_equilibrium, "Python: returns a HangingEquilibrium.").c_str())
      .def("modal_damping_matrix", &CraneModel::modal_damping_matrix, py::arg("zeta"), py::arg("free_length"),
           with_note(doc::CraneModel_modal_damping_matrix, "Python: returns a (modes, modes) array.").c_str())
      .def("__repr__", [](const CraneModel& c) {
        return fmt::format("CraneModel(modes={}, dof={}, payload_mass={}, nominal_length={})", c.modes(),
                           c.dof(), c.params().payload_mass, c.params().nominal_length);
      });

  m.def(
      "rigid_reduction",
      [](const py::object& params, double phi, double theta, const Array& qdot) {
        const RigidReduction r = rigid_reduction(params_from(params), phi, theta,
                                                 vector_arg(qdot, "qdot", 3, "[xdot_a, phidot, thetadot]"));
        py::dict d;
        d["mass"] = r.mass;
        d["c_non"] = r.c_non;
        d["g_non"] = r.g_non;
        d["m_bar"] = r.m_bar;
        d["b_bar"] = r.b_bar;
        d["c_bar"] = r.c_bar;
        d["g_bar"] = r.g_bar;
        return d;
      },
      py::arg("params"), py::arg("phi"), py::arg("theta"), py::arg("qdot"),
      with_note(doc::rigid_reduction_h,
                fmt::format("{}\n\nPython: params as for CraneModel; qdot = [xdot_a, phidot, thetadot]. Returns a "
                            "dict of arrays: mass, c_non (3 x 3), g_non (3), m_bar, b_bar (2 x 2), c_bar, g_bar (2).",
                            doc::rigid_reduction))
          .c_str());
}

}  // namespace cranelab::python
