# Ball cannon and robot (paper, Table I): the cannon at player A's end launches every ball with
# the same direction at about 6.5 m/s onto the robot's half; the robot at B's end returns it. Each
# cannon ball starts a new rally (the cannon never returns).
name: robot
description: ball cannon (fixed launch at 6.5 m/s) against a returning robot
players: {a: cannon, b: robot}
# People walking to and fro along the side walls of the cage (0, 1 or 2): one here, someone
# fetching balls while the cannon's operator stands behind it (docs/results.md, Event rates).
background_people: 1
max_shots: 2
cannon:
  position_m: [-1.70, 0.0, 0.30]
  direction: [0.9563, 0.0, 0.2924]  # 17 degrees up along +x: first bounce near x = 0.7
  speed_mps: 6.5
  speed_jitter_mps: 0.05
  spin_rps: [0.0, 15.0, 0.0]        # light topspin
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
outcomes: {miss: 0.05, net: 0.02, out: 0.03}
