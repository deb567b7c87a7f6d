# Defaults shared by every OctArm Gym task (envs/README.md documents each entry).
# A task file (tracking.yaml, self_motion.yaml, teleop.yaml) may override any of them;
# constructor kwargs and the `config=` kwarg override both. SI units throughout.

physics_dt: 0.001            # s, fixed RK4 step of the plant (thesis loop rate 1 kHz)
control_hz: 100              # agent rate [Hz]; must divide 1/physics_dt = 1000
noise_snr_db: null           # additive white Gaussian sensor noise; thesis Ch. 5 uses 40 dB
obs_delay_steps: 0           # sensor delay in control steps
actuation: torque            # "torque" (ideal generalized forces, thesis) or "pneumatic"
gravity: false               # false: on a table (thesis); true: hanging, g along the base tangent
gravity_magnitude: 9.81      # m/s^2, used by gravity: true

# Reward (envs/README.md "Rewards"): every task's per-step reward is 1 / (1 + cost) in (0, 1]
# (cost = the task's weighted squared errors, configs/tasks/<task>.yaml), and the step that
# terminates (left limits, diverged) also pays termination_penalty: "auto" = max_steps, the
# largest return an episode can earn, so a failed episode always scores below 0 and a lasting
# one above 0. Truncation at episode_seconds is free.
termination_penalty: auto

# Box bounds of measured channels: the arm's limits widened by this fraction of the range
# (the step that terminates may overshoot a limit; observations are clipped to the Box).
obs_margin: 0.25
# Box bounds of the measured rates qd [m/s], [1/(m s)]: the fastest motion a controller
# needs, with room (the thesis controllers stay below 0.7 m/s and 35 1/(m s) on every task,
# also under mismatch); faster readings saturate at the bound. Usable for scaling
# (gymnasium.wrappers.RescaleObservation(env, -1.0, 1.0) maps the Box to [-1, 1]).
qd_obs_max: {s: 2.0, k: 100.0}
# Velocity limits [m/s], [1/(m s)]: leaving them terminates ("left limits: |k2_dot| > qd_max").
# They are a divergence guard: full-scale random forces on the default arm reach ~50 m/s and
# ~1000 1/(m s) inside its configuration limits; a controller needs far less.
qd_max: {s: 100.0, k: 5000.0}

# Sensor noise: per measured channel, sigma = signal_rms * 10^(-SNR/20), so that
# 10 log10(signal_rms^2 / sigma^2) = SNR dB. signal_rms is the channel's nominal RMS scale:
# lengths use each section's rest length s0; the others are these constants.
noise_signal_rms:
  k: 2.0          # 1/m   (the thesis trajectories (3.24), (3.25) have RMS curvature ~2)
  phi: 1.0        # rad
  s_dot: 0.05     # m/s
  k_dot: 1.0      # 1/(m s)

# Model mismatch: `mismatch=True` samples these per-section scale ranges per episode
# (uniform, independently per section); `mismatch={field: [low, high]}` gives your own.
mismatch_default: {mass: [0.8, 1.2], ke: [0.8, 1.2], kb: [0.8, 1.2]}

# Pneumatic actuation (actuation="pneumatic"): per section three extensor actuators at
# psi = 0, 120, 240 deg around the cross-section (psi = 0 in the bending plane, on the +X
# side), at radius d from the backbone; actuator length l_j = s (1 - k d cos psi_j)
# (docs/MODEL.md section 3). Force f_j = area * p_j, pushing only (p_j in [0, p_max]).
# The model's rest shape s0 is the shape at the bias pressure p_bias in all three actuators:
# generalized force tau = A(q)^T (f - f_bias), which is zero at the bias for every q.
# Pressures follow the command with a first-order lag (valve + hose + bladder volume).
pneumatic:
  radius: [0.05, 0.042, 0.035]       # d per section [m]
  area: [1.2e-3, 9.0e-4, 6.0e-4]     # effective piston area per actuator [m^2]
  p_max: 6.0e+5                      # Pa (6 bar gauge)
  p_bias: 3.0e+5                     # Pa
  time_constant: 0.05                # s
