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
    : path_(file), geometry_(geometry), metadata_(metadata), options_(options) {
  if (!geometry.valid() || geometry.width_px > 2048 || geometry.height_px > 2048) {
    throw Error(fmt::format("{}: EVT 3.0 needs a sensor of 1 to 2048 pixels per side, got {}x{}",
                            file.string(), geometry.width_px, geometry.height_px));
  }
  file_ = std::fopen(file.string().c_str(), "wb");
  if (file_ == nullptr) throw Error("cannot write '" + file.string() + "'");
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
  const std::string header = formatRawHeader(evt3HeaderEntries(geometry_, metadata_, time_base_));
  if (std::fwrite(header.data(), 1, header.size(), file_) != header.size()) {
    throw Error("cannot write '" + path_.string() + "'");
  }
  started_ = true;
}

void Evt3Writer::flush() {
  if (buf_.empty()) return;
  if (std::fwrite(buf_.data(), sizeof(std::uint16_t), buf_.size(), file_) != buf_.size()) {
    throw Error("cannot write '" + path_.string() + "' (disk full?)");
  }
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
  while (pending_head_ < pending_.size() && pending_[pending_head_].t_us <= up_to) {
    const TriggerEvent& tr = pending_[pending_head_++];
    setTime(tr.t_us);
    put(evt3::extTrigger(static_cast<unsigned>(tr.p), static_cast<unsigned>(tr.id)));
    last_written_ = tr.t_us;
    ++triggers_;
  }
  if (pending_head_ == pending_.size()) {
    pending_.clear();
    pending_head_ = 0;
  }
}

void Evt3Writer::writeTriggers(std::span<const TriggerEvent> triggers) {
  if (file_ == nullptr) throw Error(path_.string() + ": write after close");
  for (const TriggerEvent& tr : triggers) {
    if (tr.id < 0 || tr.id > 15 || (tr.p != 0 && tr.p != 1)) {
      throw Error(
          fmt::format("{}: trigger at t = {} us: id {} / value {} do not fit EVT 3.0 "
                      "(id 0 to 15, value 0 or 1)",
                      path_.string(), tr.t_us, tr.id, tr.p));
    }
    if (tr.t_us < 0 || tr.t_us < last_trigger_ || tr.t_us < last_written_) {
      throw Error(
          fmt::format("{}: trigger at t = {} us is out of time order (after t = {} us); "
                      "triggers and events must be time-sorted",
                      path_.string(), tr.t_us, std::max(last_trigger_, last_written_)));
    }
    last_trigger_ = tr.t_us;
    pending_.push_back(tr);
  }
}

void Evt3Writer::write(std::span<const Event> events) {
  if (file_ == nullptr) throw Error(path_.string() + ": write after close");
  const std::size_t n = events.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Event& e = events[i];
    if (e.t_us < 0 || e.t_us < last_written_) {
      throw Error(
          fmt::format("{}: event {} at t = {} us is out of time order (after t = {} us); "
                      "events must be time-sorted and not negative",
                      path_.string(), events_, e.t_us, last_written_));
    }
    if (!geometry_.contains(e.x, e.y) || (e.p != 0 && e.p != 1)) {
      throw Error(fmt::format(
          "{}: event {} at t = {} us: (x {}, y {}, p {}) is not a pixel of "
          "the {}x{} sensor with polarity 0 or 1",
          path_.string(), events_, e.t_us, e.x, e.y, e.p, geometry_.width_px, geometry_.height_px));
    }
    if (!started_) {
      // The time base must cover queued triggers that come before the first event.
      const bool queued = pending_head_ < pending_.size();
      start(queued ? std::min(e.t_us, pending_[pending_head_].t_us) : e.t_us);
    }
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
          f.x >= geometry_.width_px) {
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
      events_ += j - i;
      i = j - 1;
    } else {
      put(evt3::addrX(e.x, p));
      ++events_;
    }
    last_written_ = e.t_us;
  }
}

void Evt3Writer::close() {
  if (file_ == nullptr) return;
  std::FILE* f = file_;
  try {
    if (!started_) start(pending_.empty() ? 0 : pending_[pending_head_].t_us);
    flushTriggers(std::numeric_limits<TimeUs>::max());
    flush();
  } catch (...) {
    std::fclose(f);
    file_ = nullptr;
    throw;
  }
  file_ = nullptr;
  if (std::fclose(f) != 0) throw Error("cannot write '" + path_.string() + "'");
}

}  // namespace rallies::io
