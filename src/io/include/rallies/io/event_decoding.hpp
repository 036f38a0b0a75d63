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
  /// Of invalid_words (DAT, HDF5: invalid_events), time words or event times that jumped the
  /// time ahead and proved damaged when the next two went on from before them; what followed
  /// them up to the second is counted as invalid (docs/formats.md, "Bad files").
  std::uint64_t damaged_jumps = 0;
  std::string first_issue;  ///< message of the first skipped problem, if any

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

/// Only a time step of more than this can be undone as a damaged word (DecoderBase::StepUndo): a
/// smaller one loses little when left (the time catches up within it), and may be a file's own
/// small disorder.
inline constexpr TimeUs kMinDamagedJumpUs = 1000;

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

  /// A time counter's state before its last large step, kept to undo that step when it proves
  /// to have been a damaged word: one flipped bit can move the time far ahead, and every good
  /// word after it would then be refused as going backwards until the recording caught up.
  /// Proof takes two time words in a row that the counter refuses but that go on from before the
  /// step (each at or after the one before it, both short of where the step went): one such word
  /// may itself be the damaged one (a word damaged backwards after a real gap), two consistent
  /// ones are the recording's own timeline (docs/formats.md, "Bad files").
  template <int Bits>
  struct StepUndo {
    bool armed = false;
    CounterUnwrapper<Bits> before;  ///< the counter before the step
    TimeUs last_t = 0;              ///< the decoder's last time before the step
    std::size_t events = 0;         ///< the output's sizes before the step
    std::size_t triggers = 0;
    std::uint64_t offset = 0;        ///< byte of the word that made the step
    bool pending = false;            ///< one refused word went on from before the step
    CounterUnwrapper<Bits> chain;    ///< `before` stepped to that word
    std::uint64_t chain_offset = 0;  ///< its byte
    /// Called at the start of every decode call: what an earlier call appended may already be
    /// delivered, and what was delivered is not taken back.
    void forget() { armed = false; }
  };

  /// Steps `counter` to `raw`, the value of the word at byte `offset`, checking it: returns
  /// true when the time moved on (also by undoing a damaged step), false after a step back,
  /// reported with `refused()`'s message. `last_t` is the decoder's last time, `unit_us` the
  /// counter's unit and `word` its word's name (messages). A refused word that goes on from before
  /// the last large step is refused all the same (what follows it is dropped), but the next such
  /// word undoes the step: it is reported at its own word, what `out` gained since it is dropped
  /// and counted as invalid events, and the counter goes on from the two words. With
  /// `word_is_event` (DAT: each record holds its time) a refused word counts as an invalid event,
  /// and an undone one through its dropped event.
  template <int Bits, class Refused>
  bool stepChecked(CounterUnwrapper<Bits>& counter, StepUndo<Bits>& undo, std::uint64_t raw,
                   std::uint64_t offset, TimeUs& last_t, EventChunk& out, const char* word,
                   TimeUs unit_us, bool word_is_event, Refused&& refused) {
    const CounterUnwrapper<Bits> previous = counter;
    if (counter.step(raw)) {
      // Only a large step is kept to be undone (the common small one costs one store).
      if (previous.started() &&
          (counter.value() - previous.value()) * unit_us > kMinDamagedJumpUs) {
        undo.armed = true;
        undo.before = previous;
        undo.last_t = last_t;
        undo.events = out.events.size();
        undo.triggers = out.triggers.size();
        undo.offset = offset;
        undo.pending = false;
      } else {
        undo.armed = false;
      }
      return true;
    }
    std::uint64_t& refused_count = word_is_event ? stats_.invalid_events : stats_.invalid_words;
    if (!undo.armed) {
      report(offset, refused_count, 1, refused);
      return false;
    }
    const TimeUs jump_us = (counter.value() - undo.before.value()) * unit_us;
    // Does `raw` go on from `from`, short of the jumped time?
    const auto goesOn = [&](const CounterUnwrapper<Bits>& from, CounterUnwrapper<Bits>& to) {
      to = from;
      return to.step(raw) && to.value() < counter.value();
    };
    CounterUnwrapper<Bits> next;
    if (undo.pending && goesOn(undo.chain, next) && out.events.size() >= undo.events &&
        out.triggers.size() >= undo.triggers) {
      const std::size_t dropped =
          out.events.size() - undo.events + out.triggers.size() - undo.triggers;
      report(undo.offset, stats_.invalid_words, word_is_event ? 0 : 1,
             [&] { return damagedJump(word, jump_us, undo.chain_offset, offset, dropped); });
      ++stats_.damaged_jumps;
      stats_.invalid_events += dropped;
      out.events.resize(undo.events);
      out.triggers.resize(undo.triggers);
      counter = next;
      last_t = undo.last_t;
      undo.armed = false;
      return true;
    }
    undo.pending = goesOn(undo.before, undo.chain);
    undo.chain_offset = offset;
    if (!undo.pending) {
      report(offset, refused_count, 1, refused);
    } else {
      report(offset, refused_count, 1,
             [&] { return refused() + jumpHint(word, undo.offset, jump_us); });
    }
    return false;
  }

  /// "WORD at byte J jumps the time N us ahead, and the WORDs at bytes A and B go on from before
  /// it: a damaged WORD ...".
  [[nodiscard]] std::string damagedJump(const char* word, TimeUs jump_us, std::uint64_t first,
                                        std::uint64_t second, std::size_t dropped) const;
  /// " (or the WORD at byte J before it, which jumped the time N us ahead, was damaged)".
  [[nodiscard]] static std::string jumpHint(const char* word, std::uint64_t jump_offset,
                                            TimeUs jump_us);

  /// Applies the 28-bit value `raw` of an EVT 2.0 / 2.1 TIME_HIGH word at byte `offset` to `th`.
  /// Returns whether the events that follow have a valid time: false after a step backwards,
  /// which the validated policy reports (and leaves `th` as it was); the trusted one follows it.
  /// The validated policy undoes a damaged step (`stepChecked`).
  template <class Policy>
  bool stepTimeHigh28(CounterUnwrapper<28>& th, StepUndo<28>& undo, std::uint64_t raw,
                      std::uint64_t offset, TimeUs& last_t, EventChunk& out) {
    if constexpr (Policy::kValidate) {
      const std::uint64_t prev = static_cast<std::uint64_t>(th.value());
      return stepChecked(th, undo, raw, offset, last_t, out, "TIME_HIGH", 64, false,
                         [&] { return timeHighBackwards(raw, prev); });
    } else {
      if (!th.step(raw)) th.force(raw);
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
