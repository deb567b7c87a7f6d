# `octarm reproduce chapter5`: thesis Chapter 5 teleoperation (Figures 5.1-5.4) re-run through
# OctArm/Teleop-v0: the 2-link master follows trajectory (5.36) under (5.8)-(5.9) inside the
# env; the baseline teleop_feedback_linearization drives the planar 3-section slave from the
# observation only ((5.13)-(5.14), null-space tracking (5.19)-(5.23) with the corrected sign,
# manipulability sub-task (5.25)-(5.37), gains (5.35)).
env_id: OctArm/Teleop-v0
trajectory: thesis              # (5.36): x_d = [0.01 sin t, 1 + 0.01 cos t]
control_hz: 1000                # the thesis's 1 kHz loop
seed: 0
baseline: teleop_feedback_linearization
final_window: 1.0               # s: "final error" = max |e| over the last final_window
runs:
  # name -> sensor noise [dB SNR] (null = none), baseline overrides, durations [s]
  noisy:                        # Figures 5.1-5.4: 40 dB additive white Gaussian sensor noise
    noise_snr_db: 40.0
    overrides: {}
    seconds: 20.0
    quick_seconds: 1.0
  noiseless:                    # the exponential decay of e1, e2 against the poles of (5.11), (5.17)
    noise_snr_db: null
    overrides: {}
    seconds: 10.0
    quick_seconds: 2.5          # two peaks of |e1| (period pi / 2.78 s = 1.13 s)
  thesis_subtask:               # the sub-task (5.29) alone, without the baseline's limit term
    noise_snr_db: null
    overrides: {limit_gain: 0.0}
    seconds: 10.0
    quick_seconds: 2.0
figure_run: noisy               # the run of Figures 5.1-5.4 (the noiseless one is overlaid)
reference_run: noiseless
e2_fit_window: [0.7, 4.0]       # s, after the fast pole of (5.17) has died out (clipped to the run)
