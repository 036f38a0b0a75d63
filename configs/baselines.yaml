# Parameters of the classical baselines (docs/baselines.md), tuned by
#   rallies eval tune-baselines out/detector-data/baselines-train --out configs/baselines.yaml
# (7 recordings, miss penalty 20 px, 1 pass(es), 715 s). Objective (px) per method, start -> tuned: eros-hough 14.59 -> 11.96; median 7.66 -> 7.27; particle 17.80 -> 12.78; alberico 4.06 -> 3.09;
median:
  roi_half_size_px: 45
  window_us: 1000
  max_events: 256
  min_events: 6
  update_every_events: 16
  velocity_span_us: 5000
particle:
  particles: 32
  sigma_px: 2
  r_min_px: 3
  r_max_px: 24
  bins: 64
  inlier_px: 1
  negbias: 2
  truethresh: 0.3
  roi_margin_px: 10
  max_queue_events: 128
  max_queue_age_us: 20000
  events_per_update_per_r: 3.141592653589793
  min_events_per_update: 8
  resample_every_step: true
  seed: 1
  velocity_span_us: 3000
eros_hough:
  eros_k: 7
  eros_alpha: 0.3
  roi_half_size_px: 40
  detect_period_us: 1000
  velocity_span_us: 3000
  hough:
    r_min_px: 3
    r_max_px: 24
    r_step_px: 1
    active_threshold: 50
    min_support: 0.2
    min_contrast: 0.2
    min_z: 5
alberico:
  batch_us: 3000
  roi_half_size_px: 40
  threshold: 0.05
  dbscan_eps: 0.05
  dbscan_min_points: 4
  time_weight: 0.1
  min_cluster_points: 8
  min_circularity: 0.5
  r_min_px: 3
  r_max_px: 24
  sub_windows: 3
  min_fit_points: 6
  velocity_span_us: 3000
