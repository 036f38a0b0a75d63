# Physics constants fitted by `rallies physics fit` on 112 measured flights
# (spin convention: perpendicular). Median pre-bounce RMS 6.0 mm, post-bounce (100 ms) RMS 34.5 mm.
flight:
  k_drag_per_m: 0.14903
  k_magnus: 0.001633
table:
  restitution: 0.9939
  friction: 0.2436
