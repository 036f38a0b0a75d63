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
constexpr std::int64_t kTimeHighRange = std::int64_t{1} << 28;
// The encoding's name; checked before the file is created.
const char* encodingName(const std::filesystem::path& file, const Evt2WriterOptions& options) {
  if (options.legacy_order && !options.evt21)
    throw Error(file.string() + ": the legacy byte order is an EVT 2.1 option");
  return options.evt21 ? "EVT 2.1" : "EVT 2.0";
}
}  // namespace

Evt2Writer::Evt2Writer(const std::filesystem::path& file, SensorGeometry geometry,
                       const Metadata& metadata, Evt2WriterOptions options)
    : core_(file, geometry, 2048, encodingName(file, options)),
      metadata_(metadata),
      options_(options) {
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
  const std::string header = formatRawHeader(
      rawHeaderEntries(options_.evt21 ? EventFormat::Evt21 : EventFormat::Evt2, core_.geometry(),
                       metadata_, time_base_, options_.legacy_order));
  core_.writeBytes(header.data(), header.size());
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
  core_.writeBytes(buf_.data(), buf_.size() * sizeof(std::uint32_t));
  buf_.clear();
}

void Evt2Writer::setTime(TimeUs t) {
  const std::int64_t th = (t - time_base_) >> 6;
  if (th == th_) return;
  const auto word = [&](std::int64_t v) {
    const auto bits = static_cast<std::uint64_t>(v) & 0x0FFFFFFFu;
    return options_.evt21 ? evt21::timeHighWord(bits) : std::uint64_t{evt2::timeHighWord(bits)};
  };
  if (th_ < 0) {
    th_ = th;
    put(word(th));
    return;
  }
  // Forward in steps a reader can follow. Prophesee's decoders count a wrap of the 28-bit
  // TIME_HIGH only as the step from its last value, 0x0FFFFFFF, to 0, as a camera writing one
  // every 64 us gives: a wrap is written as those two words.
  while (th_ < th) {
    const std::int64_t wrap_at = (th_ / kTimeHighRange + 1) * kTimeHighRange;
    const std::int64_t next = std::min(th, th_ + kMaxTimeHighStep);
    if (next >= wrap_at) {
      if (th_ != wrap_at - 1) put(word(wrap_at - 1));
      th_ = wrap_at;
    } else {
      th_ = next;
    }
    put(word(th_));
  }
}

void Evt2Writer::flushTriggers(TimeUs up_to) {
  core_.flushTriggers(up_to, [&](const TriggerEvent& tr) {
    setTime(tr.t_us);
    const auto ts6 = static_cast<unsigned>((tr.t_us - time_base_) & 0x3F);
    const auto v = static_cast<unsigned>(tr.p), id = static_cast<unsigned>(tr.id);
    put(options_.evt21 ? evt21::triggerWord(v, id, ts6)
                       : std::uint64_t{evt2::triggerWord(v, id, ts6)});
  });
}

void Evt2Writer::writeTriggers(std::span<const TriggerEvent> triggers) {
  core_.queueTriggers(triggers, 31);
}

void Evt2Writer::write(std::span<const Event> events) {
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
    const auto ts6 = static_cast<unsigned>((e.t_us - time_base_) & 0x3F);
    const auto p = static_cast<unsigned>(e.p);
    if (!options_.evt21) {
      put(evt2::cdWord(p, static_cast<unsigned>(e.x), static_cast<unsigned>(e.y), ts6));
      core_.wrote(1, e.t_us);
      continue;
    }
    // A group: consecutive events at this time, on this row, of this polarity, x increasing
    // within the 32-pixel block of the first.
    const int base = e.x & ~31;
    std::uint32_t mask = std::uint32_t{1} << (e.x - base);
    std::size_t j = i + 1;
    for (int last_x = e.x; j < n; ++j) {
      const Event& f = events[j];
      if (f.t_us != e.t_us || f.y != e.y || f.p != e.p || f.x <= last_x || f.x - base >= 32 ||
          f.x >= width)
        break;
      mask |= std::uint32_t{1} << (f.x - base);
      last_x = f.x;
    }
    put(evt21::cdWord(p, static_cast<unsigned>(base), static_cast<unsigned>(e.y), ts6, mask));
    core_.wrote(j - i, e.t_us);
    i = j - 1;
  }
}

void Evt2Writer::close() {
  core_.close([&] {
    if (!started_) start(core_.firstQueuedTime());
    flushTriggers(std::numeric_limits<TimeUs>::max());
    flush();
  });
}

}  // namespace rallies::io
