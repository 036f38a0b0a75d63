// The RAW writers' shared part: output file, input checks, trigger queue.
#include "rallies/io/raw_writer.hpp"

#include <algorithm>

#include <fmt/format.h>

#include "rallies/core/error.hpp"

namespace rallies::io::detail {

RawWriterCore::RawWriterCore(const std::filesystem::path& file, SensorGeometry geometry,
                             int max_side, const char* format)
    : path_(file), geometry_(geometry), format_(format) {
  if (!geometry.valid() || geometry.width_px > max_side || geometry.height_px > max_side) {
    throw Error(fmt::format("{}: {} needs a sensor of 1 to {} pixels per side, got {}x{}",
                            file.string(), format, max_side, geometry.width_px,
                            geometry.height_px));
  }
  file_ = std::fopen(file.string().c_str(), "wb");
  if (file_ == nullptr) throw Error("cannot write '" + file.string() + "'");
}

RawWriterCore::~RawWriterCore() {
  if (file_ != nullptr) std::fclose(file_);
}

void RawWriterCore::checkOpen() const {
  if (file_ == nullptr) throw Error(path_.string() + ": write after close");
}

void RawWriterCore::checkGap(TimeUs t_us, const char* what) const {
  // Time words fill a gap (EVT 3.0: a few per 16.7 s of it): 2^62 us of one, a damaged time,
  // would be terabytes of them. A sensor emits noise events every few microseconds.
  const TimeUs last = std::max(last_written_, last_trigger_);
  if (last >= 0 && t_us - last > kMaxRawGapUs)
    throw Error(
        fmt::format("{}: {} at t = {} us comes {:.1f} h after the last event or trigger "
                    "(t = {} us): a damaged time in the input? (RAW files are written "
                    "with gaps of up to 24 h)",
                    path_.string(), what, t_us, double(t_us - last) / 3.6e9, last));
}

void RawWriterCore::checkEvent(const Event& e) const {
  checkOpen();
  if (e.t_us < 0 || e.t_us < last_written_) {
    throw Error(
        fmt::format("{}: event {} at t = {} us is out of time order (after t = {} us); "
                    "events must be time-sorted and not negative",
                    path_.string(), events_, e.t_us, last_written_));
  }
  checkGap(e.t_us, "event");
  if (!geometry_.contains(e.x, e.y) || (e.p != 0 && e.p != 1)) {
    throw Error(fmt::format(
        "{}: event {} at t = {} us: (x {}, y {}, p {}) is not a pixel of the {}x{} sensor with "
        "polarity 0 or 1",
        path_.string(), events_, e.t_us, e.x, e.y, e.p, geometry_.width_px, geometry_.height_px));
  }
}

void RawWriterCore::queueTriggers(std::span<const TriggerEvent> triggers, int max_id) {
  checkOpen();
  for (const TriggerEvent& tr : triggers) {
    if (tr.id < 0 || tr.id > max_id || (tr.p != 0 && tr.p != 1)) {
      throw Error(
          fmt::format("{}: trigger at t = {} us: id {} / value {} do not fit {} (id 0 to {}, "
                      "value 0 or 1{})",
                      path_.string(), tr.t_us, tr.id, tr.p, format_, max_id,
                      tr.id > max_id && tr.id <= 31 && (tr.p == 0 || tr.p == 1)
                          ? "; EVT 2.0 and 2.1 take ids up to 31, HDF5 any"
                          : ""));
    }
    if (tr.t_us < 0 || tr.t_us < last_trigger_ || tr.t_us < last_written_) {
      throw Error(
          fmt::format("{}: trigger at t = {} us is out of time order (after t = {} us); "
                      "triggers and events must be time-sorted",
                      path_.string(), tr.t_us, std::max(last_trigger_, last_written_)));
    }
    checkGap(tr.t_us, "trigger");
    last_trigger_ = tr.t_us;
    pending_.push_back(tr);
  }
}

TimeUs RawWriterCore::firstTime(const Event& e) const {
  return head_ < pending_.size() ? std::min(e.t_us, pending_[head_].t_us) : e.t_us;
}

TimeUs RawWriterCore::firstQueuedTime() const {
  return head_ < pending_.size() ? pending_[head_].t_us : 0;
}

void RawWriterCore::writeBytes(const void* data, std::size_t size) {
  if (size > 0 && std::fwrite(data, 1, size, file_) != size)
    throw Error("cannot write '" + path_.string() + "' (disk full?)");
}

void RawWriterCore::closeFile(bool check) {
  std::FILE* f = file_;
  file_ = nullptr;
  if (std::fclose(f) != 0 && check) throw Error("cannot write '" + path_.string() + "'");
}

}  // namespace rallies::io::detail
