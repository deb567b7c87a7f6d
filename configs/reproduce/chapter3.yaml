# `octarm reproduce chapter3`: thesis Chapter 3 re-run on this package's model, through the
# tracking env (the policies see observations only, as on the leaderboard).
# Figures 3.1-3.4: PD and sliding-mode tracking errors and control signals on trajectory
# (3.24); Figures 3.6/3.7 and 3.10/3.11: the same on the experiment trajectory (3.25), here
# in simulation. Every scenario runs every controller.
env_id: OctArm/ConfigTracking-v0
control_hz: 1000                  # the thesis's loop rate (Section 3.4)
seed: 0                           # env.reset(seed=...) of every run
final_window: 1.0                 # s: "final error" = max |e| over the last final_window
mismatch_plant_scale: {mass: 1.2, ke: 1.2, kb: 1.2}   # plant of the "mismatch" scenarios
scenarios:                        # name -> trajectory, mismatch on/off, durations [s]
  sim_exact:    {trajectory: thesis_sim, mismatch: false, seconds: 5.0, quick_seconds: 1.5}
  sim_mismatch: {trajectory: thesis_sim, mismatch: true, seconds: 5.0, quick_seconds: 1.5}
  exp_exact:    {trajectory: thesis_exp, mismatch: false, seconds: 16.0, quick_seconds: 2.0}
  exp_mismatch: {trajectory: thesis_exp, mismatch: true, seconds: 16.0, quick_seconds: 2.0}
controllers:                      # label -> baseline name and its overrides
  pd: {baseline: computed_torque_pd, overrides: {}}
  smc: {baseline: sliding_mode, overrides: {}}                  # the thesis's (3.9): sgn(r)
  smc_boundary_layer: {baseline: sliding_mode, overrides: {boundary_layer: auto}}
  smc_printed: {baseline: sliding_mode, overrides: {form: printed}}
