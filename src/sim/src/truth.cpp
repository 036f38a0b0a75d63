#include "rallies/sim/truth.hpp"

#include <algorithm>
#include <cmath>

#include "rallies/core/error.hpp"

namespace rallies::sim {
namespace fs = std::filesystem;

TruthBall::TruthBall(io::Table ball)
    : t_(std::move(ball)),
      ct_(t_.column("t_us")),
      cx_(t_.column("x_m")),
      cv_(t_.column("vx_mps")),
      cw_(t_.column("wx_radps")) {
  if (t_.rows() < 2) throw Error("truth ball table: needs at least two rows");
}

TruthBall TruthBall::read(const fs::path& recording) {
  const fs::path file = recording / "truth.h5";
  if (!fs::exists(file))
    throw Error("'" + recording.string() + "' has no truth.h5 (not a simulated recording)");
  try {
    return TruthBall(io::readTable(file, "ball"));
  } catch (const Error& e) {
    throw Error(file.string() + ": " + e.what());
  }
}

bool TruthBall::covers(TimeUs t) const {
  return double(t) >= t_.at(0, ct_) && double(t) <= t_.at(t_.rows() - 1, ct_);
}

TimeUs TruthBall::time(std::size_t row) const {
  return TimeUs(std::llround(t_.at(row, ct_)));
}

physics::BallState TruthBall::at(TimeUs t) const {
  std::size_t lo = 0, hi = t_.rows() - 1;
  while (hi - lo > 1) {
    const std::size_t mid = (lo + hi) / 2;
    (t_.at(mid, ct_) <= double(t) ? lo : hi) = mid;
  }
  const double t0 = t_.at(lo, ct_), t1 = t_.at(hi, ct_);
  const double w = t1 > t0 ? std::clamp((double(t) - t0) / (t1 - t0), 0.0, 1.0) : 0.0;
  const auto lerp = [&](std::size_t c) {
    Vec3 v;
    for (std::size_t a = 0; a < 3; ++a)
      v(Eigen::Index(a)) = (1 - w) * t_.at(lo, c + a) + w * t_.at(hi, c + a);
    return v;
  };
  return {lerp(cx_), lerp(cv_), lerp(cw_)};
}

std::vector<TruthContact> readTruthContacts(const fs::path& recording) {
  const fs::path file = recording / "truth.h5";
  if (!fs::exists(file))
    throw Error("'" + recording.string() + "' has no truth.h5 (not a simulated recording)");
  const io::Table t = io::readTable(file, "contacts");
  const auto ct = t.column("t_us"), cty = t.column("type"), cx = t.column("x_m"),
             cvi = t.column("vx_in_mps"), cvo = t.column("vx_out_mps");
  std::vector<TruthContact> out;
  for (std::size_t r = 0; r < t.rows(); ++r) {
    const double type = t.at(r, cty);
    if (!(type >= 0 && type <= double(int(physics::ContactType::Racket))) ||
        type != std::floor(type))
      throw Error(file.string() + ": contacts row " + std::to_string(r) +
                  ": unknown contact type " + std::to_string(type));
    TruthContact c;
    c.t_us = TimeUs(std::llround(t.at(r, ct)));
    c.type = physics::ContactType(int(type));
    for (std::size_t a = 0; a < 3; ++a) {
      c.p_m(Eigen::Index(a)) = t.at(r, cx + a);
      c.v_in_mps(Eigen::Index(a)) = t.at(r, cvi + a);
      c.v_out_mps(Eigen::Index(a)) = t.at(r, cvo + a);
    }
    out.push_back(c);
  }
  std::sort(out.begin(), out.end(),
            [](const TruthContact& a, const TruthContact& b) { return a.t_us < b.t_us; });
  return out;
}

}  // namespace rallies::sim
