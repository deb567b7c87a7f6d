# The teleoperation slave of thesis Chapter 5 with a joint-limit margin on its commanded
# acceleration u2 of (5.14) (baselines/teleop.py LimitGuard): a critically damped wall
# guard_margin * range inside each length and curvature limit, enforced by saturation in the
# null space, so the coordination error still follows (5.17) while the redundancy allows.
# The law of (5.13)-(5.37) without it rides ~0.03 m above s_min on s1 and leaves its limits
# under white action noise of 0.5 % of tau_max within ~3 s (README "Learned agents").
extends: teleop_feedback_linearization
guard_margin: 0.05       # fraction of each variable's range (chosen on the validation seeds)
