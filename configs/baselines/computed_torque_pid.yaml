# Computed-torque PD with the plant-error feedback of a pneumatic rig (baselines/plant_error.py):
# the elastic forces at each coordinate's desired value (stiffness_feedback, lambda: the loop
# keeps the arm's own stiffness that the thesis law cancels) and a clamped force integral on the
# lengths (integral_gain: removes the static force of a regulator-gain error on the bias
# pressure). Chosen on the validation seeds
# (1000-1009, tracking_sines) in the rig, pneumatic and nominal scenarios: a tip lambda of 0.5
# tracks the rig better but fails 6/10 pneumatic episodes (the simulator's arm has no damping);
# the lag compensation (actuator_aware) on top trips a hard limit at the 500 Hz deploy rate.
# The rig's policy_defaults give computed_torque_pd these settings (configs/hardware/octarm.yaml).
extends: computed_torque_pd
stiffness_feedback: [1.0, 0.5, 1.0, 0.5, 0.3, 0.3]   # lambda, order [s1, k1, s2, k2, s3, k3]
integral_gain: [1000.0, 0.0, 700.0, 0.0, 400.0, 0.0]  # N/(m s) on the lengths
integral_limit: 0.5                                  # fraction of the action bound
