#include "rally_plot.hpp"

#include <algorithm>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "rallies/viz/canvas.hpp"

namespace rallies::cli {
namespace {

using viz::Canvas;
using viz::Color;
using viz::PlotFrame;
namespace colors = viz::colors;

Color contactColor(physics::ContactType t) {
  switch (t) {
    case physics::ContactType::Table:
      return colors::kBlack;
    case physics::ContactType::Net:
      return colors::kRed;
    case physics::ContactType::Floor:
      return colors::kBlack;
    case physics::ContactType::Racket:
      return colors::kOrange;
  }
  return colors::kGrey;
}

void marker(Canvas& c, const Vec2& at, physics::ContactType t) {
  const Color col = contactColor(t);
  switch (t) {
    case physics::ContactType::Table:
      // White with a dark rim: no shot's line colour (viz::palette), seen on the table's blue.
      c.circle(at, 5, colors::kWhite, -1);
      c.circle(at, 5, col, 1);
      break;
    case physics::ContactType::Net:
      c.line(at + Vec2(-6, -6), at + Vec2(6, 6), col, 2);
      c.line(at + Vec2(-6, 6), at + Vec2(6, -6), col, 2);
      break;
    case physics::ContactType::Floor:
      c.rect(at + Vec2(-5, -5), at + Vec2(5, 5), col, -1);
      break;
    case physics::ContactType::Racket:
      c.circle(at, 7, col, 2);
      break;
  }
}

/// Index of the shot in flight at time t.
std::size_t shotAt(const sim::Rally& rally, double t) {
  std::size_t k = 0;
  while (k + 1 < rally.shots.size() && rally.shots[k + 1].t_s <= t) ++k;
  return k;
}

/// Draws the trajectory in one view; `proj` maps a ball position to the view's data plane.
template <typename Proj>
void drawTrajectory(Canvas& c, const PlotFrame& f, const sim::Rally& rally, Proj proj) {
  const auto& samples = rally.trajectory.samples();
  const auto& segs = rally.trajectory.segments();
  for (const auto& seg : segs) {
    std::vector<Vec2> pts{f.toPx(proj(seg.start.p_m))};
    for (std::size_t i = 0; i < seg.sample_count; ++i) {
      pts.push_back(f.toPx(proj(samples[seg.first_sample + i].state.p_m)));
    }
    if (seg.t1_s > seg.t0_s) pts.push_back(f.toPx(proj(rally.trajectory.stateAt(seg.t1_s).p_m)));
    // Colour by shot; a segment ending at a contact ends where the next one starts.
    const Color col = viz::palette(shotAt(rally, seg.t0_s));
    if (pts.size() >= 2) c.polyline(pts, col, 2);
  }
  for (const auto& ev : rally.contacts) marker(c, f.toPx(proj(ev.before.p_m)), ev.type);
}

}  // namespace

void plotRally(const sim::Rally& rally, const physics::Environment& env,
               const std::filesystem::path& png) {
  const auto& t = env.table;
  const double hl = t.halfLength(), hw = t.halfWidth();
  const int W = 1400, H = 1080;
  Canvas c(W, H);
  // Data extent: the table plus where the ball went.
  double x_max = hl + 0.5, y_max = hw + 0.4, z_max = 0.8;
  for (const auto& s : rally.trajectory.samples()) {
    x_max = std::max(x_max, std::abs(s.state.p_m.x()) + 0.1);
    y_max = std::max(y_max, std::abs(s.state.p_m.y()) + 0.1);
    z_max = std::max(z_max, s.state.p_m.z() + 0.1);
  }
  x_max = std::min(x_max, 6.0);
  y_max = std::min(y_max, 3.0);
  z_max = std::min(z_max, 3.0);

  // Both views at one scale (pixels per metre), the smallest that fits either, so that their x
  // axes line up and a distance reads the same in both.
  const double z_min = t.floor_z_m - 0.05;
  const int view_w = W - 140, top_h = 470, side_h = 360;
  const double px_per_m =
      std::min({view_w / (2.0 * x_max), top_h / (2.0 * y_max), side_h / (z_max - z_min)});
  const auto atScale = [&](int left, int top_px, int h, double y0, double y1) {
    const double half_x = view_w / px_per_m / 2.0, half_y = h / px_per_m / 2.0;
    const double mid_y = (y0 + y1) / 2.0;
    return PlotFrame(left, top_px, view_w, h, -half_x, half_x, mid_y - half_y, mid_y + half_y);
  };

  // Top view.
  const auto top = atScale(90, 85, top_h, -y_max, y_max);
  c.fillPolygon({top.toPx(-hl, -hw), top.toPx(hl, -hw), top.toPx(hl, hw), top.toPx(-hl, hw)},
                colors::kTableBlue);
  c.polyline({top.toPx(-hl, -hw), top.toPx(hl, -hw), top.toPx(hl, hw), top.toPx(-hl, hw)},
             colors::kWhite, 2, true);
  c.line(top.toPx(-hl, 0), top.toPx(hl, 0), colors::kWhite, 1);  // centre line
  c.line(top.toPx(0, -t.netHalfWidth()), top.toPx(0, t.netHalfWidth()), colors::kGrey, 3);
  top.drawAxes(c, "x (m)", "y (m)", "top view");
  drawTrajectory(c, top, rally, [](const Vec3& p) { return Vec2(p.x(), p.y()); });

  // Side view.
  const auto side = atScale(90, 640, side_h, z_min, z_max);
  c.line(side.toPx(-x_max, t.floor_z_m), side.toPx(x_max, t.floor_z_m), colors::kGrey, 2);
  c.fillPolygon({side.toPx(-hl, t.surface_z_m - 0.03), side.toPx(hl, t.surface_z_m - 0.03),
                 side.toPx(hl, t.surface_z_m), side.toPx(-hl, t.surface_z_m)},
                colors::kTableBlue);
  for (const double x : {-hl + 0.2, hl - 0.2}) {
    c.line(side.toPx(x, t.surface_z_m - 0.03), side.toPx(x, t.floor_z_m), colors::kGrey, 2);
  }
  c.line(side.toPx(0, t.surface_z_m), side.toPx(0, t.surface_z_m + t.net_height_m), colors::kGrey,
         3);
  side.drawAxes(c, "x (m)", "z (m)", "side view");
  drawTrajectory(c, side, rally, [](const Vec3& p) { return Vec2(p.x(), p.z()); });

  // Title and legend.
  c.text({90, 28},
         fmt::format("rally {}: {} shots, {:.2f} s, ends: {}", rally.index, rally.shots.size(),
                     rally.duration_s(), sim::toString(rally.end)),
         colors::kBlack, 0.7, 2);
  double lx = 760;
  for (const auto type : {physics::ContactType::Racket, physics::ContactType::Table,
                          physics::ContactType::Net, physics::ContactType::Floor}) {
    marker(c, {lx, 22}, type);
    c.text({lx + 12, 28}, physics::toString(type), colors::kBlack, 0.5);
    lx += 110;
  }
  // The shots' colours (viz::palette, which repeats after ten).
  c.text({760, 52}, "shots:", colors::kBlack, 0.5);
  lx = 820;
  for (std::size_t k = 0; k < std::min<std::size_t>(rally.shots.size(), 10); ++k) {
    c.line({lx, 47}, {lx + 18, 47}, viz::palette(k), 3);
    c.text({lx + 22, 52}, std::to_string(k + 1), colors::kBlack, 0.5);
    lx += 46;
  }
  if (rally.shots.size() > 10) c.text({lx, 52}, "(colours repeat)", colors::kBlack, 0.45);
  c.savePng(png);
}

}  // namespace rallies::cli
