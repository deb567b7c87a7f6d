# Calibration and safety limits of one OctArm rig (thesis 3.4, 5.6): 9 pressure regulators
# driven by control voltages, 9 string encoders measuring the actuator lengths, a 3-section
# planar arm on a table. A lab copies this file, measures its own numbers, and passes it with
# `octarm deploy --calibration my_rig.yaml` (hardware/README.md has the procedure).
#
# Channel order (the wire protocol, hardware/PROTOCOL.md): section-major, channel
# c = 3 * section + j, actuator j of a section at psi_j = j * 120 deg around the cross-section
# (psi = 0 in the bending plane on the +X side, the side that shortens when k > 0), at radius
# d from the backbone: l_j = s (1 - k d cos(phi - psi_j)) (octarm_gym.model.actuation).
# Every per-channel entry is a number (all 9 channels) or a list of 9 numbers.

# Actuator constants used to turn generalized forces into pressures (radius d, effective area,
# p_max, bias pressure p_bias, lag). null: the task's own block (configs/tasks/common.yaml,
# `pneumatic:`), i.e. exactly the simulator's pneumatic mode. A mapping overrides those keys.
pneumatic: null

# Pressure regulators: supply pressure p = offset + gain * v [Pa] for a control voltage v [V]
# (a proportional regulator, e.g. 0-10 V -> 0-6 bar). v is always kept in [v_min, v_max];
# v_vent exhausts the actuator (0 bar); slew_rate bounds |dv/dt| in run mode [V/s].
regulators:
  gain: 6.0e+4        # Pa/V
  offset: 0.0         # Pa at 0 V
  v_min: 0.0          # V
  v_max: 10.0         # V
  v_vent: 0.0         # V
  slew_rate: 250.0    # V/s (full scale in 40 ms, about the pressure lag)

# String encoders: length l = zero_length + metres_per_count * counts [m].
encoders:
  metres_per_count: 2.0e-5     # m/count (a 20 um string encoder)
  zero_length: 0.2             # m at count 0
  # a reading outside this range is a sensor fault (broken string, unplugged encoder)
  length_range: [0.12, 0.85]   # m

sensing:
  # velocities: backward difference of (s, k) over the bridge timestamps, then a causal
  # Butterworth low-pass of this order and cut-off (capped at 0.45 x the loop rate). Its lag
  # (group delay at low frequency) is about sqrt(2) / (2 pi f_c) for order 2, plus half a
  # sample of the difference: 2.9 ms at 100 Hz and a 500 Hz loop, 2.7 ms at 1 kHz
  # (OctArmEnv.sensing.filter.lag()). Lag costs the controllers delay margin: at 40 Hz
  # (6.5 ms) the boundary-layer sliding mode with c = 2 loses the tip section on the emulator.
  velocity_cutoff_hz: 100.0
  velocity_filter_order: 2
  # planar task: the largest out-of-plane curvature k sin(phi) [1/m] the lengths may show
  # before they count as inconsistent (a stuck or slipping encoder, the arm off the table)
  planar_tolerance: 1.0

# Configuration limits checked on every state (order: base, mid, tip section). Inside the
# soft box the command passes unchanged; between the soft and the hard box its amplitude
# (the voltage offset from the bias voltages, i.e. from the rest shape) is scaled down
# linearly to 0 at the hard box; outside the hard box the supervisor holds the outputs for
# safe_hold_s, then vents, and stays vented (latched) until the next pre-flight.
limits:
  s_soft: [[0.30, 0.50], [0.27, 0.45], [0.30, 0.50]]   # m
  s_hard: [[0.27, 0.53], [0.24, 0.48], [0.27, 0.53]]   # m
  k_soft: [6.0, 8.0, 10.0]                             # |k| [1/m]
  k_hard: [7.0, 9.0, 11.0]                             # |k| [1/m]
  safe_hold_s: 0.05

# Host-side watchdog (the bridge has its own, see configs/hardware/emulator.yaml). It vents
# (latched) when no new valid state arrived for missed_periods control periods, when
# bad_packets invalid packets (corrupt, stale, out of order) arrive within bad_window
# periods, or when the bridge's echo of the applied command lags the command sent by more
# than echo_lag_periods. The vent command leaves at the first control tick after the
# trip, i.e. at most (missed_periods + 1) periods after the last valid state.
watchdog:
  missed_periods: 10
  bad_packets: 20
  bad_window: 50
  echo_lag_periods: 25

# Baseline settings for this rig, applied by `octarm deploy` to the baseline's defaults
# (a `--set` still overrides them). The sliding modes: the "auto" boundary layer with c = 1 is
# the band one sampled switch moves r through, a one-period deadbeat loop; its commands swing
# by volts from one period to the next, which regulators.slew_rate (the supervisor's rate
# limit) turns into a lagging ramp, and the tip section leaves the hard limits within 1.4 s
# at 500 Hz. Not the encoder quantization nor the latency: with 1 um counts or no latency it
# still trips; with the slew limit lifted it runs (hardware/README.md, "Delay margin"). c = 3
# asks for changes the slew limit passes; the pure sgn law (boundary_layer null) never does.
# The dynamic self-motion's computed torque: kp 2500 / kv 100 (critically damped at 50 rad/s,
# for ideal forces) is far faster than the regulators' 50 ms pressure lag and slew limit
# allow, and s2 oscillates past its hard limit within 1 s; 200 / 28 (critically damped at
# 14 rad/s, below the lag's corner) holds the tip and reaches the goal shape, never slew-
# limited. random: i.i.d. draws of the whole action box each period drive the arm to its
# hard limits within 0.3 s (a tenth of the box within 3 s); 2 % of the box keeps it inside
# the soft box, an excitation the supervisor never has to shape.
# The trackers (computed torque, sliding mode): the plant-error feedback of
# baselines/plant_error.py, as computed_torque_pid.yaml sets it. The thesis laws cancel the
# nominal stiffness and leave the error to gains of 13-17 N/m on the lengths; a regulator-gain
# error of a few percent acts on the whole bias pressure (5 % of it is 54 N on the base section)
# and a softer plant leaves a negative net stiffness: the thesis PD trips a hard limit in 9 of
# the 10 validation episodes (1000-1009, tracking_sines), the boundary-layer sliding mode in 8.
# With the elastic forces at the desired configuration and a force integral on the lengths: 0 of
# 10 for both (README "Sim-to-real: the rig scenario"). The lag compensation is not added: at
# the 500 Hz deploy rate its lead with the full feedback drives s1 into a hard limit.
policy_defaults:
  computed_torque_pd: &rig_feedback
    stiffness_feedback: [1.0, 0.5, 1.0, 0.5, 0.3, 0.3]
    integral_gain: [1000.0, 0.0, 700.0, 0.0, 400.0, 0.0]
    integral_limit: 0.5
  computed_torque_pid: *rig_feedback
  # half the stiffness feedback where the law adds its own fast terms (the switching term, the
  # lag compensator's lead): with the full one they are slew-limited into a hard limit at 500 Hz
  computed_torque_pd_lag_comp: &rig_feedback_half
    stiffness_feedback: [0.5, 0.25, 0.5, 0.25, 0.15, 0.15]
    integral_gain: [1000.0, 0.0, 700.0, 0.0, 400.0, 0.0]
    integral_limit: 0.5
  sliding_mode: {<<: *rig_feedback_half, boundary_layer: auto, boundary_layer_factor: 3.0}
  sliding_mode_boundary_layer: {<<: *rig_feedback_half, boundary_layer_factor: 3.0}
  sliding_mode_boundary_layer_lag_comp: {<<: *rig_feedback_half, boundary_layer_factor: 3.0}
  resolved_rate_self_motion: {kp: 200.0, kv: 28.0}
  random: {amplitude: 0.02}

# Start-up and shut-down
run:
  control_hz: 500          # default loop rate (thesis: 1 kHz); `octarm deploy --rate`
  connect_timeout_s: 2.0   # pre-flight: a first valid state within this time
  preflight_s: 1.0         # pre-flight dry run of the policy, outputs suppressed (hold)
  ramp_s: 0.5              # ramp-in: command amplitude from the held outputs to the policy's
  vent_repeats: 5          # vent commands sent on close, Ctrl-C or an exception
  log_flush_s: 0.5         # the run log reaches the disk at least this often
  spin_s: 2.0e-4           # real-time loop: busy-wait the last spin_s of each period

# Who may command the arm (hardware/PROTOCOL.md, "Authentication"): the udp:// and tcp://
# links carry an HMAC tag under the rig's pre-shared key, read from the environment variable
# key_env if it is set, else from key_file (mode 0600). The key itself never goes in a
# calibration or the repository. Make one with `octarm hardware keygen --out FILE`; the bridge
# (or `octarm hardware emulate`, which reads this same block) needs the same key.
auth:
  key_env: OCTARM_RIG_KEY
  key_file: ~/.config/octarm/rig.key

# The quanser transport (quanser://): the boards and channels the 9 regulators and encoders
# are wired to, in the channel order above. The thesis rig used a Q8 and a Q2 board.
quanser:
  boards:
    - {type: q8_usb, id: "0", analog_out: [0, 1, 2, 3, 4, 5, 6, 7], encoders: [0, 1, 2, 3, 4, 5, 6, 7]}
    - {type: q2_usb, id: "0", analog_out: [0], encoders: [0]}
  watchdog_s: 0.1          # board watchdog: analog outputs go to v_vent if not reloaded
  idle: bias               # outputs at open: bias (rest shape) or vent
