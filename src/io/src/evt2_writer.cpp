// EVT 2.0 / 2.1 writer: a TIME_HIGH word whenever time bits 33..6 change, then one word per
// event (2.0) or per group of up to 32 pixels of a row (2.1), with the time's low 6 bits.
#include "rallies/io/evt2_writer.hpp"

#include <algorithm>
#include <bit>
#include <limits>

#include <fmt/format.h>

#include "rallies/core/error.hpp"
#include "rallies/io/evt2.hpp"
#include "rallies/io/evt21.hpp"

namespace rallies::io {

static_assert(std::endian::native == std::endian::little, "rallies writes little-endian files");

namespace {
// Consecutive TIME_HIGH words must differ by less than half the 28-bit range for a reader to
// tell a wrap from a step back; longer gaps get intermediate TIME_HIGH words.
constexpr std::int64_t kMaxTimeHighStep = (std::int64_t{1} << 27) - 1;
}  // namespace

Evt2Writer::Evt2Writer(const std::filesystem::path& file, SensorGeometry geometry,
                       const Metadata& metadata, Evt2WriterOptions options)
    : path_(file), geometry_(geometry), metadata_(metadata), options_(options) {
  if (!geometry.valid() || geometry.width_px > 2048 || geometry.height_px > 2048) {
    throw Error(fmt::format("{}: EVT 2.x needs a sensor of 1 to 2048 pixels per side, got {}x{}",
                            file.string(), geometry.width_px, geometry.height_px));
  }
  if (options.legacy_order && !options.evt21)
    throw Error(file.string() + ": the legacy byte order is an EVT 2.1 option");
  file_ = std::fopen(file.string().c_str(), "wb");
  if (file_ == nullptr) throw Error("cannot write '" + file.string() + "'");
  buf_.reserve(kBufferWords);
}

Evt2Writer::~Evt2Writer() {
  try {
    close();
  } catch (...) {
    // Errors are only reported by an explicit close().
  }
}

void Evt2Writer::start(TimeUs first_t) {
  time_base_ = (first_t >> 34) << 34;
  const std::string header =
      formatRawHeader(rawHeaderEntries(options_.evt21 ? EventFormat::Evt21 : EventFormat::Evt2,
                                       geometry_, metadata_, time_base_, options_.legacy_order));
  if (std::fwrite(header.data(), 1, header.size(), file_) != header.size()) {
    throw Error("cannot write '" + path_.string() + "'");
  }
  started_ = true;
}

void Evt2Writer::put(std::uint64_t word) {
  if (options_.evt21) {
    const evt21::FileWords w = evt21::toFile(word, options_.legacy_order);
    buf_.push_back(w.first);
    buf_.push_back(w.second);
  } else {
    buf_.push_back(static_cast<std::uint32_t>(word));
  }
  ++words_;
  if (buf_.size() >= kBufferWords) flush();
}

void Evt2Writer::flush() {
  if (buf_.empty()) return;
  if (std::fwrite(buf_.data(), sizeof(std::uint32_t), buf_.size(), file_) != buf_.size()) {
    throw Error("cannot write '" + path_.string() + "' (disk full?)");
  }
  buf_.clear();
}

void Evt2Writer::setTime(TimeUs t) {
  const std::int64_t th = (t - time_base_) >> 6;
  if (th == th_) return;
  const auto word = [&](std::int64_t v) {
    const auto bits = static_cast<std::uint64_t>(v) & 0x0FFFFFFFu;
    return options_.evt21 ? evt21::timeHighWord(bits) : std::uint64_t{evt2::timeHighWord(bits)};
  };
  if (th_ >= 0) {
    while (th - th_ > kMaxTimeHighStep) {
      th_ += kMaxTimeHighStep;
      put(word(th_));
    }
  }
  th_ = th;
  put(word(th));
}

void Evt2Writer::flushTriggers(TimeUs up_to) {
  while (pending_head_ < pending_.size() && pending_[pending_head_].t_us <= up_to) {
    const TriggerEvent& tr = pending_[pending_head_++];
    setTime(tr.t_us);
    const auto ts6 = static_cast<unsigned>((tr.t_us - time_base_) & 0x3F);
    const auto v = static_cast<unsigned>(tr.p), id = static_cast<unsigned>(tr.id);
    put(options_.evt21 ? evt21::triggerWord(v, id, ts6)
                       : std::uint64_t{evt2::triggerWord(v, id, ts6)});
    last_written_ = tr.t_us;
    ++triggers_;
  }
  if (pending_head_ == pending_.size()) {
    pending_.clear();
    pending_head_ = 0;
  }
}

void Evt2Writer::writeTriggers(std::span<const TriggerEvent> triggers) {
  if (file_ == nullptr) throw Error(path_.string() + ": write after close");
  for (const TriggerEvent& tr : triggers) {
    if (tr.id < 0 || tr.id > 31 || (tr.p != 0 && tr.p != 1)) {
      throw Error(
          fmt::format("{}: trigger at t = {} us: id {} / value {} do not fit EVT 2.x (id 0 to "
                      "31, value 0 or 1)",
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

void Evt2Writer::write(std::span<const Event> events) {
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
    const auto ts6 = static_cast<unsigned>((e.t_us - time_base_) & 0x3F);
    const auto p = static_cast<unsigned>(e.p);
    if (!options_.evt21) {
      put(evt2::cdWord(p, static_cast<unsigned>(e.x), static_cast<unsigned>(e.y), ts6));
      ++events_;
    } else {
      // A group: consecutive events at this time, on this row, of this polarity, x increasing
      // within the 32-pixel block of the first.
      const int base = e.x & ~31;
      std::uint32_t mask = std::uint32_t{1} << (e.x - base);
      std::size_t j = i + 1;
      for (int last_x = e.x; j < n; ++j) {
        const Event& f = events[j];
        if (f.t_us != e.t_us || f.y != e.y || f.p != e.p || f.x <= last_x || f.x - base >= 32 ||
            f.x >= geometry_.width_px)
          break;
        mask |= std::uint32_t{1} << (f.x - base);
        last_x = f.x;
      }
      put(evt21::cdWord(p, static_cast<unsigned>(base), static_cast<unsigned>(e.y), ts6, mask));
      events_ += j - i;
      i = j - 1;
    }
    last_written_ = e.t_us;
  }
}

void Evt2Writer::close() {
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
