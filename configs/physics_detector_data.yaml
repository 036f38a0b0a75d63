# The physics constants the detector's data sets were simulated with (the calibration of
# 2026-12-17: measured spins held fixed in the fit; docs/physics.md). scripts/detector-data,
# scripts/light-study and scripts/train-detector pass this file (`--physics`), and so do the
# evaluations of docs/results.md that track or simulate on those sets, so that the shipped models
# and their figures stay reproducible after the defaults moved to a newer calibration.
flight:
  k_drag_per_m: 0.1493
  k_magnus: 0.00149
table:
  restitution: 0.9935
  friction: 0.2322
