#include "rallies/eval/crop_figure.hpp"

#include <algorithm>
#include <string>

#include "rallies/viz/canvas.hpp"

namespace rallies::eval {

namespace {

constexpr viz::Color kTileBackground{30, 30, 36};
constexpr viz::Color kActive{235, 235, 235};

void drawTile(viz::Canvas& canvas, const io::EventCrop& crop, int left, int top,
              const CropFigureOptions& o) {
  const int s = o.scale;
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
  // Crop pixel (c, r) covers [c, c + 1) x [r, r + 1) on the tile; its centre is the label's (c, r).
  const auto toTile = [&](const Vec2& p) {
    return Vec2(left + (p.x() + 0.5) * s, top + (p.y() + 0.5) * s);
  };
  canvas.circle(toTile(crop.centre_px), o.disc_radius_px * s, viz::colors::kRed, 2);
  canvas.circle(toTile(crop.centre_px), 2.0, viz::colors::kRed, -1);
  const Vec2 cc = toTile(o.crop_centre_px);
  canvas.line(cc - Vec2(6, 0), cc + Vec2(6, 0), viz::colors::kBlue, 2);
  canvas.line(cc - Vec2(0, 6), cc + Vec2(0, 6), viz::colors::kBlue, 2);
  canvas.text({double(left), double(top + size + 18)}, std::to_string(crop.count()) + " active px",
              viz::colors::kBlack, 0.5);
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

}  // namespace rallies::eval
