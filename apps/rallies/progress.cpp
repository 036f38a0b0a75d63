#include "progress.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>

namespace rallies::cli {

Progress::Progress(std::string label, double total, bool enabled)
    : label_(std::move(label)),
      total_(std::max(total, 1e-12)),
      enabled_(enabled),
      tty_(isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()) {}

void Progress::update(double done, const std::string& note) {
  note_ = note;
  update(done);
}

void Progress::update(double done) {
  if (!enabled_) return;
  const double f = std::clamp(done / total_, 0.0, 1.0);
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  // No estimate before a second of work or any progress: it would read 0 s.
  const bool estimated = f > 1e-6 && (elapsed >= 1.0 || f >= 1.0);
  char eta[32] = "       -";
  if (estimated) std::snprintf(eta, sizeof eta, "%6.1f s", elapsed * (1.0 - f) / f);
  if (tty_) {
    const int width = 30;
    const int filled = int(f * width);
    std::fprintf(stderr, "\r%s [%s%s] %5.1f%%  %6.1f s elapsed, ETA %s %s", label_.c_str(),
                 std::string(std::size_t(filled), '#').c_str(),
                 std::string(std::size_t(width - filled), '.').c_str(), 100.0 * f, elapsed, eta,
                 note_.c_str());
    std::fflush(stderr);
  } else {
    const int decile = int(f * 10.0);
    if (decile != last_decile_) {
      last_decile_ = decile;
      std::fprintf(stderr, "%s: %3d%%  %.1f s elapsed, ETA %s %s\n", label_.c_str(), decile * 10,
                   elapsed, estimated ? eta + std::strspn(eta, " ") : "-", note_.c_str());
    }
  }
}

void Progress::finish() {
  if (!enabled_) return;
  update(total_);
  if (tty_) std::fprintf(stderr, "\n");
}

void Progress::stop() {
  if (enabled_ && tty_) std::fprintf(stderr, "\n");
}

}  // namespace rallies::cli
