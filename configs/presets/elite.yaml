# Elite human players (paper, Table I: shots up to about 26 m/s, spin up to about 150 rps, long
# rallies).
name: elite
description: elite players, fast topspin rallies with long exchanges
players: {a: human, b: human}
# People walking to and fro along the side walls of the cage (0, 1 or 2); the event rates of
# docs/results.md were measured without them.
background_people: 0
max_shots: 30
shots:
  speed_mps: [7, 26]
  spin_rps: [30, 150]
  backspin_speed_mps: [4, 12]
  backspin_rps: [20, 60]
  flat_spin_max_rps: 10
  spin_mix: {topspin: 0.65, backspin: 0.15, sidespin: 0.15, flat: 0.05}
  target_margins_m: {end: 0.08, side: 0.08, net: 0.30}
  behind_end_m: [0.3, 1.4]
  min_height_m: [0.10, 0.35]
  net_clearance_m: 0.01
serve:
  speed_mps: [3, 12]
  spin_rps: [30, 110]
  flat_spin_max_rps: 10
  spin_mix: {topspin: 0.15, backspin: 0.4, sidespin: 0.4, flat: 0.05}
  behind_end_m: [0.05, 0.35]
  height_m: [0.15, 0.35]
  lateral_m: [-0.6, 0.6]
  toss_m: [0.16, 0.50]
  first_bounce_m: [0.10, 0.45]
  second_bounce_m: [0.30, 1.15]
  side_margin_m: 0.10
  net_clearance_m: 0.01
outcomes: {miss: 0.09, net: 0.02, out: 0.02}
