// Trajectories and controllers: QuinticTrajectory from a table of rows, and the scenario's law
// (make_controller) evaluated at numpy measurements.
#include <algorithm>

#include <fmt/format.h>

#include "common.h"
#include "cranelab/controller.h"
#include "cranelab/trajectory.h"

namespace cranelab::python {
namespace {

using namespace py::literals;

std::vector<TrajectorySegment> segments_from(const Array& table) {
  const Eigen::MatrixXd t =
      matrix_arg(table, "table", -1, 6, "rows [t_start, t_end, rho_i_x, rho_i_y, rho_f_x, rho_f_y]");
  std::vector<TrajectorySegment> rows;
  for (Eigen::Index i = 0; i < t.rows(); ++i) rows.push_back({t(i, 0), t(i, 1), {t(i, 2), t(i, 3)}, {t(i, 4), t(i, 5)}});
  if (rows.empty()) throw TrajectoryError("table: no rows; a trajectory needs at least one");
  return rows;
}

Eigen::MatrixXd table_of(const QuinticTrajectory& q) {
  const auto& s = q.segments();
  Eigen::MatrixXd t(static_cast<Eigen::Index>(s.size()), 6);
  for (std::size_t i = 0; i < s.size(); ++i)
    t.row(static_cast<Eigen::Index>(i)) << s[i].t_start, s[i].t_end, s[i].rho_i(0), s[i].rho_i(1), s[i].rho_f(0),
        s[i].rho_f(1);
  return t;
}

// The measurement checks the simulator makes before a run: equal sizes, and check_plant.
void check_measurement(const Controller& c, const Array& q, const Array& qdot, Eigen::VectorXd& qv,
                       Eigen::VectorXd& qdv) {
  qv = vector_arg(q, "q", -1);
  qdv = vector_arg(qdot, "qdot", qv.size(), "the size of q");
  if (qv.size() < 3) throw std::invalid_argument(fmt::format("q: {} entries; a measurement has 3 + plant modes", qv.size()));
  c.check_plant(static_cast<int>(qv.size()));
}

py::list channel_list(const std::vector<ChannelName>& names) {
  py::list out;
  for (const ChannelName& n : names) out.append(py::make_tuple(n.name, n.unit));
  return out;
}

}  // namespace

void bind_control(py::module_& m) {
  py::class_<TrajectoryPoint>(m, "TrajectoryPoint", doc::TrajectoryPoint)
      .def_readonly("pos", &TrajectoryPoint::pos, "rho_d [m], shape (2,) [horizontal, down].")
      .def_readonly("vel", &TrajectoryPoint::vel, "[m/s], shape (2,).")
      .def_readonly("acc", &TrajectoryPoint::acc, "[m/s^2], shape (2,).")
      .def_readonly("jerk", &TrajectoryPoint::jerk, "[m/s^3], shape (2,).")
      .def("__repr__", [](const TrajectoryPoint& p) {
        return fmt::format("TrajectoryPoint(pos=[{}, {}], vel=[{}, {}], acc=[{}, {}])", p.pos(0), p.pos(1), p.vel(0),
                           p.vel(1), p.acc(0), p.acc(1));
      });

  py::class_<QuinticTrajectory>(m, "QuinticTrajectory", doc::trajectory_h)
      .def(py::init([](const Array& table) { return QuinticTrajectory(segments_from(table)); }), py::arg("table"),
           with_note(doc::QuinticTrajectory_init,
                     "Python: table is an array (or nested list) of shape (rows, 6), rows [t_start, t_end, "
                     "rho_i_x, rho_i_y, rho_f_x, rho_f_y] as in [trajectory] table (Scenario.trajectory); "
                     "TrajectoryError (a ValueError) otherwise.")
               .c_str())
      .def("evaluate", &QuinticTrajectory::evaluate, py::arg("t"),
           with_note(doc::QuinticTrajectory_evaluate, "Python: returns a TrajectoryPoint (pos, vel, acc, jerk).").c_str())
      .def(
          "sample",
          [](const QuinticTrajectory& q, const Array& times) {
            const Eigen::VectorXd t = vector_arg(times, "times", -1);
            Eigen::MatrixXd pos(t.size(), 2), vel(t.size(), 2), acc(t.size(), 2), jerk(t.size(), 2);
            for (Eigen::Index i = 0; i < t.size(); ++i) {
              const TrajectoryPoint p = q.evaluate(t(i));
              pos.row(i) = p.pos.transpose();
              vel.row(i) = p.vel.transpose();
              acc.row(i) = p.acc.transpose();
              jerk.row(i) = p.jerk.transpose();
            }
            return py::dict("pos"_a = pos, "vel"_a = vel, "acc"_a = acc, "jerk"_a = jerk);
          },
          py::arg("times"),
          with_note(doc::QuinticTrajectory_evaluate,
                    "Python: evaluate() at every entry of a 1-D array of times; returns a dict of (n, 2) arrays "
                    "pos, vel, acc, jerk.")
              .c_str())
      .def_property_readonly("start_time", &QuinticTrajectory::start_time, "t_start of the first row [s].")
      .def_property_readonly("end_time", &QuinticTrajectory::end_time, "t_end of the last row [s].")
      .def_property_readonly("table", &table_of, "The rows, shape (rows, 6).")
      .def(
          "breakpoints",
          [](const QuinticTrajectory& q) {
            std::vector<double> out;
            q.append_breakpoints(out);
            return out;
          },
          with_note(doc::QuinticTrajectory_breakpoints, "Python: returns a list of times [s].").c_str());

  py::class_<Controller>(m, "Controller", doc::controller_h)
      .def_property_readonly("name", [](const Controller& c) { return std::string(c.name()); }, doc::Controller_name)
      .def_property_readonly("equation", [](const Controller& c) { return std::string(c.equation()); },
                             doc::Controller_equation)
      .def_property_readonly("has_passivity_theorem", &Controller::has_passivity_theorem,
                             doc::Controller_has_passivity_theorem)
      .def_property_readonly("state_size", &Controller::state_size, doc::Controller_state_size)
      .def_property_readonly(
          "state_names", [](const Controller& c) { return channel_list(c.state_names()); },
          "The states z as a list of (name, unit); the Result's columns of the same names.")
      .def_property_readonly(
          "diagnostic_names", [](const Controller& c) { return channel_list(c.diagnostic_names()); },
          with_note(doc::Controller_diagnostic_names, "Python: a list of (name, unit).").c_str())
      .def("check_plant", &Controller::check_plant, py::arg("plant_dof"),
           with_note(doc::Controller_check_plant, "Python: ValueError instead of std::invalid_argument.").c_str())
      .def(
          "initialize",
          [](const Controller& c, double t0, const Array& q, const Array& qdot) {
            Eigen::VectorXd qv, qdv;
            check_measurement(c, q, qdot, qv, qdv);
            Eigen::VectorXd z(c.state_size());
            c.initialize(t0, qv, qdv, z);
            return z;
          },
          py::arg("t0"), py::arg("q"), py::arg("qdot"),
          with_note(doc::Controller_initialize,
                    "Python: q, qdot are the plant's measurement (3 + plant modes entries each); returns z, "
                    "shape (state_size,).")
              .c_str())
      .def(
          "evaluate",
          [](const Controller& c, double t, const Array& q, const Array& qdot, const Array& z) {
            Eigen::VectorXd qv, qdv;
            check_measurement(c, q, qdot, qv, qdv);
            const Eigen::VectorXd zv = vector_arg(z, "z", c.state_size(), "state_size");
            Eigen::VectorXd zdot = Eigen::VectorXd::Zero(c.state_size());
            ControlOutput out;
            c.evaluate(t, qv, qdv, zv, zdot, out);
            return py::dict("u"_a = Eigen::Vector2d(out.u), "zdot"_a = zdot,
                            "passive_input"_a = Eigen::Vector2d(out.passive_input),
                            "passive_output"_a = Eigen::Vector2d(out.passive_output), "storage"_a = out.storage,
                            "diagnostics"_a = Eigen::VectorXd(out.diagnostics));
          },
          py::arg("t"), py::arg("q"), py::arg("qdot"), py::arg("z"),
          with_note(doc::Controller_evaluate,
                    fmt::format("Python: returns a dict ({}): u ({}), zdot, passive_input and passive_output ({}), "
                                "storage, diagnostics ({}).",
                                doc::ControlOutput, doc::ControlOutput_u, doc::ControlOutput_passive,
                                doc::ControlOutput_diagnostics))
              .c_str())
      .def(
          "breakpoints",
          [](const Controller& c) {
            std::vector<double> out;
            c.append_breakpoints(out);
            std::sort(out.begin(), out.end());
            return out;
          },
          with_note(doc::Controller_breakpoints, "Python: returns a sorted list of times [s].").c_str())
      .def("__repr__", [](const Controller& c) {
        return fmt::format("Controller(name='{}', equation='{}', state_size={})", c.name(), c.equation(), c.state_size());
      });

  m.def(
      "make_controller",
      [](const PyScenario& s) { return make_controller(s.scenario); }, py::arg("scenario"),
      with_note(doc::make_controller, "Python: None for an open-loop scenario.").c_str());
}

}  // namespace cranelab::python
