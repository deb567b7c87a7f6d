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
# Plant-error feedback (stiffness_feedback, integral_gain, integral_limit; baselines/plant_error.py):
# off here (the class's defaults, 0, are the thesis PD bit for bit); computed_torque_pid.yaml
# and the rig's policy_defaults set it.
