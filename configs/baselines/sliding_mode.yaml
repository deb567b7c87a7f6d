# Sliding-mode configuration-space controller, thesis (3.5)-(3.23), gains of Section 3.4.
# Order [s1, k1, s2, k2, s3, k3]; see baselines/sliding_mode.py for the equations.
alpha: [1.3, 2.9, 0.5, 1.1, 0.8, 0.6]     # 1/s, sliding surface r = alpha e + edot (3.7)
eta: [1.0, 2.5, 0.15, 1.1, 0.7, 3.0]      # N (lengths), N*m^2 (curvatures), margins of (3.22)
# switching gain K_i = delta |[M_hat qdd_r + N_hat qd_r + G_hat + B_hat + E_hat]_i| + eta_i:
# the model error of (3.22) bounded by an assumed relative parameter uncertainty delta
delta: 0.25
form: proof              # "proof": N_hat qd_r (docs/MODEL.md section 5); "printed": N_hat qd as in (3.9)
# null: sgn(r) (the thesis); a width phi (number or one per DOF, units of r); or "auto":
# phi = boundary_layer_factor * control_dt * |M_hat^-1| K, the sampled controller's band.
# With null the default arm's light curvature DOFs make the sampled sgn chatter at 1 kHz
# (and worse at the envs' default 100 Hz); "auto" is what makes it converge there.
boundary_layer: null
boundary_layer_factor: 1.0
# true: compensate the nominal pressure lag with the bounded lead of baselines/actuator.py
# (see computed_torque_pd.yaml); no-op, bit for bit, on ideal forces.
actuator_aware: false
lead_bound: 2.0
