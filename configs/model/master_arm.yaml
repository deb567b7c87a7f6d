# Master arm of the teleoperation system (thesis Chapter 5, (5.1)): a 2-link planar
# revolute arm moving in the X-Z plane of the slave, joint angles measured from +Z
# toward +X. The thesis gives only the link lengths l1 = l2 = 0.6 m; the rest is chosen:
#  - masses: 1 kg per link (a light aluminium haptic-style arm of this size).
#  - uniform rods: centre of mass at mid-link, lc = l/2 = 0.3 m, and inertia about the
#    centre of mass I = m l^2 / 12 = 1 * 0.36 / 12 = 0.03 kg*m^2.
#  - gravity (gX, gZ) [m/s^2]: zero, as the thesis arm works in a horizontal plane.
#  - damping [N*m*s/rad] per joint: zero by default (thesis model has none).
l1: 0.6
l2: 0.6
m1: 1.0
m2: 1.0
lc1: 0.3
lc2: 0.3
I1: 0.03
I2: 0.03
gravity: [0.0, 0.0]
damping: [0.0, 0.0]
