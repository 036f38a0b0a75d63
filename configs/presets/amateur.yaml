# Amateur players (paper, Table I: slow shots up to about 8 m/s, modest spin, short rallies).
name: amateur
description: amateur players, slow shots with modest spin and short rallies
players: {a: human, b: human}
# People walking to and fro along the side walls of the cage (0, 1 or 2); the event rates of
# docs/results.md were measured without them.
background_people: 0
max_shots: 20
shots:
  speed_mps: [5, 8]
  spin_rps: [5, 40]
  backspin_speed_mps: [4.5, 7]
  backspin_rps: [5, 25]
  flat_spin_max_rps: 5
  spin_mix: {topspin: 0.35, backspin: 0.25, sidespin: 0.1, flat: 0.3}
  target_margins_m: {end: 0.20, side: 0.15, net: 0.30}
  behind_end_m: [0.0, 0.6]
  min_height_m: [0.12, 0.35]
  net_clearance_m: 0.02
serve:
  speed_mps: [3, 8]
  spin_rps: [5, 30]
  flat_spin_max_rps: 5
  spin_mix: {topspin: 0.3, backspin: 0.3, sidespin: 0.1, flat: 0.3}
  behind_end_m: [0.05, 0.30]
  height_m: [0.18, 0.40]
  lateral_m: [-0.5, 0.5]
  toss_m: [0.16, 0.40]
  first_bounce_m: [0.10, 0.45]
  second_bounce_m: [0.40, 1.10]
  side_margin_m: 0.15
  net_clearance_m: 0.02
outcomes: {miss: 0.18, net: 0.06, out: 0.06}
