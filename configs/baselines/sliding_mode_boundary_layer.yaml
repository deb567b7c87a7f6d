# Sliding mode (3.9) with a boundary layer: sgn(r) replaced by sat(r/phi), phi the band the
# sampled switch itself moves r through in one control period ("auto", see sliding_mode.yaml).
# Trades the chattering of the discontinuous law for a small steady tracking band.
extends: sliding_mode
boundary_layer: auto
