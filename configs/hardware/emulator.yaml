# The OctArm emulator (`octarm hardware emulate`): the rig side of hardware/PROTOCOL.md,
# backed by the simulator's planar PCC plant with the pneumatic actuation of
# configs/tasks/common.yaml, the regulator and encoder calibration of a calibration file,
# latency, jitter and fault injection.

task: OctArm/ConfigTracking-v0   # whose model (configs/model, configs/tasks) is the plant
calibration: octarm              # the rig's "true" regulators and encoders
model: null                      # a model YAML (e.g. of `octarm identify`) for the task's model
plant_scale: null                # e.g. {mass: 1.2, ke: 1.2, kb: 1.2}: a plant unlike the nominal model
# The hidden calibration (octarm_gym.hardware.hidden): how the emulated arm differs from the
# nominal model the controllers know, as a real arm would. null: the nominal plant. Entries:
#   mass, ke, kb         factors on the nominal per-section values
#   damping_s, damping_k viscous damping added to the nominal (zero) [N*s/m], [N*m^2*s]
#   regulator_gain       factor on the calibration's pressure per volt, per section
#   time_constant        the pressure lag [s] (nominal 0.05, configs/tasks/common.yaml)
# each a number, one number per section, or a pair [low, high] drawn per section from `seed`.
# With a seed, the entries left out are drawn from hidden_ranges (`hidden: {seed: 3}`, or
# `octarm hardware emulate --hidden 3`); without one they are nominal, e.g.
#   hidden: {mass: 1.15, ke: 0.9, kb: 1.1, time_constant: 0.07}
# (applied after plant_scale). Only the emulator sees it: OctArmEnv, its allocation and the
# baselines' nominal_model keep the nominal model; `octarm identify` estimates it from a log.
hidden: null
hidden_ranges:
  mass: [0.85, 1.15]
  ke: [0.85, 1.15]
  kb: [0.85, 1.15]
  damping_s: [1.0, 4.0]          # N*s/m: axial damping ratios of about 0.02-0.1
  damping_k: [0.002, 0.008]      # N*m^2*s
  regulator_gain: [0.95, 1.05]
  time_constant: [0.04, 0.08]    # s
# initial state: "rest" (rest lengths, straight, bias pressure), "start" (q_d(0) of
# `trajectory`, held there by its static pressures) or a list of 6 numbers (held there)
initial: rest
trajectory: thesis_exp
end_stops: true                  # the plant's q limits are mechanical stops (inelastic)
# a re-arm (HOLD with ARM, `octarm deploy --arm`) of a vented bridge restores the idle outputs;
# true: the emulated operator also puts the limp arm back at `initial` (as by hand on a rig)
rearm_resets: true

rate_hz: 1000                    # real-time mode: bridge sample rate (one state per sample)
latency_s: 0.001                 # command latency (network + bridge), rounded to physics steps
jitter_s: 0.0005                 # extra latency, uniform in [0, jitter_s]
# the bridge's own watchdog: no valid command for this long -> vent, latched until a command
# with the ARM flag (as a QUARC HIL Watchdog block or a board watchdog would)
bridge_watchdog_s: 0.1

faults:
  loss: 0.0                      # probability a packet (either direction) is lost
  corrupt: 0.0                   # probability a state packet has one bit flipped
  reorder: 0.0                   # probability a state is held back and sent after the next
  stall_at_s: null               # bridge stall: no packets in or out from this rig time [s] ...
  stall_s: 0.0                   # ... for this long
  stuck_channel: null            # an encoder channel (0-8) stuck at ...
  stuck_value_m: 0.3             # ... this length [m] ...
  stuck_at_s: 0.0                # ... from this rig time [s]
  seed: 0
