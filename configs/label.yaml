# Labelling pipeline configuration (rallies label REC --config configs/label.yaml).
# Every value here is the built-in default; docs/labelling.md explains each stage.

detector:                  # frame-camera ball detection (OpenCV scale: hue 0..180, S and V 0..255)
  blur_sigma_px: 0.8       # Gaussian blur of the demosaiced frame
  gain: 1.0                # DN -> 8 bit: (v - black) * 255 / (full - black) * gain
  hue_min: 4               # orange: the ball's hue is about 12; the red racket's 0
  hue_max: 22
  saturation_min: 170      # the lab's brown floor has S about 150
  value_min: 30
  motion_filter: true      # gate colour blobs by the grey difference to the previous frame
  motion_threshold: 8.0    # grey-level change that counts as motion
  min_moving_fraction: 0.2 # share of a blob's pixels that must have changed
  open_px: 1               # opening radius of the colour mask (thin, false-coloured lines)
  close_px: 1              # closing radius of the colour mask (the ball's dark dots)
  min_area_px: 8.0         # smallest blob, holes filled
  min_circularity: 0.5     # area / area of the minimum enclosing circle
  min_circularity_still: 0.7  # for a blob that did not move, near a predicted ball
  min_distance_m: 0.5      # radius test: f R / d for d in [min, max], +- radius_tolerance
  max_distance_m: 9.0
  radius_tolerance: 0.4
  max_blur_px: 40.0        # extra enclosing radius allowed for motion blur

black_level_dn: -1         # frames' black level; negative: 1/64 of full scale

triangulation:
  inlier_px: 3.0           # reprojection error above which a detection is an outlier
  min_views: 2
  sigma_px: 0.5            # detection noise assumed for the point covariance
  robust: true             # hypotheses from camera pairs, best consensus wins

contacts: recording        # segment at the recording's contacts (hand labels) or 'auto'
contact_detection:         # automatic contacts from the triangulated trajectory
  break_m: 0.010           # deviation from the extrapolated flight that starts a new one
  window: 12               # points of the local fit
  confirm: 2               # further deviating points needed (else: an outlier)
  max_gap_ms: 40           # a longer gap ends a flight without a contact
  table_band_m: 0.03       # contact classification bands
  net_band_m: 0.05
  min_repeat_ms: 30        # a second contact of the same kind this soon is dropped

fit:                       # per-segment, per-axis polynomial
  degree: 3
  min_points: 4
  contact_guard_ms: 1.0    # points this close to a contact are left out (blurred over it)
  outlier_m: 0.02          # points further from the first fit are dropped, then refit
  extrapolate_ms: 10       # labels reach this far beyond a segment's first and last point

velocity: backward_difference  # as the paper (lags half a sample); or 'analytic'
label_rate_hz: 1000
roi_tracking: true         # once tracked, search only around the predicted ball
roi_margin_px: 60
visibility_margin_px: 0

spin:                      # spin from the dotted ball (docs/labelling.md, stage 6)
  enabled: true
  min_ball_radius_px: 12   # smaller balls are not searched for dots
  dark_ratio: 0.6          # a dot pixel is darker than this share of the ball around it
  limb_fraction: 0.85      # dots further out than this share of the radius are dropped
  min_dot_area_px: 2
  max_dot_area_fraction: 0.08  # of the ball's disc: larger dark patches are not dots
  hash_bin_deg: 2          # geometric hashing: bins of the angle between two dots
  pair_tolerance_deg: 4    # an observed pair matches a pattern pair within this
  inlier_deg: 6            # an observed dot is explained within this of a pattern dot
  min_inliers: 4           # dots an orientation must explain
  min_orientations: 4      # per flight
  max_spin_rps: 160        # aliases up to this are candidates
  outlier_deg: 12          # orientations further from the fitted rotation are dropped
  magnus_margin_mps2: 1.5  # Magnus mismatch by which the best alias must beat the next
  magnus_ratio: 2          # ...and by this factor (else: flagged)
  pool_tolerance_us: 20    # cameras' mid-exposure times that pool their dots
