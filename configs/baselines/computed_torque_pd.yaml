# Computed-torque (inverse-dynamics) PD, the thesis's comparison controller (Section 3.3),
# gains of thesis Section 3.4. Order [s1, k1, s2, k2, s3, k3]; a number means the same gain
# for every DOF. Closed loop with the exact model: edd + kv edot + kp e = 0 per DOF.
kp: [10.0, 100.0, 10.0, 100.0, 500.0, 100.0]   # 1/s^2
kv: [50.0, 50.0, 50.0, 50.0, 50.0, 50.0]       # 1/s
