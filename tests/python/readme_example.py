import cranelab

# A thesis scenario, shortened: scenario() derives a copy, or builds one from dicts and keyword sections.
sc = cranelab.scenario(cranelab.load_scenario("scenarios/thesis/asmc_qa_4_5.toml"),
                       simulation={"duration": 20.0})
result = cranelab.simulate(sc)           # the GIL is released while the C++ run goes on
print(result.status, result.t.shape, result.q.shape)  # finished (2001,) (2001, 3): x_a, phi, theta
print("max |e_x| =", result.metrics["max_position_error_x"], "m")
result.write("out/python_example")       # timeseries.csv and summary.json, as `cranelab simulate`

model = cranelab.CraneModel(sc.plant)    # the model at numpy states
q0, qdot0 = sc.initial_state()
print(model.mass_matrix(q0))             # (3, 3), symmetric positive definite
print(cranelab.mass_bounds(sc.plant)["delta_theta"])  # the delta of (4.21), as `cranelab analyze mass-bounds`

# A paired robustness sweep (docs/sweeps.md): 200 perturbed cranes x 3 laws on every core; with
# client=dask.distributed.Client(...) the same runs go to a cluster and give the same rows.
sweep = cranelab.sweep("scenarios/sweeps/asmc_payload.toml", "out/python_sweep")
print(sweep.summary["status_counts"])    # per law: finished, cable_slack, ...
print(sweep.runs["rms_position_error_x"][:3], sweep.runs["plant.payload_mass"][:3])
