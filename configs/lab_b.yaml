# Lab B: 3 event cameras and 6 frame cameras, a smaller lab with the robot at the B end.
#
# World frame (every rig file uses it): origin at the centre of the table surface, x along the
# table's length (player A at x < 0, player B at x > 0), y along the net, z up, metres. The floor
# is at z = -0.76; the table is 2.74 m x 1.525 m. Camera frame: x right, y down, z forward (the
# optical axis); look_at/up give the pose, with `up` the world direction that appears upwards in
# the image.
#
# Design:
# - One cage, 4.4 m x 3.2 m (x in [-2.2, 2.2], y in [-1.6, 1.6]), top at z = 1.7 (2.46 m above the
#   floor), and a bracket on the wall at y = 2.1 beside the middle of the table.
# - Event cameras: two on the top corners of the B end (3.2 m from the table centre, a 40 mm ball
#   about 5.3 px in radius), aimed a little towards their end and rolled by 14 degrees so that the
#   whole table fits; the third on the wall bracket at x = 0, y = 2.1, z = 2.1 (3.0 m, 5.7 px),
#   looking down across the table. Every point over the table up to 1 m is seen by all three
#   (checked on grids of 0.1 m and 0.05 m).
# - Frame cameras (1440 x 1080, 200 Hz): one on each cage corner, 25 cm under the top, with a wide
#   lens (f = 750 px, 88 x 72 degrees) looking along the table at the far end and beyond; one on
#   each long wall (f = 840 px), offset from the net and looking across at the opposite half.
# - Coverage (`rallies rig show configs/lab_b.yaml`, grid 0.1 m, 10 px margin): every point of the
#   play volume is seen by at least 3 frame cameras (4.5 on average, also with a 20 px margin).
#   About a third of the points, all behind the ends where the players stand, are seen by
#   exactly 3, so a player hiding the ball from one camera there leaves 2.
# Camera names: ev = event, fc = frame on a cage corner, fs = frame on a side wall; a / b is the end
# of player A (x < 0) / B (x > 0), 1 / 2 the side y < 0 / y > 0.
name: lab_b
description: "3 event cameras (two on the B-end corners, one beside the table) and 6 frame cameras"
play_volume:
  min: [-2.87, -1.0, -0.36]
  max: [2.87, 1.0, 1.24]
  exclude_under_table: true
cameras:
  # Event cameras on the top corners of the B end.
  - name: ev_b1
    kind: event
    resolution: [1280, 720]
    intrinsics: [851.2, 850.4, 641.8, 358.1]
    distortion_model: radtan
    distortion: [-0.081, 0.052, 0.0004, -0.0003]
    position: [2.2, -1.6, 1.7]
    look_at: [0.55, -0.15, 0.4]
    up: [0.1597, 0.1817, 0.9703]
  - name: ev_b2
    kind: event
    resolution: [1280, 720]
    intrinsics: [848.7, 848.1, 638.9, 361.4]
    distortion_model: radtan
    distortion: [-0.078, 0.047, -0.0002, 0.0005]
    position: [2.2, 1.6, 1.7]
    look_at: [0.55, 0.15, 0.4]
    up: [0.1597, -0.1817, 0.9703]
  # Event camera on the wall bracket beside the net (centre-left as seen from the B end).
  - name: ev_side
    kind: event
    resolution: [1280, 720]
    intrinsics: [850.3, 849.9, 640.6, 359.3]
    distortion_model: radtan
    distortion: [-0.083, 0.055, 0.0003, 0.0002]
    position: [0, 2.1, 2.1]
    look_at: [0, 0.35, 0.5]
    up: [0, 0, 1]
  # Frame cameras on the cage corners, looking at the far end.
  - name: fc_a1
    kind: frame
    resolution: [1440, 1080]
    intrinsics: [751.3, 750.51, 721.8, 537.7]
    distortion_model: radtan
    distortion: [-0.156, 0.077, 0.0003, -0.0002]
    position: [-2.2, -1.6, 1.45]
    look_at: [0.7, 0, 0.1]
    up: [0, 0, 1]
    frame_rate_hz: 200
    exposure_us: 1000
    bayer: RGGB
  - name: fc_a2
    kind: frame
    resolution: [1440, 1080]
    intrinsics: [747.9, 748.13, 716.9, 541.2]
    distortion_model: radtan
    distortion: [-0.163, 0.082, -0.0004, 0.0001]
    position: [-2.2, 1.6, 1.45]
    look_at: [0.7, 0, 0.1]
    up: [0, 0, 1]
    frame_rate_hz: 200
    exposure_us: 1000
    bayer: RGGB
  - name: fc_b1
    kind: frame
    resolution: [1440, 1080]
    intrinsics: [750.6, 750.02, 720.7, 542.9]
    distortion_model: radtan
    distortion: [-0.158, 0.081, 0.0001, 0.0004]
    position: [2.2, -1.6, 1.45]
    look_at: [-0.7, 0, 0.1]
    up: [0, 0, 1]
    frame_rate_hz: 200
    exposure_us: 1000
    bayer: RGGB
  - name: fc_b2
    kind: frame
    resolution: [1440, 1080]
    intrinsics: [749.2, 749.04, 718.6, 539.4]
    distortion_model: radtan
    distortion: [-0.165, 0.084, 0.0002, -0.0003]
    position: [2.2, 1.6, 1.45]
    look_at: [-0.7, 0, 0.1]
    up: [0, 0, 1]
    frame_rate_hz: 200
    exposure_us: 1000
    bayer: RGGB
  # Frame cameras on the side walls; fs_1 looks at the A half, fs_2 at the B half.
  - name: fs_1
    kind: frame
    resolution: [1440, 1080]
    intrinsics: [842.4, 841.28, 722.6, 541.7]
    distortion_model: radtan
    distortion: [-0.129, 0.068, -0.0003, -0.0002]
    position: [0.45, -2.1, 1.7]
    look_at: [-1, 0, -0.3]
    up: [0, 0, 1]
    frame_rate_hz: 200
    exposure_us: 1000
    bayer: RGGB
  - name: fs_2
    kind: frame
    resolution: [1440, 1080]
    intrinsics: [838.5, 838.55, 719.1, 536.8]
    distortion_model: radtan
    distortion: [-0.127, 0.073, 0.0004, 0.0001]
    position: [-0.45, 2.1, 1.7]
    look_at: [1, 0, -0.3]
    up: [0, 0, 1]
    frame_rate_hz: 200
    exposure_us: 1000
    bayer: RGGB
