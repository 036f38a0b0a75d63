#pragma once
// Bracketed scalar root finding shared by the contact search and the shot solver.
#include <type_traits>

namespace rallies::physics {

/// Illinois regula falsi on g over [a, b], where g(a) = ga and g(b) = gb lie on opposite sides of
/// zero (gb may be zero). Returns the end of the final bracket on gb's side, so g(result) is never
/// on ga's side: the first point at or past the crossing, within `tol` of it. A step that would
/// leave the bracket is replaced by bisection; at most `max_iter` iterations.
template <class G>
double illinoisRoot(G&& g, double a, double b, double ga, double gb, double tol,
                    int max_iter = 100) {
  static_assert(std::is_invocable_r_v<double, G, double>, "g must map a double to a double");
  const bool a_positive = ga > 0.0;
  int side = 0;
  for (int it = 0; it < max_iter && b - a > tol; ++it) {
    const double c = (a * gb - b * ga) / (gb - ga);
    const double tc = (c > a && c < b) ? c : 0.5 * (a + b);
    const double gc = g(tc);
    if ((gc > 0.0) == a_positive) {
      a = tc;
      ga = gc;
      if (side == -1) gb *= 0.5;
      side = -1;
    } else {
      b = tc;
      gb = gc;
      if (side == 1) ga *= 0.5;
      side = 1;
    }
  }
  return b;
}

}  // namespace rallies::physics
