# Computed-torque PD with the pneumatic pressure lag compensated: the command passes through
# the bounded lead on the nominal actuator lag (baselines/actuator.py). Identical to
# computed_torque_pd on ideal force actuation.
extends: computed_torque_pd
actuator_aware: true
