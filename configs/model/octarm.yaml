# Default OctArm-like planar 3-section arm (docs/MODEL.md section 3). The thesis gives no
# masses or stiffnesses; these are chosen to be physically plausible for a pneumatic
# McKibben arm of the OctArm's size (about 1.1 m long, tapered from a ~0.1 m base):
#  - masses taper base -> tip (1.2, 0.8, 0.5 kg: rubber, braid, end plates, air lines).
#  - ke (N/m): axial stiffness of three parallel extensor muscles; with the masses it puts
#    the first extension mode near 4 Hz, slow enough for a 1 kHz loop, fast enough to track
#    the 1 Hz trajectory (3.24).
#  - kb (N*m^2) is the bending stiffness EI; kb/s0 is the rotational stiffness of a
#    section (about 21, 12, 5 N*m/rad), which puts the first bending mode near 1 Hz,
#    as soft arms of this size show.
#  - limits: lengths from 0.65x to 1.45x the rest length (McKibben extensors typically
#    extend 30-50 %), curvatures up to a bend radius of ~10-12 cm; the thesis
#    trajectories (3.24), (3.25) stay well inside them.
#  - tau_s_max (N), tau_k_max (N*m^2): generalized-force limits, about 5x what holding
#    the thesis trajectories statically needs.
#  - damping: zero by default for thesis fidelity (the thesis model has none).
#  - radius: cross-section radius for the optional rotary inertia; 0 = off (thesis).
gravity: [0.0, 0.0]        # (gX, gZ) m/s^2; the thesis arm lies on a horizontal table
sections:
  - {mass: 1.2, s0: 0.38, ke: 800.0, kb: 8.0, damping_s: 0.0, damping_k: 0.0, radius: 0.0,
     s_min: 0.25, s_max: 0.55, k_max: 8.0, tau_s_max: 150.0, tau_k_max: 40.0}
  - {mass: 0.8, s0: 0.34, ke: 500.0, kb: 4.0, damping_s: 0.0, damping_k: 0.0, radius: 0.0,
     s_min: 0.22, s_max: 0.50, k_max: 10.0, tau_s_max: 100.0, tau_k_max: 25.0}
  - {mass: 0.5, s0: 0.38, ke: 300.0, kb: 2.0, damping_s: 0.0, damping_k: 0.0, radius: 0.0,
     s_min: 0.25, s_max: 0.55, k_max: 12.0, tau_s_max: 60.0, tau_k_max: 15.0}
