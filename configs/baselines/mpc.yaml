# Nonlinear MPC on the nominal model (baselines/mpc.py: CasADi + IPOPT, multiple shooting with
# one implicit-midpoint step per sample, Gauss-Newton, an estimated disturbance force). Weights
# in the order [s1, k1, s2, k2, s3, k3]; a number means the same weight for every DOF.
horizon: 6               # prediction steps of one control period each (6 x 10 ms at 100 Hz)
n_nodes: 2               # Gauss-Legendre nodes per section of the CasADi model (0.7 % model error)
q_weight: [2000.0, 100.0, 2000.0, 100.0, 2000.0, 100.0]   # configuration error, 1/m^2 and m^2
qd_weight: [2.0, 0.1, 2.0, 0.1, 2.0, 0.1]               # velocity error, s^2/m^2 and m^2 s^2
acc_weight: 0.001        # acceleration minus qdd_d (> 0)
terminal_weight: 10.0    # factor on the last step's state weights
state_bounds: true       # predicted configurations inside the model's limits
# IPOPT per solve (warm-started from the shifted previous solution, print_level 0)
max_iter: 3
max_cpu_time: 0.05       # s
tol: 1.0e-6
# offset-free MPC: a disturbance force d, held over the horizon, is updated each step by this
# fraction of what the last plan's predicted momentum missed (0: off; 1: dead-beat)
disturbance_gain: 0.8
# the plan's step and the period of the solves, a multiple of the env's control period: at
# 1 kHz (tracking_thesis) a solve every 10th step, the force held in between
sample_time: 0.01        # s
# further IPOPT options: no gradient-based scaling (saves a Jacobian per solve), the adaptive
# barrier update (fewer iterations from a warm start)
ipopt_options: {nlp_scaling_method: none, mu_strategy: adaptive}
