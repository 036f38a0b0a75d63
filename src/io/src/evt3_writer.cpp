// EVT 3.0 writer: state words only when the state changes, vectors for dense runs on a row.
#include <algorithm>
#include <bit>
#include <limits>

#include <fmt/format.h>

#include "rallies/core/error.hpp"
#include "rallies/io/evt3.hpp"

namespace rallies::io {

static_assert(std::endian::native == std::endian::little, "rallies writes little-endian files");

namespace {
// Consecutive TIME_HIGH words must differ by less than half the 12-bit range for a reader to
// tell a wrap from a step back; longer gaps get intermediate TIME_HIGH words.
constexpr std::int64_t kMaxTimeHighStep = 2047;
}  // namespace

Evt3Writer::Evt3Writer(const std::filesystem::path& file, SensorGeometry geometry,
                       const Metadata& metadata, Evt3WriterOptions options)
    : core_(file, geometry, 2048, "EVT 3.0"), metadata_(metadata), options_(options) {
  buf_.reserve(kBufferWords);
}

Evt3Writer::~Evt3Writer() {
  try {
    close();
  } catch (...) {
    // Errors are only reported by an explicit close().
  }
}

void Evt3Writer::start(TimeUs first_t) {
  time_base_ = (first_t >> 24) << 24;
  const std::string header =
      formatRawHeader(evt3HeaderEntries(core_.geometry(), metadata_, time_base_));
  core_.writeBytes(header.data(), header.size());
  started_ = true;
}

void Evt3Writer::flush() {
  core_.writeBytes(buf_.data(), buf_.size() * sizeof(std::uint16_t));
  words_ += buf_.size();
  buf_.clear();
}

void Evt3Writer::setTime(TimeUs t) {
  const TimeUs rel = t - time_base_;
  const std::int64_t th = rel >> 12;
  const auto low = static_cast<unsigned>(rel & 0xFFF);
  if (th_ < 0) {
    th_ = th;
    put(evt3::timeHigh(static_cast<unsigned>(th & 0xFFF)));
    put(evt3::timeLow(low));
  } else if (t == t_) {
    return;
  } else if (th != th_) {
    while (th - th_ > kMaxTimeHighStep) {
      th_ += kMaxTimeHighStep;
      put(evt3::timeHigh(static_cast<unsigned>(th_ & 0xFFF)));
    }
    th_ = th;
    put(evt3::timeHigh(static_cast<unsigned>(th & 0xFFF)));
    put(evt3::timeLow(low));
  } else {
    put(evt3::timeLow(low));
  }
  t_ = t;
}

void Evt3Writer::flushTriggers(TimeUs up_to) {
  core_.flushTriggers(up_to, [&](const TriggerEvent& tr) {
    setTime(tr.t_us);
    put(evt3::extTrigger(static_cast<unsigned>(tr.p), static_cast<unsigned>(tr.id)));
  });
}

void Evt3Writer::writeTriggers(std::span<const TriggerEvent> triggers) {
  core_.queueTriggers(triggers, 15);
}

void Evt3Writer::write(std::span<const Event> events) {
  core_.checkOpen();
  const std::size_t n = events.size();
  const int width = core_.geometry().width_px;
  for (std::size_t i = 0; i < n; ++i) {
    const Event& e = events[i];
    core_.checkEvent(e);
    // The time base must cover queued triggers that come before the first event.
    if (!started_) start(core_.firstTime(e));
    flushTriggers(e.t_us);
    setTime(e.t_us);
    if (e.y != y_) {
      y_ = e.y;
      put(evt3::addrY(e.y));
    }
    // A run: consecutive events on this row, at this time, of this polarity, x increasing
    // within 32 pixels of the first.
    std::uint32_t mask = 1;
    std::size_t j = i + 1;
    for (int last_x = e.x; j < n; ++j) {
      const Event& f = events[j];
      if (f.t_us != e.t_us || f.y != e.y || f.p != e.p || f.x <= last_x || f.x - e.x >= 32 ||
          f.x >= width) {
        break;
      }
      mask |= std::uint32_t{1} << (f.x - e.x);
      last_x = f.x;
    }
    const auto p = static_cast<unsigned>(e.p);
    if (j - i >= static_cast<std::size_t>(std::max(1, options_.min_vector_events)) && j - i > 1) {
      put(evt3::vectBaseX(e.x, p));
      put(evt3::vect12(mask & 0xFFFu));
      put(evt3::vect12((mask >> 12) & 0xFFFu));
      put(evt3::vect8(mask >> 24));
      core_.wrote(j - i, e.t_us);
      i = j - 1;
    } else {
      put(evt3::addrX(e.x, p));
      core_.wrote(1, e.t_us);
    }
  }
}

void Evt3Writer::close() {
  core_.close([&] {
    if (!started_) start(core_.firstQueuedTime());
    flushTriggers(std::numeric_limits<TimeUs>::max());
    flush();
  });
}

}  // namespace rallies::io
