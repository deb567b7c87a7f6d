# Teleoperation slave of thesis Chapter 5: feedback linearization (5.13)-(5.14), null-space
# velocity tracking (5.19)-(5.23) and the manipulability sub-task (5.25)-(5.37).
# Gains (5.35). The master (5.8)-(5.9) runs inside OctArm/Teleop-v0 with the env's
# master_gains; k1, k2 here only build the policy's `master` helper (null = the env's).
k1: null
k2: null
k3: 10.0                 # 1/s     slave coordination error (5.17): e2dd + k3 e2d + k4 e2 = 0
k4: 15.0                 # 1/s^2
k_y: 1.0                 # y_a = exp(-k_y beta) (5.25)
k_s: 1.0                 # g = -k_s J_s^T y_a (5.29)
k_n: 100.0               # 1/s     null-space velocity error: edd_N = -k_n edot_N - J2^+ J2dot edot_N
null_space: true         # include phi_N (5.23); false = minimum-norm task-space control
null_space_sign: corrected   # corrected | printed (the printed (5.24): diverges, demo only)
# Not in the thesis: gradient ascent on beta alone lengthens the base section and shortens
# the outer ones without bound (beta grows with the arm's reach), leaving the length limits
# within ~2 s on (5.36). Inside a band of limit_margin * range next to a limit, g gets
# -limit_gain (q - band edge). limit_gain: 0 = the thesis's sub-task alone.
limit_gain: 10.0         # 1/s
limit_margin: 0.15       # fraction of each variable's range
# Not in the thesis: a joint-limit margin on the commanded acceleration u2 of (5.14): a
# critically damped wall (natural frequency guard_rate) guard_margin * range inside each limit,
# enforced by saturation in the null space (baselines/teleop.py LimitGuard). 0 = off, the law
# above bit for bit; teleop_feedback_linearization_margin.yaml sets it.
guard_margin: 0.0        # fraction of each variable's range
guard_rate: 20.0         # 1/s
# The env holds the force for a control period: evaluate M2, N2 at the predicted mid-hold
# state, so that e2 follows (5.17) to ~1e-4 (false: the textbook M2(q) u2 + N2(q, qd)).
zoh_midpoint: true
F2: null                 # interaction force at the slave tip [N] (null = zero)
# true: compensate the nominal pressure lag with the bounded lead of baselines/actuator.py
# (see computed_torque_pd.yaml); no-op, bit for bit, on ideal forces.
actuator_aware: false
lead_bound: 2.0
