# Resolved-rate reaching (OctArm/Reach-v0): the thesis's resolved-rate law (4.6) on the tip
# Jacobian with range weighting, integrated into a reference that computed torque (3.3) tracks;
# obstacle avoidance by a repulsive tip term and a null-space body term (baselines/reach.py).
gain: 4.0                  # 1/s    xdot = gain (target - tip)
max_speed: 0.4             # m/s    |xdot| limit (the tip moves on a line at bounded speed)
max_accel: 2.0             # m/s^2  limit of the change of xdot
tip_feedback: measured     # measured (observed tip, integral action) | reference (tip(q_r))
influence: 0.08            # m      obstacle influence distance (tip and body terms)
avoid_speed: 0.3           # m/s    repulsive tip speed at an obstacle's surface
k_avoid: 2.0               # 1/s    null-space body avoidance (0: off)
k_rest: 0.5                # 1/s    null-space pull toward the rest shape (low holding forces)
limit_margin: 0.1          # fraction of the range near a limit where the null space pushes back
kp: 1000.0                 # 1/s^2  computed-torque gains (ideal torques): 400/40 lose a plant 20 %
kv: 65.0                   # 1/s    softer in bending than the model (M Kp below the stiffness error)
kp_pneumatic: 400.0        # 1/s^2  the gains with actuation="pneumatic" (env.unwrapped.actuation):
kv_pneumatic: 40.0         # 1/s    the 50 ms pressure lag turns 1000/65 into a ~3 cm limit cycle
# true: compensate the nominal pressure lag with the bounded lead of baselines/actuator.py
# (see computed_torque_pd.yaml); no-op, bit for bit, on ideal forces.
actuator_aware: false
lead_bound: 2.0
