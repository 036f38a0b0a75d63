#pragma once
// What every event-file decoder shares: options, counters, the output chunk, the validation
// policies and the handling of bad input (throw, or skip and count).
//
// Decoders are templated on a validation policy, so that one implementation gives two paths:
// `Validated` checks the grammar of the stream, the sensor geometry and the time order, and
// `Trusted` skips those checks for files known to be good. Neither path can crash or read out of
// bounds on any input; only `Validated` guarantees that no wrong event gets through.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "rallies/core/error.hpp"
#include "rallies/core/event.hpp"

namespace rallies::io {

/// Grammar, geometry and time-order checks on (the default).
struct Validated {
  static constexpr bool kValidate = true;
};
/// Checks off: the fast path for trusted files.
struct Trusted {
  static constexpr bool kValidate = false;
};

struct DecodeOptions {
  /// Skip and count bad words, events and trailing bytes instead of throwing an Error.
  bool skip_invalid = false;
  /// false selects the `Trusted` path (no checks; skip_invalid then has no effect).
  bool validate = true;
};

/// Counters of one decoded stream. Only `events` and `triggers` reach the output.
struct DecodeStats {
  std::uint64_t words = 0;              ///< words (DAT: records) read
  std::uint64_t events = 0;             ///< change events delivered
  std::uint64_t triggers = 0;           ///< trigger events delivered
  std::uint64_t ignored_words = 0;      ///< OTHERS, CONTINUED, IMU words: skipped by design
  std::uint64_t before_first_time = 0;  ///< events and triggers before the first time word
  std::uint64_t invalid_words = 0;      ///< skipped words: unknown type, bad time, bad grammar
  std::uint64_t invalid_events = 0;     ///< dropped events: off the sensor, time going backwards
  std::uint64_t truncated_bytes = 0;    ///< bytes of a partial word at the end of the file
  std::string first_issue;              ///< message of the first skipped problem, if any

  /// Everything that was skipped because it was invalid (not the by-design drops).
  [[nodiscard]] std::uint64_t skipped() const {
    return invalid_words + invalid_events + truncated_bytes;
  }
};

/// Decoded events and triggers, each in stream order.
struct EventChunk {
  std::vector<Event> events;
  std::vector<TriggerEvent> triggers;

  void clear() {
    events.clear();
    triggers.clear();
  }
  [[nodiscard]] bool empty() const { return events.empty() && triggers.empty(); }
  /// Makes room for `more` events before a decoder appends them, growing at least geometrically
  /// (a decoder fed small pieces does not reallocate for each). Growing event by event costs
  /// more than the decoding: fresh pages of each larger buffer, most in a virtual machine.
  void reserveEvents(std::size_t more) {
    const std::size_t need = events.size() + more;
    if (events.capacity() < need) events.reserve(std::max(need, 2 * events.capacity()));
  }
};

/// Unwraps a free-running counter of `Bits` bits into a monotonic 64-bit count. A step forward
/// of less than half the range is taken as progress (through a wrap when the raw value falls);
/// a larger one as the counter going backwards, which `step` refuses.
template <int Bits>
class CounterUnwrapper {
 public:
  static constexpr std::uint64_t kMask = (std::uint64_t{1} << Bits) - 1;
  static constexpr std::uint64_t kHalf = std::uint64_t{1} << (Bits - 1);

  [[nodiscard]] bool started() const { return started_; }
  /// The unwrapped count (the first raw value plus every step since).
  [[nodiscard]] std::int64_t value() const { return value_; }

  /// Moves to `raw`; returns false, changing nothing, when that is a step backwards.
  bool step(std::uint64_t raw) {
    raw &= kMask;
    if (!started_) {
      started_ = true;
      last_ = raw;
      value_ = static_cast<std::int64_t>(raw);
      return true;
    }
    const std::uint64_t d = (raw - last_) & kMask;
    if (d >= kHalf) return false;
    value_ += static_cast<std::int64_t>(d);
    last_ = raw;
    return true;
  }
  /// Moves to `raw` even when that is backwards (the unchecked path).
  void force(std::uint64_t raw) {
    raw &= kMask;
    value_ -= static_cast<std::int64_t>((last_ - raw) & kMask);
    last_ = raw;
  }

 private:
  bool started_ = false;
  std::uint64_t last_ = 0;
  std::int64_t value_ = 0;
};

/// State shared by the stream decoders: geometry, counters and the handling of bad input, which
/// throws an Error "SOURCE: byte OFFSET: WHAT" or, with skip_invalid, counts it and keeps the
/// first message. Messages are only built when needed.
class DecoderBase {
 public:
  DecoderBase(const DecoderBase&) = delete;
  DecoderBase& operator=(const DecoderBase&) = delete;

  [[nodiscard]] const DecodeStats& stats() const { return stats_; }
  [[nodiscard]] SensorGeometry geometry() const { return geometry_; }
  [[nodiscard]] const std::string& source() const { return source_; }

  /// Ends the stream: `trailing_bytes` bytes of a partial word were left at byte `offset`.
  void finish(std::size_t trailing_bytes, std::uint64_t offset, std::size_t word_bytes);

  /// Reports a problem at byte `offset`: throws, or adds `n` to `counter`. `what` is a callable
  /// returning the message.
  template <class What>
  void report(std::uint64_t offset, std::uint64_t& counter, std::uint64_t n, What&& what) {
    if (!skip_) fail(offset, what());
    if (stats_.first_issue.empty()) stats_.first_issue = where(offset) + ": " + what();
    counter += n;
  }
  /// The "SOURCE: byte OFFSET" prefix of messages.
  [[nodiscard]] std::string where(std::uint64_t offset) const;
  [[noreturn]] void fail(std::uint64_t offset, const std::string& what) const;

 protected:
  DecoderBase(SensorGeometry geometry, const DecodeOptions& options, std::string source)
      : geometry_(geometry), source_(std::move(source)), skip_(options.skip_invalid) {}
  ~DecoderBase() = default;

  /// "event at (x, y) outside the WxH sensor".
  [[nodiscard]] std::string offSensor(int x, int y) const;
  /// "time goes backwards: ... t = A us after t = B us".
  [[nodiscard]] static std::string backwards(const char* what, TimeUs t, TimeUs last);

  /// Applies the 28-bit value `raw` of an EVT 2.0 / 2.1 TIME_HIGH word at byte `offset` to `th`.
  /// Returns whether the events that follow have a valid time: false after a step backwards,
  /// which the validated policy reports (and leaves `th` as it was); the trusted one follows it.
  template <class Policy>
  bool stepTimeHigh28(CounterUnwrapper<28>& th, std::uint64_t raw, std::uint64_t offset) {
    if (th.step(raw)) return true;
    if constexpr (Policy::kValidate) {
      const std::uint64_t prev = static_cast<std::uint64_t>(th.value());
      report(offset, stats_.invalid_words, 1, [&] { return timeHighBackwards(raw, prev); });
      return false;
    } else {
      th.force(raw);
      return true;
    }
  }
  /// "time goes backwards: TIME_HIGH ... after ..." for a 28-bit TIME_HIGH.
  [[nodiscard]] static std::string timeHighBackwards(std::uint64_t raw, std::uint64_t prev);

  SensorGeometry geometry_;
  DecodeStats stats_;
  std::string source_;
  bool skip_;
};

/// "0x1f2e" style hex for messages.
std::string hex(std::uint64_t value, int digits);

}  // namespace rallies::io
