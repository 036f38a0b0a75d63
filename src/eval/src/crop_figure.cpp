#include "rallies/eval/crop_figure.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <fmt/format.h>

#include "rallies/core/error.hpp"
#include "rallies/viz/canvas.hpp"

namespace rallies::eval {

namespace {

constexpr viz::Color kTileBackground{30, 30, 36};
constexpr viz::Color kActive{235, 235, 235};

// The crop's active pixels, light on dark, on a tile whose top-left corner is (left, top).
void drawPixels(viz::Canvas& canvas, const io::EventCrop& crop, int left, int top, int s) {
  const int size = io::kCropSizePx * s;
  canvas.rect({double(left), double(top)}, {double(left + size - 1), double(top + size - 1)},
              kTileBackground, -1);
  for (int r = 0; r < io::kCropSizePx; ++r) {
    for (int c = 0; c < io::kCropSizePx; ++c) {
      if (!crop.at(c, r)) continue;
      for (int dy = 0; dy < s; ++dy) {
        for (int dx = 0; dx < s; ++dx)
          canvas.setPixel(left + c * s + dx, top + r * s + dy, kActive);
      }
    }
  }
}

// Crop pixel (c, r) covers [c, c + 1) x [r, r + 1) on the tile; its centre is the label's (c, r).
Vec2 toTile(int left, int top, int s, const Vec2& p) {
  return Vec2(left + (p.x() + 0.5) * s, top + (p.y() + 0.5) * s);
}

void drawTile(viz::Canvas& canvas, const io::EventCrop& crop, int left, int top,
              const CropFigureOptions& o) {
  const int s = o.scale;
  const int size = io::kCropSizePx * s;
  drawPixels(canvas, crop, left, top, s);
  const Vec2 centre = toTile(left, top, s, crop.centre_px);
  canvas.circle(centre, o.disc_radius_px * s, viz::colors::kRed, 2);
  canvas.circle(centre, 2.0, viz::colors::kRed, -1);
  const Vec2 cc = toTile(left, top, s, o.crop_centre_px);
  canvas.line(cc - Vec2(6, 0), cc + Vec2(6, 0), viz::colors::kBlue, 2);
  canvas.line(cc - Vec2(0, 6), cc + Vec2(0, 6), viz::colors::kBlue, 2);
  canvas.text({double(left), double(top + size + 18)}, std::to_string(crop.count()) + " active px",
              viz::colors::kBlack, 0.5);
}

// The answer figure's layout.
constexpr int kMargin = 20, kTitle = 34, kGap = 12, kCaption = 28;

Vec2 tileCorner(std::size_t index, int per_row, int scale) {
  const int size = io::kCropSizePx * scale;
  const int col = int(index % std::size_t(per_row)), row = int(index / std::size_t(per_row));
  return Vec2(kMargin + col * (size + kGap), kMargin + kTitle + row * (size + kCaption));
}

}  // namespace

void writeCropFigure(const std::vector<io::EventCrop>& real, const std::vector<io::EventCrop>& sim,
                     const std::filesystem::path& file, const CropFigureOptions& o) {
  const int size = io::kCropSizePx * o.scale;
  const int gap = 12, margin = 20, title = 34, caption = 28;
  const int cols = int(std::max<std::size_t>({real.size(), sim.size(), 1}));
  const int width = 2 * margin + cols * size + (cols - 1) * gap;
  const int row_h = title + size + caption;
  viz::Canvas canvas(width, margin + 2 * row_h + margin);
  const auto row = [&](const std::vector<io::EventCrop>& crops, int top, const std::string& name) {
    canvas.text({double(margin), double(top + title - 10)}, name, viz::colors::kBlack, 0.7, 2);
    for (std::size_t i = 0; i < crops.size(); ++i) {
      drawTile(canvas, crops[i], margin + int(i) * (size + gap), top + title, o);
    }
  };
  row(real, margin,
      "real (tuebingen-event-crops): events of 1 ms, red: ball disc, blue: crop centre");
  row(sim, margin + row_h, "simulated (same representation)");
  canvas.savePng(file);
}

Vec2 answerFigurePoint(std::size_t index, const Vec2& at_px, int per_row,
                       const CropFigureOptions& o) {
  if (per_row < 1) throw Error("answer figure: per_row must be at least 1");
  const Vec2 corner = tileCorner(index, per_row, o.scale);
  return toTile(int(corner.x()), int(corner.y()), o.scale, at_px);
}

viz::Canvas answerFigure(const std::vector<io::EventCrop>& crops,
                         const std::vector<CropMark>& answers,
                         const std::vector<std::string>& captions, const std::string& title,
                         int per_row, const CropFigureOptions& o) {
  if (per_row < 1) throw Error("answer figure: per_row must be at least 1");
  if (answers.size() != crops.size() || captions.size() != crops.size())
    throw Error("answer figure: need one answer and one caption per crop");
  const int size = io::kCropSizePx * o.scale;
  const int cols = std::max(1, std::min(per_row, int(crops.size())));
  const int rows =
      std::max(1, int((crops.size() + std::size_t(per_row) - 1) / std::size_t(per_row)));
  viz::Canvas canvas(2 * kMargin + cols * size + (cols - 1) * kGap,
                     kMargin + kTitle + rows * (size + kCaption) + kMargin);
  canvas.text({double(kMargin), double(kMargin + kTitle - 10)}, title, viz::colors::kBlack, 0.6, 1);
  for (std::size_t i = 0; i < crops.size(); ++i) {
    const Vec2 corner = tileCorner(i, per_row, o.scale);
    const int left = int(corner.x()), top = int(corner.y());
    drawPixels(canvas, crops[i], left, top, o.scale);
    const Vec2 label = toTile(left, top, o.scale, crops[i].centre_px);
    canvas.circle(label, o.disc_radius_px * o.scale, viz::colors::kRed, 2);
    canvas.circle(label, 2.5, viz::colors::kRed, -1);
    if (answers[i].present) {
      const Vec2 at = toTile(left, top, o.scale, answers[i].centre_px);
      canvas.circle(at, answers[i].radius_px * o.scale, viz::colors::kGreen, 2);
      canvas.circle(at, 2.5, viz::colors::kGreen, -1);
    }
    canvas.text({double(left), double(top + size + 18)}, captions[i], viz::colors::kBlack, 0.45);
  }
  return canvas;
}

void writeAlignedFigure(const AlignedMean& real, const AlignedMean& sim,
                        const std::filesystem::path& file, const CropFigureOptions& o) {
  if (real.half_px != sim.half_px || real.share.size() != sim.share.size() || real.half_px < 1) {
    throw Error("aligned figure: the two means must have the same size");
  }
  const int h = real.half_px, side = 2 * h + 1;
  const int s = std::max(2, 2 * o.scale);
  const int size = side * s;
  const int margin = 20, title = 34, gap = 24, plot_h = 220;
  viz::Canvas canvas(2 * margin + 2 * size + gap, margin + title + size + gap + plot_h + 56);
  const auto heat = [&](const AlignedMean& m, int left, const std::string& name) {
    const int top = margin + title;
    canvas.text({double(left), double(top - 10)}, name, viz::colors::kBlack, 0.55, 1);
    for (int i = 0; i < side; ++i) {
      for (int j = 0; j < side; ++j) {
        const double v = std::clamp(m.share[std::size_t(i * side + j)], 0.0, 1.0);
        const auto g = static_cast<unsigned char>(std::lround(30 + 225 * v));
        const viz::Color c{g, g, g};
        for (int dy = 0; dy < s; ++dy) {
          for (int dx = 0; dx < s; ++dx) canvas.setPixel(left + j * s + dx, top + i * s + dy, c);
        }
      }
    }
    const Vec2 centre(left + (h + 0.5) * s, top + (h + 0.5) * s);
    canvas.circle(centre, o.disc_radius_px * s, viz::colors::kRed, 1);
    canvas.line(centre, centre + Vec2(4.0 * s, 0.0), viz::colors::kBlue, 2);
  };
  heat(real, margin, "real: mean of " + std::to_string(real.crops) + " crops, motion ->");
  heat(sim, margin + size + gap, "simulated: mean of " + std::to_string(sim.crops) + " crops");

  // Profiles along the motion line (rows |across| <= 1).
  const int top = margin + title + size + gap, left = margin, width = 2 * size + gap;
  canvas.rect({double(left), double(top)}, {double(left + width), double(top + plot_h)},
              viz::colors::kGrey, 1);
  double peak = 1e-9;
  const auto profile = [&](const AlignedMean& m) {
    std::vector<double> p(std::size_t(side), 0.0);
    for (int j = -h; j <= h; ++j) {
      for (int i = -1; i <= 1; ++i) p[std::size_t(j + h)] += m.at(j, i) / 3.0;
      peak = std::max(peak, p[std::size_t(j + h)]);
    }
    return p;
  };
  const auto pr = profile(real), ps = profile(sim);
  const auto toPlot = [&](int j, double v) {
    return Vec2(left + double(j + h) / double(side - 1) * width, top + plot_h * (1.0 - v / peak));
  };
  for (const double edge : {-o.disc_radius_px, 0.0, o.disc_radius_px}) {
    const double x = left + (edge + h) / double(side - 1) * width;
    canvas.line({x, double(top)}, {x, double(top + plot_h)}, viz::colors::kLightGrey, 1);
  }
  const auto curve = [&](const std::vector<double>& p, viz::Color c) {
    std::vector<Vec2> pts;
    for (int j = -h; j <= h; ++j) pts.push_back(toPlot(j, p[std::size_t(j + h)]));
    canvas.polyline(pts, c, 2);
  };
  curve(pr, viz::colors::kBlack);
  curve(ps, viz::colors::kRed);
  // The share's scale: the plot's top is the higher curve's peak, its bottom 0.
  canvas.text({double(left + 4), double(top + 16)}, fmt::format("{:.2f}", peak),
              viz::colors::kBlack, 0.45, 1);
  canvas.text({double(left + 4), double(top + plot_h - 6)}, "0", viz::colors::kBlack, 0.45, 1);
  canvas.text({double(left), double(top + plot_h + 22)},
              "share active along the motion line, px from the ball centre (-" + std::to_string(h) +
                  " .. +" + std::to_string(h) + ")",
              viz::colors::kBlack, 0.45, 1);
  canvas.text({double(left), double(top + plot_h + 40)},
              "black: real, red: simulated; grey: the disc's edges and centre", viz::colors::kBlack,
              0.45, 1);
  canvas.savePng(file);
}

}  // namespace rallies::eval
