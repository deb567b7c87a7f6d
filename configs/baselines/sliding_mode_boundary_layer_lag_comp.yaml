# The boundary-layer sliding mode with the pneumatic pressure lag compensated (bounded lead on
# the nominal actuator lag, baselines/actuator.py). Identical to sliding_mode_boundary_layer
# on ideal force actuation.
extends: sliding_mode_boundary_layer
actuator_aware: true
