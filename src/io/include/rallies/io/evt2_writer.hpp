#pragma once
// Writers of EVT 2.0 and EVT 2.1 RAW files (the formats of Prophesee's Gen3 and of IMX636 EVKs
// in their default modes; layouts in evt2.hpp, evt21.hpp and docs/formats.md).
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <span>
#include <vector>

#include "rallies/core/event.hpp"
#include "rallies/io/raw_header.hpp"
#include "rallies/io/raw_writer.hpp"

namespace rallies::io {

struct Evt2WriterOptions {
  bool evt21 = false;         ///< EVT 2.1 (vectors of up to 32 pixels of a row) instead of 2.0
  bool legacy_order = false;  ///< EVT 2.1 only: the two 32-bit halves swapped (IMX636 legacy)
};

/// Writes an EVT 2.0 or 2.1 RAW file: an EVK-like header, then the words. Events and triggers
/// must each come in time order and, together, in time order too: triggers are queued and
/// written before the first later event (or on close). Times are absolute: TIME_HIGH carries
/// 34 bits of time, so the multiple of 2^34 us below the first time goes in the header's
/// `time_base_us` key; gaps of over two hours get intermediate TIME_HIGH words. EVT 2.1 groups
/// consecutive events of one time, row and polarity that fall in one 32-pixel-aligned block.
class Evt2Writer {
 public:
  Evt2Writer(const std::filesystem::path& file, SensorGeometry geometry,
             const Metadata& metadata = {}, Evt2WriterOptions options = {});
  Evt2Writer(const Evt2Writer&) = delete;
  Evt2Writer& operator=(const Evt2Writer&) = delete;
  /// Closes the file if close() was not called (errors are then lost).
  ~Evt2Writer();

  /// Throws Error on events out of order, off the sensor, with a polarity other than 0/1 or a
  /// negative time.
  void write(std::span<const Event> events);
  /// Queues triggers (id 0..31, value 0/1, in time order, not before written events).
  void writeTriggers(std::span<const TriggerEvent> triggers);
  /// Writes what is queued and closes the file; throws Error on write failure.
  void close();

  [[nodiscard]] std::uint64_t eventsWritten() const { return core_.events(); }
  [[nodiscard]] std::uint64_t triggersWritten() const { return core_.triggers(); }
  [[nodiscard]] std::uint64_t wordsWritten() const { return words_; }

 private:
  void start(TimeUs first_t);
  void setTime(TimeUs t);
  void flushTriggers(TimeUs up_to);
  void put(std::uint64_t word);  // a logical word: 32 bits (EVT 2.0) or 64 (EVT 2.1)
  void flush();

  static constexpr std::size_t kBufferWords = 1 << 19;
  detail::RawWriterCore core_;
  Metadata metadata_;
  Evt2WriterOptions options_;
  std::vector<std::uint32_t> buf_;
  bool started_ = false;
  TimeUs time_base_ = 0;
  std::int64_t th_ = -1;  // TIME_HIGH of the current time (time_base-relative time >> 6)
  std::uint64_t words_ = 0;
};

}  // namespace rallies::io
