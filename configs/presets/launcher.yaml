# A clean set as in Ziegler et al.: a ball launcher at player A's end and nobody in the scene.
# Each rally is one launched ball (no return): it bounces on B's half and flies off.
name: launcher
description: ball launcher alone (no players), one ball per rally
players: {a: cannon, b: robot}
show_players: false
max_shots: 1
cannon:
  position_m: [-1.70, 0.0, 0.30]
  direction: [0.9563, 0.0, 0.2924]
  speed_mps: 6.5
  speed_jitter_mps: 0.3
  spin_rps: [0.0, 15.0, 0.0]
shots:
  speed_mps: [5.5, 8]
  spin_rps: [5, 40]
  backspin_speed_mps: [5, 7]
  backspin_rps: [5, 20]
  flat_spin_max_rps: 5
  spin_mix: {topspin: 0.6, backspin: 0.2, sidespin: 0.1, flat: 0.1}
  target_margins_m: {end: 0.20, side: 0.20, net: 0.40}
  behind_end_m: [0.10, 0.30]
  min_height_m: [0.15, 0.30]
  net_clearance_m: 0.03
outcomes: {miss: 0.0, net: 0.0, out: 0.0}
