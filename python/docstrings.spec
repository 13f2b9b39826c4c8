# Docstrings of the Python module, taken from the header comments (scripts/extract_docstrings.py).
# KEY | HEADER (under include/cranelab/) | DECLARATION ('@file', or the start of its code; 'SCOPE >> DECL' for the
# first DECL after the line SCOPE)
# A declaration that is missing, ambiguous or has no comment fails the build: fix the header or this list.

# ---- scenarios --------------------------------------------------------------------------------
scenario_h                      | scenario.h          | @file
scenario_table_h                | scenario_table.h    | @file
initial_state                   | scenario.h          | void initial_state(
make_controller                 | scenario.h          | std::unique_ptr<Controller> make_controller(
simulate_scenario               | scenario.h          | SimulationResult simulate_scenario(
ControllerSpec                  | scenario.h          | struct ControllerSpec {
ControllerSpec_law              | scenario.h          | struct ControllerSpec >> std::string law;
ControllerSpec_design           | scenario.h          | struct ControllerSpec >> CraneParams design;
InitialCondition_kind           | scenario.h          | enum class Kind { kState, kHangingEquilibrium, kTrajectoryStart };
InitialCondition_q              | scenario.h          | Eigen::VectorXd q, qdot;
InitialCondition_phi            | scenario.h          | struct InitialCondition >> double phi
Scenario_name                   | scenario.h          | struct Scenario >> std::string name;
Scenario_source                 | scenario.h          | struct Scenario >> std::string source;
Scenario_description            | scenario.h          | struct Scenario >> std::string description;
Scenario_trajectory             | scenario.h          | struct Scenario >> std::vector<TrajectorySegment> trajectory;
Scenario_stretch                | scenario.h          | struct Scenario >> StretchModel stretch
Scenario_loop                   | scenario.h          | struct Scenario >> ClosedLoopOptions loop;
OutputOptions_directory         | scenario.h          | struct OutputOptions >> std::string directory;

# ---- simulation -------------------------------------------------------------------------------
simulator_h                     | simulator.h         | @file
Simulator_run                   | simulator.h         | SimulationResult run(
SimulationOptions_duration      | simulator.h         | struct SimulationOptions >> double duration
SimulationOptions_output_interval | simulator.h       | struct SimulationOptions >> double output_interval
SimulationOptions_min_hoist_length | simulator.h      | struct SimulationOptions >> double min_hoist_length
SimulationOptions_slack_tension | simulator.h         | struct SimulationOptions >> double slack_tension
TimeSeries                      | simulator.h         | struct TimeSeries {
SimulationResult_reason         | simulator.h         | struct SimulationResult >> std::string reason;
SimulationResult_final_time     | simulator.h         | struct SimulationResult >> double final_time
SimulationResult_final_state    | simulator.h         | struct SimulationResult >> Eigen::VectorXd final_state;
SimulationResult_metrics        | simulator.h         | struct SimulationResult >> std::vector<std::pair<std::string, double>> metrics;
ControlMode                     | simulator.h         | enum class ControlMode {
SensingOptions                  | simulator.h         | struct SensingOptions {
IntegratorStats_steps           | integrator.h        | struct IntegratorStats >> long steps
IntegratorStats_rejected_steps  | integrator.h        | struct IntegratorStats >> long rejected_steps
IntegratorStats_rhs_evaluations | integrator.h        | struct IntegratorStats >> long rhs_evaluations
parse_integrator_kind           | integrator.h        | IntegratorKind parse_integrator_kind(
IntegratorOptions_rtol          | integrator.h        | struct IntegratorOptions >> double rtol
IntegratorOptions_atol          | integrator.h        | struct IntegratorOptions >> double atol
write_results                   | output_writer.h     | void write_results(
format_timeseries_csv           | output_writer.h     | std::string format_timeseries_csv(
format_summary_json             | output_writer.h     | std::string format_summary_json(

# ---- plant ------------------------------------------------------------------------------------
crane_params_h                  | crane_params.h      | @file
CraneParams_validate            | crane_params.h      | void validate() const;
CraneParams_modes               | crane_params.h      | int modes = 2;
CraneParams_basis               | crane_params.h      | RitzBasisKind basis
CraneParams_cable_damping       | crane_params.h      | Eigen::MatrixXd cable_damping;
CraneParams_cable_damping_ratio | crane_params.h      | double cable_damping_ratio
CraneParams_cable_damping_length | crane_params.h     | double cable_damping_length
CraneParams_allow_indefinite_damping | crane_params.h | bool allow_indefinite_damping
CraneParams_cable_area          | crane_params.h      | double cable_area() const;
CraneParams_cable_mass_per_length | crane_params.h    | double cable_mass_per_length() const;
crane_model_h                   | crane_model.h       | @file
CraneModel_init                 | crane_model.h       | explicit CraneModel(CraneParams params);
CraneModel_hoist_length         | crane_model.h       | double hoist_length(
CraneModel_mass_per_length      | crane_model.h       | double mass_per_length()
CraneModel_axial_stiffness      | crane_model.h       | double axial_stiffness()
CraneModel_mass_matrix          | crane_model.h       | void mass_matrix(
CraneModel_mass_matrix_rate     | crane_model.h       | void mass_matrix_rate(
CraneModel_mass_matrix_second_rate | crane_model.h    | void mass_matrix_second_rate(
CraneModel_stiffness_matrix     | crane_model.h       | void stiffness_matrix(
CraneModel_damping_matrix       | crane_model.h       | const Eigen::MatrixXd& damping_matrix()
CraneModel_nonlinear_forces     | crane_model.h       | void nonlinear_forces(
CraneModel_forward_dynamics     | crane_model.h       | void forward_dynamics(
CraneModel_elastic_energy       | crane_model.h       | double elastic_energy(
CraneModel_gravity_energy       | crane_model.h       | double gravity_energy(
CraneModel_input_power          | crane_model.h       | double input_power(
CraneModel_dissipation_power    | crane_model.h       | double dissipation_power(
CraneModel_payload_position     | crane_model.h       | Eigen::Vector2d payload_position(
CraneModel_payload_velocity     | crane_model.h       | Eigen::Vector2d payload_velocity(
CraneModel_tension              | crane_model.h       | CableTension tension(
CraneModel_hanging_equilibrium  | crane_model.h       | HangingEquilibrium hanging_equilibrium(
CraneModel_modal_damping_matrix | crane_model.h       | Eigen::MatrixXd modal_damping_matrix(
CableTension_winch              | crane_model.h       | struct CableTension >> double winch;
CableTension_payload            | crane_model.h       | struct CableTension >> double payload;
HangingEquilibrium_q            | crane_model.h       | struct HangingEquilibrium >> Eigen::VectorXd q;
HangingEquilibrium_holding_torque | crane_model.h     | struct HangingEquilibrium >> double holding_torque;
HangingEquilibrium_payload_tension | crane_model.h    | struct HangingEquilibrium >> double payload_tension;
rigid_reduction_h               | rigid_reduction.h   | @file
rigid_reduction                 | rigid_reduction.h   | RigidReduction rigid_reduction(

# ---- trajectories and controllers ---------------------------------------------------------------
trajectory_h                    | trajectory.h        | @file
TrajectoryError                 | trajectory.h        | class TrajectoryError
TrajectoryPoint                 | trajectory.h        | struct TrajectoryPoint {
QuinticTrajectory_init          | trajectory.h        | explicit QuinticTrajectory(
QuinticTrajectory_evaluate      | trajectory.h        | TrajectoryPoint evaluate(double t) const;
QuinticTrajectory_breakpoints   | trajectory.h        | class QuinticTrajectory >> void append_breakpoints(
StretchModel                    | trajectory.h        | enum class StretchModel {
controller_h                    | controller.h        | @file
ControlOutput                   | controller.h        | struct ControlOutput {
ControlOutput_u                 | controller.h        | Eigen::Vector2d u =
ControlOutput_passive           | controller.h        | Eigen::Vector2d passive_input =
ControlOutput_diagnostics       | controller.h        | DiagnosticVector diagnostics;
Controller_name                 | controller.h        | virtual std::string_view name()
Controller_equation             | controller.h        | virtual std::string_view equation()
Controller_has_passivity_theorem | controller.h       | virtual bool has_passivity_theorem()
Controller_state_size           | controller.h        | virtual int state_size()
Controller_diagnostic_names     | controller.h        | virtual std::vector<ChannelName> diagnostic_names()
Controller_check_plant          | controller.h        | virtual void check_plant(
Controller_initialize           | controller.h        | virtual void initialize(
Controller_evaluate             | controller.h        | virtual void evaluate(
Controller_breakpoints          | controller.h        | virtual void append_breakpoints(

# ---- analyses ---------------------------------------------------------------------------------
mass_bounds_h                   | analysis/mass_bounds.h    | @file
MassBoundsOptions_theta_points  | analysis/mass_bounds.h    | int theta_points
MassBoundsOptions_phi_points    | analysis/mass_bounds.h    | int phi_points
MassBoundsOptions_refine        | analysis/mass_bounds.h    | bool refine
MassBounds_deltas               | analysis/mass_bounds.h    | double delta_theta = 0.0, delta_phi = 0.0
MassBounds_evaluations          | analysis/mass_bounds.h    | long evaluations
MassMatrixDerivatives           | analysis/mass_bounds.h    | struct MassMatrixDerivatives {
to_rho_coordinates              | analysis/mass_bounds.h    | Eigen::Matrix2d to_rho_coordinates(
MassBoundsPoint                 | analysis/mass_bounds.h    | struct MassBoundsPoint {
mass_bounds_grid                | analysis/mass_bounds.h    | Eigen::VectorXd mass_bounds_theta_grid(
linearize_h                     | analysis/linearize.h      | @file
potential_hessian               | analysis/linearize.h      | Eigen::MatrixXd potential_hessian(
linearize                       | analysis/linearize.h      | struct LinearModel >> LinearModel linearize(
LinearModel                     | analysis/linearize.h      | struct LinearModel {
modal_analysis_h                | analysis/modal_analysis.h | @file
modal_analysis                  | analysis/modal_analysis.h | ModalResult modal_analysis(
axial_continuum_frequencies     | analysis/modal_analysis.h | std::vector<double> axial_continuum_frequencies(
Mode_eigenvalue                 | analysis/modal_analysis.h | std::complex<double> eigenvalue;
Mode_frequency_rad_s            | analysis/modal_analysis.h | double frequency_rad_s
Mode_damping_ratio              | analysis/modal_analysis.h | double damping_ratio
Mode_shape                      | analysis/modal_analysis.h | Eigen::VectorXcd shape;
ModalResult_real_poles          | analysis/modal_analysis.h | std::vector<double> real_poles;
ModalResult_zero_eigenvalues    | analysis/modal_analysis.h | int zero_eigenvalues
positive_real_h                 | analysis/positive_real.h  | @file
PositiveRealOptions_sigma       | analysis/positive_real.h  | struct PositiveRealOptions >> double sigma
PositiveRealOptions_omega_points | analysis/positive_real.h | int omega_points
PositiveRealOptions_tolerance   | analysis/positive_real.h  | double tolerance
PositiveRealResult_unstable     | analysis/positive_real.h  | bool unstable
PositiveRealResult_min_eigenvalue | analysis/positive_real.h | struct PositiveRealResult >> double min_eigenvalue
PositiveRealResult_min_normalized | analysis/positive_real.h | struct PositiveRealResult >> double min_normalized
mu_tip_linear_map               | analysis/positive_real.h  | StateSpace mu_tip_linear_map(
MuAnalysis_mu_max               | analysis/positive_real.h  | double mu_max
MuAnalysis_mu_recommended       | analysis/positive_real.h  | double mu_recommended
MuAnalysisOptions_length_points | analysis/positive_real.h  | int length_points
MuAnalysisOptions_min_length    | analysis/positive_real.h  | double min_length
MuAnalysisOptions_mu_points     | analysis/positive_real.h  | int mu_points
MuAnalysisOptions_margin        | analysis/positive_real.h  | struct MuAnalysisOptions >> double margin
MuAnalysisOptions_compensate_gravity | analysis/positive_real.h | struct MuAnalysisOptions >> bool compensate_gravity
FlexJacobianForm                | controllers/payload_jacobians.h | enum class FlexJacobianForm

# ---- sweeps -----------------------------------------------------------------------------------
sweep_h                         | sweep.h             | @file
SweepPlan                       | sweep.h             | struct SweepPlan {
load_sweep                      | sweep.h             | SweepPlan load_sweep(
sweep_scenario                  | sweep.h             | Scenario sweep_scenario(
run_sweep_items                 | sweep.h             | SweepRecord run_sweep_item(
run_sweep                       | sweep.h             | SweepOutcome run_sweep(
SweepWriter                     | sweep.h             | class SweepWriter {
summarize_sweep                 | sweep.h             | struct MetricSummary {
