# Lab A: 4 event cameras and 14 frame cameras around one table.
#
# World frame (every rig file uses it): origin at the centre of the table surface, x along the
# table's length (player A at x < 0, player B at x > 0), y along the net, z up, metres. The floor
# is at z = -0.76; the table is 2.74 m x 1.525 m. Camera frame: x right, y down, z forward (the
# optical axis); look_at/up give the pose, with `up` the world direction that appears upwards in
# the image.
#
# Design:
# - Inner cage, 4.0 m x 3.2 m (x in [-2.0, 2.0], y in [-1.6, 1.6]), top beams at z = 1.9 (2.66 m
#   above the floor). One event camera on each top corner looks down at the table; the centre of
#   the table is 3.19 m away, so a 40 mm ball appears about 5.3 px in radius. Each event camera is
#   aimed a little towards its own end and rolled by 14 degrees so that its image contains the
#   whole table and the air above it up to 1 m: every such point is seen by all four (checked
#   on grids of 0.1 m and 0.05 m).
# - Frame cameras (1440 x 1080, 200 Hz): six on the inner cage (one 15 cm under each event camera,
#   f = 1000 px, 71 x 57 degrees, looking across the net at the far half, and two spin cameras
#   with long lenses on the middles of the long top beams, below) and eight on an outer cage,
#   6.4 m x 4.4 m (x in [-3.2, 3.2], y in [-2.2, 2.2]) with its top at z = 2.4 (3.16 m above the
#   floor), f = 1000 px: the four corners look at their own end, the middles of the long sides at
#   the table, the middles of the ends over the players' heads along the table.
# - Coverage (`rallies rig show configs/lab_a.yaml`, grid 0.1 m, 10 px margin): every point of the
#   play volume is seen by at least 6 frame cameras (9.95 on average), so that 3 remain when
#   players and the robot hide the ball from several of them.
# Camera names: ev = event, fi = frame on the inner cage, fo = frame on the outer cage, si = spin
# camera on the inner cage; a / b is the end of player A (x < 0) / B (x > 0), 1 / 2 the side
# y < 0 / y > 0, m the middle of a side.
name: lab_a
description: "4 event cameras on an inner cage, 14 frame cameras (2 of them spin cameras) on an inner and an outer cage"
play_volume:
  # Ball centres the rig must observe: 1.5 m behind each end line, 0.24 m beyond each side line,
  # from 0.4 m above the floor to 1.24 m above the table. Points under the table are hidden by it.
  min: [-2.87, -1.0, -0.36]
  max: [2.87, 1.0, 1.24]
  exclude_under_table: true
cameras:
  # Event cameras (Prophesee EVK4-like, 1280 x 720), inner-cage top corners.
  - name: ev_a1
    kind: event
    resolution: [1280, 720]
    intrinsics: [851.2, 850.4, 641.8, 358.1]
    distortion_model: radtan
    distortion: [-0.081, 0.052, 0.0004, -0.0003]
    position: [-2, -1.6, 1.9]
    look_at: [-0.5, -0.15, 0.4]
    up: [-0.1681, 0.1739, 0.9703]
  - name: ev_a2
    kind: event
    resolution: [1280, 720]
    intrinsics: [848.7, 848.1, 638.9, 361.4]
    distortion_model: radtan
    distortion: [-0.078, 0.047, -0.0002, 0.0005]
    position: [-2, 1.6, 1.9]
    look_at: [-0.5, 0.15, 0.4]
    up: [-0.1681, -0.1739, 0.9703]
  - name: ev_b1
    kind: event
    resolution: [1280, 720]
    intrinsics: [850.3, 849.9, 640.6, 359.3]
    distortion_model: radtan
    distortion: [-0.083, 0.055, 0.0003, 0.0002]
    position: [2, -1.6, 1.9]
    look_at: [0.5, -0.15, 0.4]
    up: [0.1681, 0.1739, 0.9703]
  - name: ev_b2
    kind: event
    resolution: [1280, 720]
    intrinsics: [849.5, 849, 642.3, 357.6]
    distortion_model: radtan
    distortion: [-0.079, 0.049, -0.0004, -0.0001]
    position: [2, 1.6, 1.9]
    look_at: [0.5, 0.15, 0.4]
    up: [0.1681, -0.1739, 0.9703]
  # Frame cameras on the inner cage: under each event camera, looking at the far half.
  - name: fi_a1
    kind: frame
    resolution: [1440, 1080]
    intrinsics: [1001.3, 1000.51, 721.8, 537.7]
    distortion_model: radtan
    distortion: [-0.101, 0.062, 0.0003, -0.0002]
    position: [-2, -1.6, 1.75]
    look_at: [0.9, 0, 0.2]
    up: [0, 0, 1]
    frame_rate_hz: 200
    exposure_us: 1000
    bayer: RGGB
  - name: fi_a2
    kind: frame
    resolution: [1440, 1080]
    intrinsics: [997.9, 998.13, 716.9, 541.2]
    distortion_model: radtan
    distortion: [-0.108, 0.067, -0.0004, 0.0001]
    position: [-2, 1.6, 1.75]
    look_at: [0.9, 0, 0.2]
    up: [0, 0, 1]
    frame_rate_hz: 200
    exposure_us: 1000
    bayer: RGGB
  - name: fi_b1
    kind: frame
    resolution: [1440, 1080]
    intrinsics: [1000.6, 1000.02, 720.7, 542.9]
    distortion_model: radtan
    distortion: [-0.103, 0.066, 0.0001, 0.0004]
    position: [2, -1.6, 1.75]
    look_at: [-0.9, 0, 0.2]
    up: [0, 0, 1]
    frame_rate_hz: 200
    exposure_us: 1000
    bayer: RGGB
  - name: fi_b2
    kind: frame
    resolution: [1440, 1080]
    intrinsics: [999.2, 999.04, 718.6, 539.4]
    distortion_model: radtan
    distortion: [-0.11, 0.069, 0.0002, -0.0003]
    position: [2, 1.6, 1.75]
    look_at: [-0.9, 0, 0.2]
    up: [0, 0, 1]
    frame_rate_hz: 200
    exposure_us: 1000
    bayer: RGGB
  # Spin cameras, on the middle of the long top beams: long lenses (f = 3000 px, 27 x 20 degrees)
  # and a 200 us exposure, for the dotted ball (docs/labelling.md, "Spin"). si_a looks at the air
  # over the A half, si_b over the B half, 2.4 m away: the ball is about 25 px in radius, a dot
  # about 2.6 px, over a window of about 1.1 x 0.8 m. Their short exposure keeps them out of the
  # triangulation (its time base is the 1 ms exposure of the others).
  - name: si_a
    kind: frame
    resolution: [1440, 1080]
    intrinsics: [3004.1, 3003.2, 722.6, 541.7]
    distortion_model: radtan
    distortion: [-0.021, 0.012, -0.0001, -0.0001]
    position: [0, -1.6, 1.9]
    look_at: [-0.75, 0, 0.35]
    up: [0, 0, 1]
    frame_rate_hz: 200
    exposure_us: 200
    bayer: RGGB
  - name: si_b
    kind: frame
    resolution: [1440, 1080]
    intrinsics: [2997.6, 2998.3, 719.1, 536.8]
    distortion_model: radtan
    distortion: [-0.019, 0.014, 0.0001, 0.0001]
    position: [0, 1.6, 1.9]
    look_at: [0.75, 0, 0.35]
    up: [0, 0, 1]
    frame_rate_hz: 200
    exposure_us: 200
    bayer: RGGB
  # Frame cameras on the outer cage: top corners, looking at their own end.
  - name: fo_a1
    kind: frame
    resolution: [1440, 1080]
    intrinsics: [1000.2, 999.74, 723.3, 540.4]
    distortion_model: radtan
    distortion: [-0.107, 0.064, -0.0001, 0.0003]
    position: [-3.2, -2.2, 2.4]
    look_at: [-1.6, 0, 0.3]
    up: [0, 0, 1]
    frame_rate_hz: 200
    exposure_us: 1000
    bayer: RGGB
  - name: fo_a2
    kind: frame
    resolution: [1440, 1080]
    intrinsics: [1001.8, 1000.86, 717.8, 542.1]
    distortion_model: radtan
    distortion: [-0.101, 0.067, 0.0002, 0.0002]
    position: [-3.2, 2.2, 2.4]
    look_at: [-1.6, 0, 0.3]
    up: [0, 0, 1]
    frame_rate_hz: 200
    exposure_us: 1000
    bayer: RGGB
  - name: fo_b1
    kind: frame
    resolution: [1440, 1080]
    intrinsics: [999.6, 999.32, 720.3, 538.2]
    distortion_model: radtan
    distortion: [-0.101, 0.062, 0.0003, -0.0002]
    position: [3.2, -2.2, 2.4]
    look_at: [1.6, 0, 0.3]
    up: [0, 0, 1]
    frame_rate_hz: 200
    exposure_us: 1000
    bayer: RGGB
  - name: fo_b2
    kind: frame
    resolution: [1440, 1080]
    intrinsics: [997.4, 997.78, 721.5, 543.1]
    distortion_model: radtan
    distortion: [-0.108, 0.067, -0.0004, 0.0001]
    position: [3.2, 2.2, 2.4]
    look_at: [1.6, 0, 0.3]
    up: [0, 0, 1]
    frame_rate_hz: 200
    exposure_us: 1000
    bayer: RGGB
  # Middles of the long sides, looking at the table.
  - name: fo_m1
    kind: frame
    resolution: [1440, 1080]
    intrinsics: [1001.1, 1000.37, 717.2, 538.9]
    distortion_model: radtan
    distortion: [-0.103, 0.066, 0.0001, 0.0004]
    position: [0, -2.2, 2.4]
    look_at: [0, 0, 0.2]
    up: [0, 0, 1]
    frame_rate_hz: 200
    exposure_us: 1000
    bayer: RGGB
  - name: fo_m2
    kind: frame
    resolution: [1440, 1080]
    intrinsics: [1000.9, 1000.23, 722, 539.8]
    distortion_model: radtan
    distortion: [-0.11, 0.069, 0.0002, -0.0003]
    position: [0, 2.2, 2.4]
    look_at: [0, 0, 0.2]
    up: [0, 0, 1]
    frame_rate_hz: 200
    exposure_us: 1000
    bayer: RGGB
  # Middles of the ends, over the players, looking along the table.
  - name: fo_a
    kind: frame
    resolution: [1440, 1080]
    intrinsics: [998.8, 998.76, 719.5, 541.4]
    distortion_model: radtan
    distortion: [-0.104, 0.063, -0.0003, -0.0002]
    position: [-3.2, 0, 2.4]
    look_at: [0.5, 0, 0]
    up: [0, 0, 1]
    frame_rate_hz: 200
    exposure_us: 1000
    bayer: RGGB
  - name: fo_b
    kind: frame
    resolution: [1440, 1080]
    intrinsics: [1000.4, 999.88, 721, 537.3]
    distortion_model: radtan
    distortion: [-0.102, 0.068, 0.0004, 0.0001]
    position: [3.2, 0, 2.4]
    look_at: [-0.5, 0, 0]
    up: [0, 0, 1]
    frame_rate_hz: 200
    exposure_us: 1000
    bayer: RGGB
