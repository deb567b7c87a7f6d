# The OctArm emulator (`octarm hardware emulate`): the rig side of hardware/PROTOCOL.md,
# backed by the simulator's planar PCC plant with the pneumatic actuation of
# configs/tasks/common.yaml, the regulator and encoder calibration of a calibration file,
# latency, jitter and fault injection.

task: OctArm/ConfigTracking-v0   # whose model (configs/model, configs/tasks) is the plant
calibration: octarm              # the rig's "true" regulators and encoders
plant_scale: null                # e.g. {mass: 1.2, ke: 1.2, kb: 1.2}: a plant unlike the nominal model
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
