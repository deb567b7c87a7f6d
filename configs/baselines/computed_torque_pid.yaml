# Computed-torque PD with integral action (baselines/computed_torque.py): an integral force that
# removes the static error a constant force error (regulator gain, model) leaves the PD, clamped
# to integral_limit x the action bound. Gains chosen on the validation seeds (1000-1009,
# tracking_sines, rig and nominal), lengths only: curvature integrals or larger ones fail 1-9 of
# 10 nominal episodes (0 for the PD), the integral winding up on the PD's tracking lag. On the rig it does not prevent the hard-limit trips: the
# thesis's length gains give a loop stiffness M_hat kp of 13-17 N/m on s1, s2 against elastic
# stiffnesses of 700-800 N/m, so a 15 % stiffness error makes the loop unstable, which no
# integral can fix (README "Sim-to-real: the rig scenario").
extends: computed_torque_pd
integral_gain: [1.0, 0.0, 1.0, 0.0, 50.0, 0.0]     # 1/s^3, order [s1, k1, s2, k2, s3, k3]
integral_limit: 0.3
