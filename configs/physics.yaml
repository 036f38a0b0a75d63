# Physics constants fitted by `rallies physics fit` on 96 measured flights
# (spin convention: perpendicular). Median pre-bounce RMS 4.2 mm, post-bounce (100 ms) RMS 18.8 mm.
flight:
  k_drag_per_m: 0.15000
  k_magnus: 0.002725
table:
  restitution: 0.9955
  friction: 0.2247
