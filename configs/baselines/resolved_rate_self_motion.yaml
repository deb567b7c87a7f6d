# Resolved-rate self-motion of thesis Chapter 4: psidot = J^+ xdot + (I - J^+ J) epsilon
# (4.6) with the columns the case holds fixed removed from J ((4.10) cc, (4.12) cl, (4.14)
# co; (4.20) general = K_cc psi_ccN + K_cl psi_clN + K_co psi_coN).
gain: 10.0                 # 1/s   xdot = -gain (tip - tip_target)
k_goal: 1.0                # 1/s   epsilon = -k_goal goal_mask * (q - shape_goal)
epsilon: null              # optional constant drive added to epsilon (one per variable, per s)
weights: [1.0, 1.0, 1.0]   # (K_cc, K_cl, K_co) of (4.20), mode general
mode: null                 # kinematic level: null = the env's mode (cc | cl | co | general)
corrector_iterations: 2    # kinematic level: Newton steps so tip(q + psidot dt) = tip_target
# dynamic level (planar 3-section, forces): the resolved-rate reference q_r is integrated
# (RK4) and tracked by computed torque tau = M (qdd_r + kv (qd_r - qd) + kp (q_r - q)) + N.
case: general              # general | cc (last section's k fixed) | cl (its s fixed)
kp: 2500.0                 # 1/s^2  (critically damped at 50 rad/s; discrete poles of the
kv: 100.0                  # 1/s     held-force loop at 100 Hz: 0.70 and 0.18)
ramp_time: 0.5             # s, the null-space drive ramps in (the plant starts at rest)
zoh_midpoint: true         # evaluate the model at the predicted mid-step state (held force)
# measured: xdot = -gain (observed tip - tip_target), an integral action in task space that
# removes the tip offset a model mismatch leaves; reference: xdot from tip(q_r) (exact model).
tip_feedback: measured
