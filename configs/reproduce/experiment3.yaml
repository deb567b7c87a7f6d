# `octarm reproduce experiment3`: the thesis's own experiment (Section 3.4) on the emulated rig.
# Trajectory (3.25) at the thesis's 1 kHz loop through the whole deploy stack (OctArmEnv:
# sensing, allocation to the 9 regulator voltages, the safety supervisor; an in-process
# lockstep link to the emulator, hardware/rig_env.py), against a hidden plant drawn from
# hidden_seed within the emulator's hidden_ranges. The controllers see the nominal model only.
env_id: OctArm/ConfigTracking-v0
trajectory: thesis_exp
control_hz: 1000
seed: 0                     # the episode (its start state, the emulator's latency jitter)
hidden_seed: 0              # the hidden plant (masses, stiffnesses, damping, regulators, lag);
                            # on hidden seeds 2, 3 and 7 the PD trips a hard limit within 1 s
seconds: 8.0                # one period of (3.25)
quick_seconds: 0.3
final_window: 2.0           # s: the oscillation about the desired shape, over the run's end
converge_band: 0.25         # converged: |e_i| stays below this fraction of max|e_i| (every run)
significant_fraction: 0.2   # "significantly lower" voltages: at least 20 % lower, every section
# label -> baseline, overrides (the rig calibration's policy_defaults apply first, as in
# `octarm deploy`); the thesis's gains are the baselines' YAML defaults (Section 3.4)
controllers:
  pd: {baseline: computed_torque_pd, overrides: {}}
  smc: {baseline: sliding_mode, overrides: {}}       # rig default: the "auto" boundary layer, c = 3
  smc_sgn: {baseline: sliding_mode, overrides: {boundary_layer: null}}   # the printed sgn(r) law
  # the same laws with the pneumatic pressure lag compensated (baselines/actuator.py)
  pd_lag_comp: {baseline: computed_torque_pd_lag_comp, overrides: {}}
  smc_lag_comp: {baseline: sliding_mode_boundary_layer_lag_comp, overrides: {}}
# the comparisons whose claims are judged: sliding-mode label -> the PD label it is judged against
compare: {smc: pd, smc_sgn: pd, smc_lag_comp: pd_lag_comp}
