#include "rallies/viz/rig_view.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <string>
#include <utility>

#include "rallies/core/error.hpp"
#include "rallies/core/table.hpp"

namespace rallies::viz {

std::vector<Vec2> footprintOnTable(const CameraModel& cam, double max_distance_m,
                                   int samples_per_edge) {
  if (!(max_distance_m > 0)) throw Error("footprint distance must be positive");
  samples_per_edge = std::max(1, samples_per_edge);
  const double w = cam.width_px;
  const double h = cam.height_px;
  const Vec2 corners[5] = {{0, 0}, {w, 0}, {w, h}, {0, h}, {0, 0}};
  std::vector<Vec2> out;
  out.reserve(static_cast<std::size_t>(4 * samples_per_edge));
  for (int e = 0; e < 4; ++e) {
    for (int s = 0; s < samples_per_edge; ++s) {
      const double a = double(s) / double(samples_per_edge);
      const Ray ray = unproject(cam, (1.0 - a) * corners[e] + a * corners[e + 1]);
      const Vec2 o = ray.origin_m.head<2>();
      const Vec2 dxy = ray.direction.head<2>();
      if (std::abs(ray.direction.z()) > 1e-12) {
        const double t = -ray.origin_m.z() / ray.direction.z();
        if (t > 0) {
          const Vec2 hit = (ray.origin_m + t * ray.direction).head<2>();
          if ((hit - o).norm() <= max_distance_m) {
            out.push_back(hit);
            continue;
          }
        }
      }
      if (dxy.norm() < 1e-9) continue;  // straight up or down without a usable hit
      out.push_back(o + dxy.normalized() * max_distance_m);
    }
  }
  return out;
}

namespace {

constexpr int kPlotLeft = 70;
constexpr int kPlotTop = 50;
constexpr int kLegendWidth = 250;
constexpr int kPlotBottom = 70;

struct Box2 {
  Vec2 lo{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  Vec2 hi = -lo;
  void add(const Vec2& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
};

/// A camera's viewing direction: neither the net's black nor the play volume's grey.
constexpr Color kViewLine{110, 60, 170};

/// Colour of a cell seen by `n` frame cameras at worst.
Color coverageColor(int n) {
  static constexpr Color kScale[] = {{215, 48, 39},   {245, 150, 60},  {250, 215, 90},
                                     {190, 225, 150}, {120, 195, 120}, {50, 150, 80}};
  return kScale[std::clamp(n, 0, 5)];
}

std::string fmtMetres(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.2f", v);
  return buf;
}

/// The plot area's size and the data ranges it must show.
struct ViewBox {
  int width_px = 0;
  int height_px = 0;
  Vec2 lo;
  Vec2 hi;
};

ViewBox viewBox(const Rig& rig, const RigViewOptions& options) {
  if (options.width_px < kLegendWidth + 300 || options.height_px < 300) {
    throw Error("rig view canvas is too small");
  }
  Box2 box;
  box.add(rig.volume.min_m.head<2>());
  box.add(rig.volume.max_m.head<2>());
  for (const auto& c : rig.cameras) box.add(c.world_from_camera.t.head<2>());
  const TableGeometry table;
  box.add(Vec2(-table.halfLength(), -table.netHalfWidth()));
  box.add(Vec2(table.halfLength(), table.netHalfWidth()));
  const Vec2 pad(0.5, 0.5);
  return ViewBox{options.width_px - kPlotLeft - kLegendWidth,
                 options.height_px - kPlotTop - kPlotBottom, box.lo - pad, box.hi + pad};
}

PlotFrame frameAt(const ViewBox& v, int left, int top) {
  return PlotFrame::equalAspect(left, top, v.width_px, v.height_px, v.lo.x(), v.hi.x(), v.lo.y(),
                                v.hi.y());
}

}  // namespace

PlotFrame rigTopViewFrame(const Rig& rig, const RigViewOptions& options) {
  return frameAt(viewBox(rig, options), kPlotLeft, kPlotTop);
}

Canvas drawRigTopView(const Rig& rig, const Coverage& coverage, const RigViewOptions& options) {
  using namespace colors;
  const PlotFrame frame = rigTopViewFrame(rig, options);
  Canvas c(options.width_px, options.height_px);
  frame.drawAxes(c, "x (m)", "y (m)", "Rig '" + rig.name + "' seen from above");

  // The plot area is drawn on its own canvas, which clips footprints and labels to it; its frame
  // has the same data ranges as `frame`, only the offset differs.
  const ViewBox box = viewBox(rig, options);
  const PlotFrame inner = frameAt(box, 0, 0);
  Canvas area(box.width_px, box.height_px);
  inner.drawAxes(area, "", "");  // the grid lines; the labels fall outside and are clipped
  const auto toPx = [&](double x, double y) { return inner.toPx(x, y); };
  const auto toPxV = [&](const Vec2& q) { return inner.toPx(q); };

  const TableGeometry table;
  const double hl = table.halfLength();
  const double hw = table.halfWidth();
  const auto rectangle = [&](double x0, double y0, double x1, double y1) {
    return std::vector<Vec2>{toPx(x0, y0), toPx(x1, y0), toPx(x1, y1), toPx(x0, y1)};
  };
  area.fillPolygon(rectangle(-hl, -hw, hl, hw), kTableBlue);

  // Coverage: the worst (minimum over z) frame-camera count of each (x, y) grid column.
  const Vec3& sp = coverage.spacing_m;
  if (sp.x() > 0 && sp.y() > 0 && !coverage.points.empty()) {
    std::map<std::pair<long, long>, std::pair<Vec2, int>> columns;
    for (const auto& p : coverage.points) {
      const Vec3 rel = p.p_m - rig.volume.min_m;
      const std::pair<long, long> key{std::lround(rel.x() / sp.x()), std::lround(rel.y() / sp.y())};
      auto [it, inserted] = columns.try_emplace(key, p.p_m.head<2>(), p.frame_cameras);
      if (!inserted) it->second.second = std::min(it->second.second, p.frame_cameras);
    }
    const double hx = 0.36 * sp.x();
    const double hy = 0.36 * sp.y();
    for (const auto& [key, cell] : columns) {
      const Vec2& q = cell.first;
      area.fillPolygon(rectangle(q.x() - hx, q.y() - hy, q.x() + hx, q.y() + hy),
                       coverageColor(cell.second));
    }
  }

  // Table lines: white edges and the centre line, then the net.
  area.polyline(rectangle(-hl, -hw, hl, hw), kWhite, 2, true);
  area.line(toPx(-hl, 0.0), toPx(hl, 0.0), kWhite, 1);
  area.line(toPx(0.0, -table.netHalfWidth()), toPx(0.0, table.netHalfWidth()), kBlack, 3);

  // Play volume outline.
  area.polyline(rectangle(rig.volume.min_m.x(), rig.volume.min_m.y(), rig.volume.max_m.x(),
                          rig.volume.max_m.y()),
                kGrey, 2, true);

  // Footprints of the image borders on z = 0.
  for (const auto& cam : rig.cameras) {
    const Color col = cam.kind == CameraKind::Event ? kGreen : kPink;
    std::vector<Vec2> px;
    for (const Vec2& q : footprintOnTable(cam, options.max_footprint_m)) px.push_back(toPxV(q));
    area.polyline(px, blend(col, kWhite, 0.35), 1, true);
  }

  // Cameras: a dot, a tick along the horizontal part of the viewing direction, and the name.
  // Frame cameras first and larger, so that an event camera on the same mount stays visible.
  std::vector<const CameraModel*> order;
  for (const auto& cam : rig.cameras) order.push_back(&cam);
  std::stable_partition(order.begin(), order.end(),
                        [](const CameraModel* cam) { return cam->kind == CameraKind::Frame; });
  std::map<std::pair<long, long>, int> labels_at;
  const Vec2 centre = toPx(0.0, 0.0);
  for (const CameraModel* cam : order) {
    const bool event = cam->kind == CameraKind::Event;
    const Vec2 at = toPxV(cam->world_from_camera.t.head<2>());
    const Vec3 dir = cam->world_from_camera.R.col(2);
    const Vec2 tip = toPxV(cam->world_from_camera.t.head<2>() + 0.6 * dir.head<2>());
    area.line(at, tip, kViewLine, 2);
    const double radius = event ? 5.0 : 7.0;
    area.circle(at, radius, event ? kGreen : kPink, -1);
    area.circle(at, radius, kBlack, 1);
    const std::pair<long, long> key{std::lround(at.x() / 8.0), std::lround(at.y() / 8.0)};
    const int stacked = labels_at[key]++;
    const bool below = at.y() >= centre.y();
    const double dx = at.x() >= centre.x() ? 10.0 : -10.0 - 7.0 * double(cam->name.size());
    const double dy = (below ? 18.0 : -10.0) + (below ? 14.0 : -14.0) * double(stacked);
    area.text(at + Vec2(dx, dy), cam->name, kBlack, 0.4);
  }
  c.paste(area, kPlotLeft, kPlotTop);
  c.rect(Vec2(kPlotLeft, kPlotTop), Vec2(kPlotLeft + box.width_px, kPlotTop + box.height_px),
         kBlack);

  // Legend.
  const double lx = options.width_px - kLegendWidth + 20.0;
  double ly = kPlotTop + 10.0;
  c.circle(Vec2(lx + 8, ly - 4), 6.0, kGreen, -1);
  c.circle(Vec2(lx + 8, ly - 4), 6.0, kBlack, 1);
  c.text(Vec2(lx + 24, ly), "event camera", kBlack, 0.45);
  ly += 24;
  c.circle(Vec2(lx + 8, ly - 4), 6.0, kPink, -1);
  c.circle(Vec2(lx + 8, ly - 4), 6.0, kBlack, 1);
  c.text(Vec2(lx + 24, ly), "frame camera", kBlack, 0.45);
  ly += 24;
  c.line(Vec2(lx, ly - 4), Vec2(lx + 16, ly - 4), blend(kGreen, kWhite, 0.35), 1);
  c.line(Vec2(lx, ly), Vec2(lx + 16, ly), blend(kPink, kWhite, 0.35), 1);
  c.text(Vec2(lx + 24, ly), "image border on z = 0", kBlack, 0.45);
  ly += 24;
  c.line(Vec2(lx, ly - 4), Vec2(lx + 16, ly - 4), kGrey, 2);
  c.text(Vec2(lx + 24, ly), "play volume", kBlack, 0.45);
  ly += 24;
  c.line(Vec2(lx, ly - 4), Vec2(lx + 16, ly - 4), kViewLine, 2);
  c.text(Vec2(lx + 24, ly), "viewing direction (0.6 m)", kBlack, 0.45);
  ly += 24;
  c.rect(Vec2(lx, ly - 10), Vec2(lx + 16, ly + 2), kTableBlue, -1);
  c.text(Vec2(lx + 24, ly), "table", kBlack, 0.45);
  ly += 24;
  c.line(Vec2(lx, ly - 4), Vec2(lx + 16, ly - 4), kBlack, 3);
  c.text(Vec2(lx + 24, ly), "net", kBlack, 0.45);
  ly += 40;
  c.text(Vec2(lx, ly), "frame cameras seeing", kBlack, 0.45);
  ly += 18;
  c.text(Vec2(lx, ly), "every point above (x, y):", kBlack, 0.45);
  ly += 10;
  for (int n = 0; n <= 5; ++n) {
    c.rect(Vec2(lx, ly), Vec2(lx + 22, ly + 16), coverageColor(n), -1);
    c.rect(Vec2(lx, ly), Vec2(lx + 22, ly + 16), kGrey, 1);
    c.text(Vec2(lx + 30, ly + 13), n == 5 ? "5 or more" : std::to_string(n), kBlack, 0.45);
    ly += 22;
  }
  ly += 20;
  if (coverage.step_m > 0) {
    c.text(Vec2(lx, ly), "grid step <= " + fmtMetres(coverage.step_m) + " m", kBlack, 0.45);
    ly += 20;
  }
  c.text(
      Vec2(lx, ly),
      "z in [" + fmtMetres(rig.volume.min_m.z()) + ", " + fmtMetres(rig.volume.max_m.z()) + "] m",
      kBlack, 0.45);
  return c;
}

}  // namespace rallies::viz
