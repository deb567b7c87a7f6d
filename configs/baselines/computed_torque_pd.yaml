# Computed-torque (inverse-dynamics) PD, the thesis's comparison controller (Section 3.3),
# gains of thesis Section 3.4. Order [s1, k1, s2, k2, s3, k3]; a number means the same gain
# for every DOF. Closed loop with the exact model: edd + kv edot + kp e = 0 per DOF.
kp: [10.0, 100.0, 10.0, 100.0, 500.0, 100.0]   # 1/s^2
kv: [50.0, 50.0, 50.0, 50.0, 50.0, 50.0]       # 1/s
# Pneumatic actuation delivers the forces through the regulators' pressure lag: true passes the
# command through a bounded lead (T s + 1) / (T s / lead_bound + 1) on the nominal lag T of the
# env's actuator model (baselines/actuator.py; no-op, bit for bit, on ideal forces).
actuator_aware: false
lead_bound: 2.0          # high-frequency gain bound of the lead (sensor noise amplified <= this);
                         # 4 tracks sines better on most seeds but drives seed 1 out of its limits
# Integral action (computed_torque_pid): 0 is the thesis PD; the integral force is clamped to
# integral_limit x the action bound and frozen where the command saturates (anti-windup).
integral_gain: 0.0       # 1/s^3, a number or one per DOF
integral_limit: 0.3      # fraction of the action bound, in (0, 1]
