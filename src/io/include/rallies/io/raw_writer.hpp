#pragma once
// What the RAW writers (EVT 2.0/2.1 in evt2_writer.hpp, EVT 3.0 in evt3.hpp) share: the output
// file, the checks of events and triggers against order and sensor, and the queue that holds
// triggers until an event at or after them is written.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "rallies/core/event.hpp"

namespace rallies::io::detail {

/// The longest gap without an event or trigger the RAW writers write (24 h; longer is taken for
/// a damaged time).
inline constexpr TimeUs kMaxRawGapUs = 86'400'000'000;

class RawWriterCore {
 public:
  /// Opens `file` for writing; throws Error when `geometry` is not 1 to `max_side` pixels per
  /// side (`format`, e.g. "EVT 3.0", names the encoding in the message) or the file cannot be
  /// created.
  RawWriterCore(const std::filesystem::path& file, SensorGeometry geometry, int max_side,
                const char* format);
  RawWriterCore(const RawWriterCore&) = delete;
  RawWriterCore& operator=(const RawWriterCore&) = delete;
  ~RawWriterCore();

  /// Throws Error once the file is closed.
  void checkOpen() const;
  /// Throws Error after close, or for an event out of time order, more than kMaxRawGapUs after
  /// the last event or trigger, off the sensor, with a polarity other than 0/1 or a negative
  /// time.
  void checkEvent(const Event& e) const;
  /// Throws Error for a time more than kMaxRawGapUs after the last event or trigger.
  void checkGap(TimeUs t_us, const char* what) const;
  /// Checks and queues triggers (id 0..max_id, value 0/1, time-sorted, not before written
  /// events).
  void queueTriggers(std::span<const TriggerEvent> triggers, int max_id);
  /// The earliest time to be written when `e` is the first event: it or a queued trigger.
  [[nodiscard]] TimeUs firstTime(const Event& e) const;
  [[nodiscard]] TimeUs firstQueuedTime() const;  ///< 0 when nothing is queued
  /// Hands each queued trigger at or before `up_to` to `write_one`, in order.
  template <class Fn>
  void flushTriggers(TimeUs up_to, Fn&& write_one) {
    while (head_ < pending_.size() && pending_[head_].t_us <= up_to) {
      const TriggerEvent tr = pending_[head_++];
      write_one(tr);
      last_written_ = tr.t_us;
      ++triggers_;
    }
    if (head_ == pending_.size()) {
      pending_.clear();
      head_ = 0;
    }
  }
  /// Records that events up to time `t` were written.
  void wrote(std::uint64_t n_events, TimeUs t) {
    events_ += n_events;
    last_written_ = t;
  }
  void writeBytes(const void* data, std::size_t size);
  /// Runs `finish` (what is left to write), then closes the file; the file is closed even when
  /// `finish` throws. Does nothing once closed.
  template <class Fn>
  void close(Fn&& finish) {
    if (file_ == nullptr) return;
    try {
      finish();
    } catch (...) {
      closeFile(false);
      throw;
    }
    closeFile(true);
  }
  [[nodiscard]] bool open() const { return file_ != nullptr; }
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }
  [[nodiscard]] SensorGeometry geometry() const { return geometry_; }
  [[nodiscard]] std::uint64_t events() const { return events_; }
  [[nodiscard]] std::uint64_t triggers() const { return triggers_; }

 private:
  void closeFile(bool check);

  std::filesystem::path path_;
  std::FILE* file_ = nullptr;
  SensorGeometry geometry_;
  std::string format_;
  std::vector<TriggerEvent> pending_;
  std::size_t head_ = 0;
  TimeUs last_written_ = -1;  ///< last event or trigger time written
  TimeUs last_trigger_ = -1;  ///< last trigger time queued
  std::uint64_t events_ = 0, triggers_ = 0;
};

}  // namespace rallies::io::detail
