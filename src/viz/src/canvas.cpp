#include "rallies/viz/canvas.hpp"

#include <cctype>
#include <cmath>
#include <cstdio>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "rallies/core/error.hpp"

namespace rallies::viz {

Color palette(std::size_t i) {
  static constexpr Color kColors[] = {
      {31, 119, 180}, {255, 127, 14},  {44, 160, 44},   {214, 39, 40},  {148, 103, 189},
      {140, 86, 75},  {227, 119, 194}, {127, 127, 127}, {188, 189, 34}, {23, 190, 207}};
  return kColors[i % (sizeof(kColors) / sizeof(kColors[0]))];
}

Color blend(Color a, Color b, double s) {
  s = std::clamp(s, 0.0, 1.0);
  const auto mix = [s](std::uint8_t x, std::uint8_t y) {
    return static_cast<std::uint8_t>(std::lround(x + s * (double(y) - double(x))));
  };
  return {mix(a.r, b.r), mix(a.g, b.g), mix(a.b, b.b)};
}

struct Canvas::Impl {
  cv::Mat img;  // BGR
};

namespace {
cv::Scalar bgr(Color c) {
  return cv::Scalar(c.b, c.g, c.r);
}
cv::Point px(const Vec2& p) {
  return cv::Point(static_cast<int>(std::lround(p.x() * 16.0)),
                   static_cast<int>(std::lround(p.y() * 16.0)));
}
constexpr int kShift = 4;  // sub-pixel precision of OpenCV drawing (1/16 px)
}  // namespace

Canvas::Canvas(int width_px, int height_px, Color background) : impl_(std::make_unique<Impl>()) {
  if (width_px <= 0 || height_px <= 0 || width_px > 20000 || height_px > 20000) {
    throw Error("canvas size out of range");
  }
  impl_->img = cv::Mat(height_px, width_px, CV_8UC3, bgr(background));
}
Canvas::~Canvas() = default;
Canvas::Canvas(Canvas&&) noexcept = default;
Canvas& Canvas::operator=(Canvas&&) noexcept = default;

int Canvas::width() const {
  return impl_->img.cols;
}
int Canvas::height() const {
  return impl_->img.rows;
}

void Canvas::line(const Vec2& a, const Vec2& b, Color c, int thickness) {
  if (!a.allFinite() || !b.allFinite()) return;
  cv::line(impl_->img, px(a), px(b), bgr(c), thickness, cv::LINE_AA, kShift);
}

void Canvas::polyline(const std::vector<Vec2>& pts, Color c, int thickness, bool closed) {
  if (pts.size() < 2) return;
  std::vector<cv::Point> p;
  p.reserve(pts.size());
  for (const auto& q : pts) {
    if (q.allFinite()) p.push_back(px(q));
  }
  cv::polylines(impl_->img, std::vector<std::vector<cv::Point>>{p}, closed, bgr(c), thickness,
                cv::LINE_AA, kShift);
}

void Canvas::fillPolygon(const std::vector<Vec2>& pts, Color c) {
  if (pts.size() < 3) return;
  std::vector<cv::Point> p;
  for (const auto& q : pts) p.push_back(px(q));
  cv::fillPoly(impl_->img, std::vector<std::vector<cv::Point>>{p}, bgr(c), cv::LINE_AA, kShift);
}

void Canvas::circle(const Vec2& centre, double radius, Color c, int thickness) {
  if (!centre.allFinite() || !(radius >= 0)) return;
  cv::circle(impl_->img, px(centre), static_cast<int>(std::lround(radius * 16.0)), bgr(c),
             thickness < 0 ? cv::FILLED : thickness, cv::LINE_AA, kShift);
}

void Canvas::rect(const Vec2& a, const Vec2& b, Color c, int thickness) {
  cv::rectangle(impl_->img, px(a), px(b), bgr(c), thickness < 0 ? cv::FILLED : thickness,
                cv::LINE_AA, kShift);
}

void Canvas::text(const Vec2& at, const std::string& s, Color c, double scale, int thickness) {
  cv::putText(impl_->img, s, cv::Point(int(std::lround(at.x())), int(std::lround(at.y()))),
              cv::FONT_HERSHEY_SIMPLEX, scale, bgr(c), thickness, cv::LINE_AA);
}

void Canvas::setPixel(int x, int y, Color c) {
  if (x < 0 || y < 0 || x >= width() || y >= height()) return;
  impl_->img.at<cv::Vec3b>(y, x) = cv::Vec3b(c.b, c.g, c.r);
}

Color Canvas::pixel(int x, int y) const {
  if (x < 0 || y < 0 || x >= width() || y >= height()) throw Error("pixel outside the canvas");
  const auto v = impl_->img.at<cv::Vec3b>(y, x);
  return {v[2], v[1], v[0]};
}

void Canvas::paste(const Canvas& other, int x, int y) {
  const cv::Rect dst(x, y, other.width(), other.height());
  const cv::Rect inside = dst & cv::Rect(0, 0, width(), height());
  if (inside.empty()) return;
  const cv::Rect src(inside.x - x, inside.y - y, inside.width, inside.height);
  other.impl_->img(src).copyTo(impl_->img(inside));
}

Canvas Canvas::magnified(int x0, int y0, int width, int height, int zoom, Color outside) const {
  if (width <= 0 || height <= 0 || zoom < 1)
    throw Error("magnified: the region and the zoom must be positive");
  Canvas region(width, height, outside);
  region.paste(*this, -x0, -y0);  // clipped to the region
  Canvas out(width * zoom, height * zoom, outside);
  cv::resize(region.impl_->img, out.impl_->img, out.impl_->img.size(), 0, 0, cv::INTER_NEAREST);
  return out;
}

void Canvas::savePng(const std::filesystem::path& file) const {
  std::string ext = file.extension().string();
  for (char& ch : ext) ch = char(std::tolower(static_cast<unsigned char>(ch)));
  if (ext != ".png")
    throw Error("cannot write PNG '" + file.string() + "': the name must end in .png");
  if (file.has_parent_path()) {
    std::error_code ec;
    std::filesystem::create_directories(file.parent_path(), ec);
  }
  bool ok = false;
  try {
    ok = cv::imwrite(file.string(), impl_->img);
  } catch (const cv::Exception& e) {
    throw Error("cannot write PNG '" + file.string() + "': " + e.what());
  }
  if (!ok) throw Error("cannot write PNG '" + file.string() + "'");
}

PlotFrame::PlotFrame(int left, int top, int width, int height, double x0, double x1, double y0,
                     double y1)
    : l_(left), t_(top), w_(width), h_(height), x0_(x0), x1_(x1), y0_(y0), y1_(y1) {
  if (!(x1 > x0) || !(y1 > y0)) throw Error("plot ranges must be non-empty");
}

PlotFrame PlotFrame::equalAspect(int left, int top, int width, int height, double x0, double x1,
                                 double y0, double y1) {
  const double sx = width / (x1 - x0);
  const double sy = height / (y1 - y0);
  if (sx > sy) {
    const double extra = (width / sy - (x1 - x0)) / 2.0;
    x0 -= extra;
    x1 += extra;
  } else {
    const double extra = (height / sx - (y1 - y0)) / 2.0;
    y0 -= extra;
    y1 += extra;
  }
  return PlotFrame(left, top, width, height, x0, x1, y0, y1);
}

Vec2 PlotFrame::toPx(const Vec2& d) const {
  return {l_ + (d.x() - x0_) / (x1_ - x0_) * w_, t_ + h_ - (d.y() - y0_) / (y1_ - y0_) * h_};
}

double niceStep(double span, int target) {
  const double raw = span / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * mag >= raw) return m * mag;
  }
  return 10.0 * mag;
}

namespace {
std::string tickLabel(double v, double step) {
  char buf[32];
  const int decimals = step >= 1 ? 0 : static_cast<int>(std::ceil(-std::log10(step)));
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, std::abs(v) < 1e-12 ? 0.0 : v);
  return buf;
}
}  // namespace

void PlotFrame::drawAxes(Canvas& c, const std::string& x_label, const std::string& y_label,
                         const std::string& title) const {
  using namespace colors;
  const double sx = niceStep(x1_ - x0_);
  const double sy = niceStep(y1_ - y0_);
  for (double x = std::ceil(x0_ / sx) * sx; x <= x1_ + 1e-9; x += sx) {
    c.line(toPx(x, y0_), toPx(x, y1_), kLightGrey);
    c.text(toPx(x, y0_) + Vec2(-10, 16), tickLabel(x, sx), kBlack, 0.4);
  }
  for (double y = std::ceil(y0_ / sy) * sy; y <= y1_ + 1e-9; y += sy) {
    c.line(toPx(x0_, y), toPx(x1_, y), kLightGrey);
    c.text(toPx(x0_, y) + Vec2(-42, 4), tickLabel(y, sy), kBlack, 0.4);
  }
  c.rect(Vec2(l_, t_), Vec2(l_ + w_, t_ + h_), kBlack);
  c.text(Vec2(l_ + w_ / 2 - 4.0 * double(x_label.size()), t_ + h_ + 36), x_label, kBlack, 0.5);
  c.text(Vec2(l_ - 45, t_ - 8), y_label, kBlack, 0.5);
  if (!title.empty()) c.text(Vec2(l_, t_ - 26), title, kBlack, 0.6, 1);
}

}  // namespace rallies::viz
