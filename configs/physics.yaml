# Physics constants fitted by `rallies physics fit` on 112 measured flights
# (spin convention: perpendicular). Median pre-bounce RMS 4.4 mm, post-bounce (100 ms) RMS 27.7 mm.
flight:
  k_drag_per_m: 0.14928
  k_magnus: 0.001492
table:
  restitution: 0.9935
  friction: 0.2322
