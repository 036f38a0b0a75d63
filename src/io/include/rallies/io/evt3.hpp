#pragma once
// EVT 3.0: 16-bit little-endian stateful words, type in bits 15..12 (layouts in
// docs/formats.md).
//   ADDR_Y 0x0 (y = 10..0)          ADDR_X 0x2 (x = 10..0, polarity = 11): one event
//   VECT_BASE_X 0x3 (x, polarity)   VECT_12 0x4 (12-bit mask), VECT_8 0x5 (8-bit mask)
//   TIME_LOW 0x6 (time bits 11..0)  TIME_HIGH 0x8 (time bits 23..12)
//   EXT_TRIGGER 0xA (value = bit 0, id = 11..8)
//   OTHERS 0xE, CONTINUED_4 0x7, CONTINUED_12 0xF: skipped
// The 24-bit time wraps every 2^24 us (16.8 s); it is unwrapped into a monotonic 64-bit time.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "rallies/io/event_decoding.hpp"
#include "rallies/io/raw_header.hpp"
#include "rallies/io/raw_writer.hpp"

namespace rallies::io {

namespace evt3 {
inline constexpr std::uint16_t kAddrY = 0x0;
inline constexpr std::uint16_t kAddrX = 0x2;
inline constexpr std::uint16_t kVectBaseX = 0x3;
inline constexpr std::uint16_t kVect12 = 0x4;
inline constexpr std::uint16_t kVect8 = 0x5;
inline constexpr std::uint16_t kTimeLow = 0x6;
inline constexpr std::uint16_t kContinued4 = 0x7;
inline constexpr std::uint16_t kTimeHigh = 0x8;
inline constexpr std::uint16_t kExtTrigger = 0xA;
inline constexpr std::uint16_t kOthers = 0xE;
inline constexpr std::uint16_t kContinued12 = 0xF;

constexpr std::uint16_t word(std::uint16_t type, unsigned payload) {
  return static_cast<std::uint16_t>((type << 12) | (payload & 0xFFFu));
}
constexpr std::uint16_t addrY(unsigned y) {
  return word(kAddrY, y & 0x7FFu);
}
constexpr std::uint16_t addrX(unsigned x, unsigned p) {
  return word(kAddrX, ((p & 1u) << 11) | (x & 0x7FFu));
}
constexpr std::uint16_t vectBaseX(unsigned x, unsigned p) {
  return word(kVectBaseX, ((p & 1u) << 11) | (x & 0x7FFu));
}
constexpr std::uint16_t vect12(unsigned mask) {
  return word(kVect12, mask & 0xFFFu);
}
constexpr std::uint16_t vect8(unsigned mask) {
  return word(kVect8, mask & 0xFFu);
}
constexpr std::uint16_t timeLow(unsigned low) {
  return word(kTimeLow, low);
}
constexpr std::uint16_t timeHigh(unsigned high) {
  return word(kTimeHigh, high);
}
constexpr std::uint16_t extTrigger(unsigned value, unsigned id) {
  return word(kExtTrigger, ((id & 0xFu) << 8) | (value & 1u));
}
}  // namespace evt3

/// Streaming EVT 3.0 decoder. Accepts vectors as VECT_BASE_X followed by any number of VECT_12
/// and VECT_8 words (each advances the base).
template <class Policy = Validated>
class Evt3Decoder : public DecoderBase {
 public:
  static constexpr std::size_t kWordBytes = 2;

  /// `time_base_us` is added to every time (the `time_base_us` header key).
  Evt3Decoder(SensorGeometry geometry, const DecodeOptions& options, std::string source,
              TimeUs time_base_us = 0)
      : DecoderBase(geometry, options, std::move(source)), base_(time_base_us) {}

  /// Decodes `n_words` words at `data`, the first at byte `offset` of the file.
  void decode(const std::byte* data, std::size_t n_words, std::uint64_t offset, EventChunk& out);

 private:
  void vector(std::uint32_t mask, int width, std::uint64_t offset, std::uint16_t w,
              EventChunk& out);
  void emit(int x, int p, std::uint64_t offset, EventChunk& out);
  void dropNoTime(std::uint64_t n);

  CounterUnwrapper<12> th_;
  StepUndo<12> undo_;
  bool th_valid_ = false;    ///< false before the first TIME_HIGH and after a bad one
  bool time_valid_ = false;  ///< false also after a bad TIME_LOW
  TimeUs base_ = 0;
  TimeUs t_ = 0;
  int y_ = -1;
  int base_x_ = -1;
  int vect_p_ = 0;
};

extern template class Evt3Decoder<Validated>;
extern template class Evt3Decoder<Trusted>;

struct Evt3WriterOptions {
  /// A run of at least this many events (one row, one time, one polarity, increasing x within
  /// 32 pixels, consecutive in the input) is written as VECT_BASE_X + VECT_12 + VECT_12 +
  /// VECT_8 (4 words) instead of one ADDR_X per event. 5 is where the vector becomes shorter.
  int min_vector_events = 5;
};

/// Writes an EVT 3.0 RAW file: an EVK4-like header, then the words. Events and triggers must
/// each come in time order and, together, in time order too: triggers are queued and written
/// before the first later event (or on close). Times are absolute: if the first time is beyond
/// 2^24 us, the multiple of 2^24 us below it is kept in the header's `time_base_us` key.
class Evt3Writer {
 public:
  Evt3Writer(const std::filesystem::path& file, SensorGeometry geometry,
             const Metadata& metadata = {}, Evt3WriterOptions options = {});
  Evt3Writer(const Evt3Writer&) = delete;
  Evt3Writer& operator=(const Evt3Writer&) = delete;
  /// Closes the file if close() was not called (errors are then lost).
  ~Evt3Writer();

  /// Throws Error on events out of order, off the sensor, with a polarity other than 0/1 or a
  /// negative time.
  void write(std::span<const Event> events);
  /// Queues triggers (id 0..15, value 0/1, in time order, not before written events).
  void writeTriggers(std::span<const TriggerEvent> triggers);
  /// Writes what is queued and closes the file; throws Error on write failure.
  void close();

  [[nodiscard]] std::uint64_t eventsWritten() const { return core_.events(); }
  [[nodiscard]] std::uint64_t triggersWritten() const { return core_.triggers(); }
  [[nodiscard]] std::uint64_t wordsWritten() const { return words_; }

 private:
  void setTime(TimeUs t);
  void flushTriggers(TimeUs up_to);
  void put(std::uint16_t w) {
    buf_.push_back(w);
    if (buf_.size() >= kBufferWords) flush();
  }
  void flush();
  void start(TimeUs first_t);

  static constexpr std::size_t kBufferWords = 1 << 19;
  detail::RawWriterCore core_;
  Metadata metadata_;
  Evt3WriterOptions options_;
  std::vector<std::uint16_t> buf_;
  bool started_ = false;
  TimeUs time_base_ = 0;
  TimeUs t_ = -1;         ///< current time (absolute)
  std::int64_t th_ = -1;  ///< current (time - base) >> 12
  int y_ = -1;
  std::uint64_t words_ = 0;
};

}  // namespace rallies::io
