#pragma once
// Pictures without OpenCV in the header: a raster canvas with drawing primitives and PNG output,
// and a plot frame that maps data coordinates to pixels and draws axes.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "rallies/core/types.hpp"

namespace rallies::viz {

struct Color {
  std::uint8_t r = 0, g = 0, b = 0;
};
namespace colors {
inline constexpr Color kWhite{255, 255, 255};
inline constexpr Color kBlack{0, 0, 0};
inline constexpr Color kGrey{150, 150, 150};
inline constexpr Color kLightGrey{225, 225, 225};
inline constexpr Color kRed{215, 48, 39};
inline constexpr Color kBlue{49, 104, 180};
inline constexpr Color kGreen{40, 160, 70};
inline constexpr Color kPink{230, 80, 170};
inline constexpr Color kOrange{245, 130, 30};
inline constexpr Color kTableBlue{30, 70, 130};
}  // namespace colors
/// A colour from a palette of distinguishable colours, cycling.
Color palette(std::size_t i);
/// Linear blend from a to b, s in [0, 1].
Color blend(Color a, Color b, double s);

class Canvas {
 public:
  Canvas(int width_px, int height_px, Color background = colors::kWhite);
  ~Canvas();
  Canvas(Canvas&&) noexcept;
  Canvas& operator=(Canvas&&) noexcept;

  [[nodiscard]] int width() const;
  [[nodiscard]] int height() const;

  void line(const Vec2& a, const Vec2& b, Color c, int thickness = 1);
  void polyline(const std::vector<Vec2>& pts, Color c, int thickness = 1, bool closed = false);
  void fillPolygon(const std::vector<Vec2>& pts, Color c);
  /// thickness < 0 fills.
  void circle(const Vec2& centre, double radius, Color c, int thickness = 1);
  void rect(const Vec2& a, const Vec2& b, Color c, int thickness = 1);
  void text(const Vec2& at, const std::string& s, Color c, double scale = 0.45, int thickness = 1);
  void setPixel(int x, int y, Color c);
  [[nodiscard]] Color pixel(int x, int y) const;
  /// Pastes another canvas with its top-left corner at (x, y).
  void paste(const Canvas& other, int x, int y);
  /// The region of `width` x `height` pixels from (x0, y0), each pixel a `zoom` x `zoom` block;
  /// what lies off this canvas is `outside`. Throws Error for an empty region or a zoom below 1.
  [[nodiscard]] Canvas magnified(int x0, int y0, int width, int height, int zoom,
                                 Color outside) const;

  /// Writes a PNG; throws Error if the file cannot be written.
  void savePng(const std::filesystem::path& file) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// A rectangular plot area on a canvas with data ranges; y grows upwards.
class PlotFrame {
 public:
  /// Area in canvas pixels (left, top, width, height), data ranges [x0, x1] x [y0, y1].
  PlotFrame(int left, int top, int width, int height, double x0, double x1, double y0, double y1);
  /// Same, but enlarges one range so that one data unit has the same length on both axes.
  static PlotFrame equalAspect(int left, int top, int width, int height, double x0, double x1,
                               double y0, double y1);

  [[nodiscard]] Vec2 toPx(const Vec2& data) const;
  [[nodiscard]] Vec2 toPx(double x, double y) const { return toPx(Vec2{x, y}); }
  [[nodiscard]] double scaleX() const { return w_ / (x1_ - x0_); }

  /// Frame, ticks with labels and axis titles.
  void drawAxes(Canvas& c, const std::string& x_label, const std::string& y_label,
                const std::string& title = "") const;

 private:
  double l_, t_, w_, h_, x0_, x1_, y0_, y1_;
};

/// A "nice" tick step (1, 2 or 5 times a power of ten) for about `target` ticks over span.
double niceStep(double span, int target = 6);

}  // namespace rallies::viz
