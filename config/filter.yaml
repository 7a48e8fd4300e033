# Pose filter settings (`lapnav filter --config config/filter.yaml`). Every field is optional;
# the values below are the defaults. core/filter/pose_filter.hpp has the maths.
filter:
  model: cv                  # cv: constant velocity; ca: constant acceleration
  # How fast the filter follows motion: the natural frequency of the steady-state filter.
  # Higher: less lag, more jitter. bench/ (filter_error_vs_lag) sweeps it.
  responsiveness_hz: 2.0
  nominal_rate_hz: 40.0      # the tracker's update rate (Aurora 40 Hz)
  # position_process_noise: 52.0    # overrides responsiveness: mm^2/s^3 (cv) or mm^2/s^5 (ca)
  # rotation_process_noise: 5.5e-3  # rad^2/s^3
  position_sigma_mm: 0.29    # measurement noise per axis (Aurora: 0.5 mm RMS in 3D)
  rotation_sigma_deg: 0.17   # per axis (0.3 deg RMS)
  quality_reference_mm: 0.5  # sigmas grow with the device's quality value beyond this
  gate_probability: 0.9999   # chi-square innovation gate; 1 turns it off
  reinit_after_rejections: 2 # consecutive gated samples that start a candidate move (2 more confirm it)
  reinit_gap_ms: 500         # a gap this long restarts the filter
  horizon_ms: 100            # how far past the newest sample poses are predicted
  # A frame is drawn at its capture time, when later samples have arrived: the poses around
  # it are smoothed with up to this many of them (fixed-lag RTS smoother; 0: off).
  smoothing_steps: 8
  five_dof: false            # single-coil sensors: no roll (NDI reports qz = 0)
  # The measurement noise learned from the samples: the sigmas above are its floor. Noise grows
  # near metal and towards the field's edge while the quality value may read nominal.
  learn_noise: true
  noise_window_s: 4          # shorter adapts sooner and wanders more (bench_learned_noise)
  noise_max_ratio: 10        # the learned noise at most this many times the sigmas above
  tools: {}                  # per port handle or bird, over the defaults above, e.g.
  #  "0B": {five_dof: true, responsiveness_hz: 4.0}
