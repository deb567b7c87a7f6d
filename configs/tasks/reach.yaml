# OctArm/Reach-v0: bring the tip of the planar 3-section arm (generalized forces) to a target
# point, optionally past spherical obstacles the backbone must not touch (envs/README.md, Reach).
episode_seconds: 5.0
n_obstacles: 1                  # obstacles per episode (0 = plain reaching); fixes the obs size
spatial: false                  # true: the spatial 3-section arm (SpatialPCC, 9 DOF, 3-D spheres)
reward:
  # cost = tip_weight (tip_error / tip_scale)^2
  #        + proximity_weight sum_i max(0, 1 - clearance_i / proximity_scale)^2
  #        + action_weight mean(a^2);  reward = 1 / (1 + cost)
  tip_weight: 1.0
  tip_scale: 0.05               # m: reward 1/2 at 5 cm from the target
  proximity_weight: 1.0
  proximity_scale: 0.05         # m: the hinge starts 5 cm from an obstacle's surface
  action_weight: 0.01
start:
  # initial shape at rest: s ~ s0 (1 +- s_jitter), k ~ U(-k_max, k_max), resampled until the
  # static holding force (G + B + E) is within max_static_fraction * tau_max. The default is
  # the rest shape (straight, s = s0): an equilibrium, so doing nothing is safe and every
  # contact is the policy's doing (a bent start springs back and may hit an obstacle at once)
  s_jitter: 0.0
  k_max: 0.0
  max_static_fraction: 0.8
target:
  # the target is the tip of a random "goal shape" drawn like the start (but wider), its
  # distance from the initial tip in `distance` (max_tries draws, else the last one); the goal
  # shape is not observed
  s_jitter: 0.15
  k_max: 3.0
  max_tries: 200
  distance: [0.15, 0.5]         # m: the target's distance from the initial tip
  max_static_fraction: 0.8
obstacles:
  # spheres centred in the arm's plane (Y = 0): in the X-Z plane a disc of the same radius.
  # Candidate: on the straight line in configuration space from the start to the goal shape,
  # the shape at U(along); a random backbone point of it (section >= min_section); the centre
  # at distance radius + placement_margin + U(0, offset) from it in a random direction; radius
  # U(radius). It is kept only if that whole configuration path (checked at path_samples
  # shapes) keeps placement_margin from its surface (start_margin from the initial shape), the
  # target placement_margin too, and it does not overlap
  # an earlier obstacle: a collision-free motion always exists, and the obstacle lies close
  # to it. After max_tries failures the obstacle is parked harmlessly at `parking` (below
  # the base).
  along: [0.3, 0.7]
  min_section: 2                # 1-based
  offset: 0.05                  # m
  radius: [0.04, 0.08]          # m
  placement_margin: 0.03        # m
  start_margin: 0.1             # m: clearance from the initial shape (room to explore at first)
  path_samples: 11
  max_tries: 1000               # candidates (evaluated 16 at a time; ~10 ms per reset)
  parking: [0.0, -1.0]          # m (X, Z)
# backbone points per section checked for contact (plus the base); spacing <= s_max / n
contact_points_per_section: 16
