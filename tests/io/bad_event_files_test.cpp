// Malformed event files: each problem gives an Error naming the file and the byte, or, with
// skip_invalid, is skipped and counted; never a crash and never a wrong event.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>

#include "event_test_util.hpp"
#include "rallies/io/dat.hpp"
#include "rallies/io/event_file.hpp"
#include "rallies/io/evt2.hpp"
#include "rallies/io/evt21.hpp"
#include "rallies/io/evt3.hpp"
#include "rallies/io/hdf5_events.hpp"
#include "rallies/test_support/dat_file.hpp"

namespace rallies::io::test {
namespace {

using namespace evt3;
using W16 = std::vector<std::uint16_t>;

const std::size_t kHeaderBytes = kEvt3Header.size();

ReadOptions skipping() {
  ReadOptions o;
  o.skip_invalid = true;
  return o;
}

class BadFiles : public EventFiles {
 protected:
  /// Reads `name` strictly (expects an Error) and skipping (returns the events and stats).
  std::string strictError(const fs::path& file) {
    return errorOf([&] { readEventFile(file); });
  }
  EventChunk skipRead(const fs::path& file, DecodeStats& st) {
    return readEventFile(file, skipping(), &st);
  }
};

TEST_F(BadFiles, TruncatedLastWord) {
  const W16 words = {timeHigh(1), timeLow(2), addrY(3), addrX(4, 1)};
  const auto file = writeFile("t.raw", kEvt3Header + bytesOf(words) + "\x05");
  const std::string msg = strictError(file);
  EXPECT_NE(msg.find(file.string() + ": byte " + std::to_string(kHeaderBytes + 8)),
            std::string::npos)
      << msg;
  EXPECT_NE(msg.find("truncated: 1 byte(s) of a partial 2-byte word"), std::string::npos) << msg;
  DecodeStats st;
  const auto out = skipRead(file, st);
  EXPECT_EQ(out.events.size(), 1u);
  EXPECT_EQ(st.truncated_bytes, 1u);
  EXPECT_NE(st.first_issue.find("truncated"), std::string::npos);
}

TEST_F(BadFiles, MissingOrWrongHeader) {
  const std::string data = bytesOf(W16{timeHigh(1), addrY(3), addrX(4, 1)});
  const std::string none = strictError(writeFile("none.raw", data));
  EXPECT_NE(none.find("none.raw: header names no event format"), std::string::npos) << none;
  EXPECT_NE(none.find("is this a RAW file?"), std::string::npos) << none;

  const std::string unknown =
      strictError(writeFile("evt4.raw", "% format EVT4;height=720;width=1280\n" + data));
  EXPECT_NE(unknown.find("evt4.raw: header: unsupported event format 'EVT4'"), std::string::npos)
      << unknown;

  const std::string no_size = strictError(writeFile("nosize.raw", "% evt 3.0\n% end\n" + data));
  EXPECT_NE(no_size.find("nosize.raw: the RAW header gives no sensor geometry"), std::string::npos)
      << no_size;
  // ... unless the caller gives it.
  ReadOptions with_size;
  with_size.geometry = kEvk4;
  EXPECT_EQ(readEventFile(path("nosize.raw"), with_size).events.size(), 1u);

  const std::string bad_size =
      strictError(writeFile("bad.raw", "% format EVT3;height=0;width=1280\n" + data));
  EXPECT_NE(bad_size.find("bad height '0'"), std::string::npos) << bad_size;

  const std::string other = strictError(writeFile("x.txt", "hello\n"));
  EXPECT_NE(other.find("x.txt: not a known event file"), std::string::npos) << other;

  const std::string missing = strictError(path("absent.raw"));
  EXPECT_NE(missing.find("cannot read"), std::string::npos) << missing;
}

TEST_F(BadFiles, UnknownWordType) {
  const W16 words = {timeHigh(1), addrY(3), addrX(4, 1), 0x9ABC, addrX(5, 1), 0xD001};
  const auto file = writeFile("u.raw", kEvt3Header + bytesOf(words));
  const std::string msg = strictError(file);
  EXPECT_NE(msg.find(file.string() + ": byte " + std::to_string(kHeaderBytes + 6) +
                     ": EVT 3.0: unknown word type 0x9 (word 0x9abc)"),
            std::string::npos)
      << msg;
  DecodeStats st;
  const auto out = skipRead(file, st);
  EXPECT_EQ(out.events.size(), 2u);
  EXPECT_EQ(st.invalid_words, 2u);
  // The unchecked path ignores them too, without crashing.
  ReadOptions trusted;
  trusted.validate = false;
  EXPECT_EQ(readEventFile(file, trusted).events, out.events);
}

TEST_F(BadFiles, TimeGoingBackwards) {
  // TIME_HIGH back by 2 (not a wrap): the events under it have no trustworthy time.
  const W16 words = {timeHigh(0x010), timeLow(5),  addrY(3),    addrX(4, 1),     timeHigh(0x00E),
                     timeLow(9),      addrX(5, 1), addrX(6, 1), timeHigh(0x011), addrX(7, 1)};
  const auto file = writeFile("b.raw", kEvt3Header + bytesOf(words));
  const std::string msg = strictError(file);
  EXPECT_NE(msg.find(": byte " + std::to_string(kHeaderBytes + 8) +
                     ": time goes backwards: TIME_HIGH 0x00e after 0x010"),
            std::string::npos)
      << msg;
  DecodeStats st;
  const auto out = skipRead(file, st);
  const std::vector<Event> expected = {{0x10005, 4, 3, 1}, {0x11000, 7, 3, 1}};
  EXPECT_EQ(out.events, expected);
  EXPECT_EQ(st.invalid_words, 2u);   // the TIME_HIGH and its TIME_LOW
  EXPECT_EQ(st.invalid_events, 2u);  // the two events under them

  // TIME_LOW back within one TIME_HIGH.
  const W16 low = {timeHigh(1), timeLow(50), addrY(3), addrX(4, 1), timeLow(40), addrX(5, 1)};
  const std::string low_msg = strictError(writeFile("l.raw", kEvt3Header + bytesOf(low)));
  EXPECT_NE(low_msg.find("time goes backwards: TIME_LOW at t = 4136 us after t = 4146 us"),
            std::string::npos)
      << low_msg;

  // EVT 2.0: an event earlier than the one before it.
  const std::vector<std::uint32_t> w2 = {evt2::timeHighWord(3), evt2::cdWord(1, 1, 1, 9),
                                         evt2::cdWord(1, 2, 2, 8)};
  const auto f2 = writeFile("b2.raw", "% evt 2.0\n% geometry 1280x720\n" + bytesOf(w2));
  const std::string msg2 = strictError(f2);
  EXPECT_NE(msg2.find("byte 38: time goes backwards: event at t = 200 us after t = 201 us"),
            std::string::npos)
      << msg2;
  DecodeStats st2;
  EXPECT_EQ(skipRead(f2, st2).events.size(), 1u);
  EXPECT_EQ(st2.invalid_events, 1u);

  // EVT 2.0: TIME_HIGH back by 2 (not a wrap). Strictly an error at that word; skipping, the
  // events under it are dropped until a TIME_HIGH moves forward again; unchecked, time follows it.
  const std::vector<std::uint32_t> w3 = {evt2::timeHighWord(0x10), evt2::cdWord(1, 1, 1, 5),
                                         evt2::timeHighWord(0x0E), evt2::cdWord(1, 2, 2, 6),
                                         evt2::timeHighWord(0x11), evt2::cdWord(0, 3, 3, 7)};
  const auto f3 = writeFile("h2.raw", "% evt 2.0\n% geometry 1280x720\n" + bytesOf(w3));
  const std::string msg3 = strictError(f3);
  EXPECT_NE(msg3.find("byte 38: time goes backwards: TIME_HIGH 0x000000e after 0x0000010 (behind "
                      "it by less than half the 34-bit range: a step back, not a wrap)"),
            std::string::npos)
      << msg3;
  DecodeStats st3;
  const std::vector<Event> kept = {{(0x10 << 6) | 5, 1, 1, 1}, {(0x11 << 6) | 7, 3, 3, 0}};
  EXPECT_EQ(skipRead(f3, st3).events, kept);
  EXPECT_EQ(st3.invalid_words, 1u);
  EXPECT_EQ(st3.invalid_events, 1u);
  ReadOptions trusted;
  trusted.validate = false;
  const auto all = readEventFile(f3, trusted).events;
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(all[1].t_us, (0x0E << 6) | 6);
}

TEST_F(BadFiles, OneTimeWordJumpingAheadIsUndoneWhenTheNextTwoGoOnFromBeforeIt) {
  // One flipped high bit of a time word moves the time far ahead: the good words after it would
  // all go backwards until the recording caught up. When the next two time words go on from
  // before the jump, the jump is undone: strictly the first of them is refused naming the jump as
  // the likely damage; skipping, only what lies between the damaged word and the second is lost.
  const std::string h2 = "% evt 2.0\n% geometry 1280x720\n";  // 30 bytes
  {
    // EVT 2.0, TIME_HIGH 0x11 with bit 20 flipped (64 us x 2^20 ahead).
    const std::vector<std::uint32_t> w = {
        evt2::timeHighWord(0x10),   evt2::cdWord(1, 1, 1, 5),           evt2::timeHighWord(0x11),
        evt2::cdWord(1, 2, 2, 6),   evt2::timeHighWord(0x11 | 1 << 20), evt2::cdWord(1, 3, 3, 7),
        evt2::triggerWord(1, 2, 7), evt2::timeHighWord(0x12),           evt2::cdWord(0, 4, 4, 9),
        evt2::timeHighWord(0x13),   evt2::cdWord(1, 5, 5, 10),          evt2::timeHighWord(0x14),
        evt2::cdWord(1, 6, 6, 11)};
    const auto file = writeFile("jump2.raw", h2 + bytesOf(w));
    const std::string msg = strictError(file);
    EXPECT_NE(msg.find("jump2.raw: byte 58: time goes backwards: TIME_HIGH 0x0000012 after "
                       "0x0100011"),
              std::string::npos)
        << msg;
    EXPECT_NE(msg.find("(or the TIME_HIGH at byte 46 before it, which jumped the time 67108864 us "
                       "ahead, was damaged)"),
              std::string::npos)
        << msg;
    DecodeStats st;
    const auto out = skipRead(file, st);
    const std::vector<Event> expected = {{(0x10 << 6) | 5, 1, 1, 1},
                                         {(0x11 << 6) | 6, 2, 2, 1},
                                         {(0x13 << 6) | 10, 5, 5, 1},
                                         {(0x14 << 6) | 11, 6, 6, 1}};
    EXPECT_EQ(out.events, expected);
    EXPECT_TRUE(out.triggers.empty());
    EXPECT_EQ(st.damaged_jumps, 1u);
    EXPECT_EQ(st.invalid_words, 2u);   // the damaged TIME_HIGH and the first after it
    EXPECT_EQ(st.invalid_events, 3u);  // the event and trigger under it, the event under 0x12

    // Decoded one word per call, each call delivers its events: nothing is undone, and the
    // events stay in time order (the good ones after the jump are refused, as going backwards).
    Evt2Decoder<Validated> d(kEvk4, DecodeOptions{true, true}, "jump2.raw");
    const auto one_by_one = decodeAll(d, bytesOf(w), 1);
    EXPECT_EQ(d.stats().damaged_jumps, 0u);
    ASSERT_EQ(one_by_one.events.size(), 3u);
    EXPECT_TRUE(std::is_sorted(one_by_one.events.begin(), one_by_one.events.end(),
                               [](const Event& a, const Event& b) { return a.t_us < b.t_us; }));
  }
  {
    // A word damaged backwards right after a real gap (4 ms) goes on from before the gap, but the
    // word after it goes on from the gap's end: nothing is undone, no event gets a wrong time.
    const std::vector<std::uint32_t> w = {evt2::timeHighWord(0x10), evt2::cdWord(1, 1, 1, 5),
                                          evt2::timeHighWord(0x50), evt2::cdWord(1, 2, 2, 6),
                                          evt2::timeHighWord(0x41), evt2::cdWord(1, 3, 3, 7),
                                          evt2::timeHighWord(0x52), evt2::cdWord(1, 4, 4, 8)};
    DecodeStats st;
    const auto out = skipRead(writeFile("gapdmg.raw", h2 + bytesOf(w)), st);
    const std::vector<Event> expected = {
        {(0x10 << 6) | 5, 1, 1, 1}, {(0x50 << 6) | 6, 2, 2, 1}, {(0x52 << 6) | 8, 4, 4, 1}};
    EXPECT_EQ(out.events, expected);
    EXPECT_EQ(st.damaged_jumps, 0u);
    EXPECT_EQ(st.invalid_words, 1u);
    EXPECT_EQ(st.invalid_events, 1u);
  }
  {
    // A jump of 1 ms or less (15 x 64 us) is never undone: the words after it are refused until
    // the time catches up.
    const std::vector<std::uint32_t> w = {evt2::timeHighWord(0x10), evt2::cdWord(1, 1, 1, 5),
                                          evt2::timeHighWord(0x1F), evt2::cdWord(1, 2, 2, 6),
                                          evt2::timeHighWord(0x11), evt2::cdWord(1, 3, 3, 7),
                                          evt2::timeHighWord(0x12), evt2::cdWord(1, 4, 4, 8),
                                          evt2::timeHighWord(0x20), evt2::cdWord(1, 5, 5, 9)};
    DecodeStats st;
    const auto out = skipRead(writeFile("small.raw", h2 + bytesOf(w)), st);
    ASSERT_EQ(out.events.size(), 3u);
    EXPECT_EQ(out.events[2].t_us, (0x20 << 6) | 9);
    EXPECT_EQ(st.damaged_jumps, 0u);
  }
  {
    // EVT 2.1: the same TIME_HIGH handling.
    using namespace evt21;
    const std::vector<std::uint64_t> w = {
        timeHighWord(0x10),           cdWord(1, 8, 1, 5, 0b101), timeHighWord(0x11),
        timeHighWord(0x11 | 1 << 18), cdWord(1, 8, 2, 6, 0b11),  timeHighWord(0x12),
        cdWord(0, 8, 3, 7, 1),        timeHighWord(0x13),        cdWord(0, 8, 4, 2, 1)};
    const auto file = writeFile(
        "jump21.raw", "% evt 2.1\n% format EVT21;height=720;width=1280\n% end\n" + bytesOf(w));
    EXPECT_NE(strictError(file).find("which jumped the time 16777216 us ahead, was damaged)"),
              std::string::npos);
    DecodeStats st;
    const auto out = skipRead(file, st);
    const std::vector<Event> expected = {
        {(0x10 << 6) | 5, 8, 1, 1}, {(0x10 << 6) | 5, 10, 1, 1}, {(0x13 << 6) | 2, 8, 4, 0}};
    EXPECT_EQ(out.events, expected);
    EXPECT_EQ(st.damaged_jumps, 1u);
    EXPECT_EQ(st.invalid_events, 3u);
  }
  {
    // EVT 3.0, TIME_HIGH 0x011 with bit 8 flipped (4096 us x 256 ahead); its TIME_LOW goes too.
    const W16 w = {timeHigh(0x010), timeLow(5),      addrY(3),    addrX(4, 1),     timeHigh(0x011),
                   addrX(5, 1),     timeHigh(0x111), timeLow(7),  addrX(6, 1),     timeHigh(0x012),
                   addrX(7, 1),     timeHigh(0x013), addrX(8, 1), timeHigh(0x014), addrX(9, 1)};
    const auto file = writeFile("jump3.raw", kEvt3Header + bytesOf(w));
    const std::string msg = strictError(file);
    EXPECT_NE(msg.find(fmt::format("jump3.raw: byte {}: time goes backwards: TIME_HIGH 0x012 after "
                                   "0x111",
                                   kHeaderBytes + 18)),
              std::string::npos)
        << msg;
    EXPECT_NE(msg.find(fmt::format("(or the TIME_HIGH at byte {} before it, which jumped the time "
                                   "1048576 us ahead, was damaged)",
                                   kHeaderBytes + 12)),
              std::string::npos)
        << msg;
    DecodeStats st;
    const auto out = skipRead(file, st);
    const std::vector<Event> expected = {
        {0x10005, 4, 3, 1}, {0x11000, 5, 3, 1}, {0x13000, 8, 3, 1}, {0x14000, 9, 3, 1}};
    EXPECT_EQ(out.events, expected);
    EXPECT_EQ(st.damaged_jumps, 1u);
    EXPECT_EQ(st.invalid_words, 2u);
    EXPECT_EQ(st.invalid_events, 2u);
  }
  {
    // EVT 3.0: the words after the damage repeat the TIME_HIGH before it: the time goes on from
    // where it was (0x10800), not from that TIME_HIGH's start, so no event goes back in time.
    const W16 w = {timeHigh(0x010), timeLow(0x800), addrY(3),        addrX(4, 1),
                   timeHigh(0x110), addrX(5, 1),    timeHigh(0x010), addrX(6, 1),
                   timeHigh(0x010), addrX(7, 1),    timeLow(0x700),  addrX(8, 1),
                   timeLow(0x900),  addrX(9, 1)};
    DecodeStats st;
    const auto out = skipRead(writeFile("repeat3.raw", kEvt3Header + bytesOf(w)), st);
    const std::vector<Event> expected = {
        {0x10800, 4, 3, 1}, {0x10800, 7, 3, 1}, {0x10900, 9, 3, 1}};
    EXPECT_EQ(out.events, expected);
    EXPECT_EQ(st.damaged_jumps, 1u);
  }
  {
    // DAT: one record's time with bit 24 flipped; its event and the next one are dropped.
    const std::string header =
        "% Date 2020-01-01 00:00:00\n% Version 2\n% Width 640\n% Height 480\n";
    const auto file =
        writeFile("jump.dat", test_support::datFile(header, {{100, dat::cdData(1, 1, 1)},
                                                             {110 | 1u << 24, dat::cdData(2, 2, 1)},
                                                             {120, dat::cdData(3, 3, 0)},
                                                             {130, dat::cdData(4, 4, 1)},
                                                             {140, dat::cdData(5, 5, 1)}}));
    const std::string msg = strictError(file);
    EXPECT_NE(msg.find("time goes backwards: event at t = 120 us after t = 16777326 us"),
              std::string::npos)
        << msg;
    EXPECT_NE(msg.find("which jumped the time 16777226 us ahead, was damaged)"), std::string::npos)
        << msg;
    DecodeStats st;
    const auto out = skipRead(file, st);
    const std::vector<Event> expected = {{100, 1, 1, 1}, {130, 4, 4, 1}, {140, 5, 5, 1}};
    EXPECT_EQ(out.events, expected);
    EXPECT_EQ(st.damaged_jumps, 1u);
    EXPECT_EQ(st.invalid_words, 0u);
    EXPECT_EQ(st.invalid_events, 2u);
    // A step back after a 32-bit wrap, then on: the wrap itself is no damage.
    DecodeStats sw;
    const auto wrapped = skipRead(
        writeFile("wrap.dat", test_support::datFile(header, {{0xFFFFFF00u, dat::cdData(1, 1, 1)},
                                                             {0x1000, dat::cdData(2, 2, 1)},
                                                             {0xFFFFFF10u, dat::cdData(3, 3, 1)},
                                                             {0x1010, dat::cdData(4, 4, 1)}})),
        sw);
    ASSERT_EQ(wrapped.events.size(), 3u);
    EXPECT_EQ(wrapped.events[2].t_us, (TimeUs{1} << 32) + 0x1010);
    EXPECT_EQ(sw.damaged_jumps, 0u);
  }
  {
    // A real gap (2 s without events) followed by words going on from it stays.
    const std::vector<std::uint32_t> w = {
        evt2::timeHighWord(0x10),         evt2::cdWord(1, 1, 1, 5),
        evt2::timeHighWord(0x10 + 31250), evt2::cdWord(1, 2, 2, 6),
        evt2::timeHighWord(0x11 + 31250), evt2::cdWord(1, 3, 3, 7)};
    const auto out = readEventFile(writeFile("gap2.raw", h2 + bytesOf(w)));
    EXPECT_EQ(out.events.size(), 3u);
    EXPECT_EQ(out.events[2].t_us, ((0x11 + 31250) << 6) | 7);
  }
}

TEST_F(BadFiles, CoordinatesOutsideTheSensor) {
  const W16 words = {timeHigh(1), addrY(719), addrX(1279, 1),     addrX(1280, 1), addrY(720),
                     addrX(0, 0), addrY(5),   vectBaseX(1270, 0), vect12(0xFFF),  addrX(3, 0)};
  const auto file = writeFile("o.raw", kEvt3Header + bytesOf(words));
  const std::string msg = strictError(file);
  EXPECT_NE(msg.find("byte " + std::to_string(kHeaderBytes + 6) +
                     ": event at (x 1280, y 719) outside the 1280x720 sensor"),
            std::string::npos)
      << msg;
  DecodeStats st;
  const auto out = skipRead(file, st);
  // Kept: (1279, 719), the vector's x 1270..1279 on row 5, and (3, 5).
  EXPECT_EQ(out.events.size(), 1u + 10u + 1u);
  EXPECT_EQ(st.invalid_events, 1u + 1u + 2u);
  for (const auto& e : out.events) EXPECT_TRUE(kEvk4.contains(e.x, e.y));
}

TEST_F(BadFiles, GrammarErrorsAndEventsBeforeTime) {
  const W16 words = {addrX(1, 1),               // before any time: dropped by design, counted
                     timeHigh(1), addrX(2, 1),  // no ADDR_Y yet: grammar error
                     vect12(0x1),               // no VECT_BASE_X: grammar error
                     addrY(2),    addrX(3, 0)};
  const auto file = writeFile("g.raw", kEvt3Header + bytesOf(words));
  const std::string msg = strictError(file);
  EXPECT_NE(msg.find("ADDR_X word 0x2802 before any ADDR_Y"), std::string::npos) << msg;
  DecodeStats st;
  const auto out = skipRead(file, st);
  ASSERT_EQ(out.events.size(), 1u);
  EXPECT_EQ(out.events[0], (Event{4096, 3, 2, 0}));
  EXPECT_EQ(st.before_first_time, 1u);
  EXPECT_EQ(st.invalid_words, 2u);
}

TEST_F(BadFiles, ConvertFailsCleanlyOrCountsSkips) {
  const W16 words = {timeHigh(1), addrY(3), addrX(4, 1), 0x9ABC, addrX(5, 1)};
  const auto in = writeFile("in.raw", kEvt3Header + bytesOf(words));
  const auto out = path("out.hdf5");
  const std::string msg = errorOf([&] { convertEventFile(in, out, EventFormat::Hdf5); });
  EXPECT_NE(msg.find("unknown word type"), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(out.string() + ".part"));

  const auto s = convertEventFile(in, out, EventFormat::Hdf5, skipping());
  EXPECT_EQ(s.stats.invalid_words, 1u);
  EXPECT_EQ(s.events_written, 2u);
  EXPECT_EQ(readEventFile(out).events.size(), 2u);

  EXPECT_NE(errorOf([&] { convertEventFile(in, in, EventFormat::Evt3); }).find("same file"),
            std::string::npos);
}

/// Whether a decoded chunk is sane: every event on the sensor, times never going back.
void expectSane(const EventChunk& c, SensorGeometry g, const std::string& what) {
  for (std::size_t i = 0; i < c.events.size(); ++i) {
    const Event& e = c.events[i];
    ASSERT_LT(e.x, g.width_px) << what;
    ASSERT_LT(e.y, g.height_px) << what;
    if (i > 0) {
      ASSERT_GE(e.t_us, c.events[i - 1].t_us) << what;
    }
  }
  for (std::size_t i = 1; i < c.triggers.size(); ++i) {
    ASSERT_GE(c.triggers[i].t_us, c.triggers[i - 1].t_us) << what;
  }
}

// Files damaged at random (bytes overwritten, runs zeroed, cut short, the header touched), in
// both formats written: reading one either throws an Error or gives events on the sensor in
// time order, strictly and skipping; never a crash or another exception. (A damaged coordinate
// that stays on the sensor is a valid word: neither format carries a checksum to tell.)
TEST_F(BadFiles, RandomlyDamagedFilesGiveAnErrorOrSaneEvents) {
  const auto events = randomEvents(3000, 1'000'000, 40'000, kEvk4, 21);
  const auto triggers = triggerEdges(1'000'000, 1'040'000, 5000, 0);
  for (const std::string ext : {".raw", ".hdf5"}) {
    const fs::path good = path("good" + ext);
    {
      auto w = createEventWriter(good, writerFormatFor(good), kEvk4);
      w->write(events, triggers);
      w->close();
    }
    std::string bytes;
    {
      std::ifstream in(good, std::ios::binary);
      bytes.assign(std::istreambuf_iterator<char>(in), {});
    }
    const std::size_t header = ext == ".raw" ? bytes.find("% end\n") + 6 : 0;
    ASSERT_LT(header, bytes.size());
    std::mt19937_64 rng(7);
    const auto below = [&](std::size_t n) {
      return std::size_t(rng() % std::max<std::size_t>(1, n));
    };
    int errors = 0, read = 0;
    for (int k = 0; k < 60; ++k) {
      std::string b = bytes;
      const int kind = k % 4;
      if (kind == 0) {
        for (int i = 0, n = 1 + int(below(16)); i < n; ++i)
          b[header + below(b.size() - header)] = char(rng());
      } else if (kind == 1) {
        const std::size_t at = header + below(b.size() - header);
        b.replace(at, std::min<std::size_t>(1 + below(512), b.size() - at), 1 + below(512), '\0');
      } else if (kind == 2) {
        b.resize(below(b.size()));
      } else {
        b[below(std::max<std::size_t>(header, 64))] = char(rng());
      }
      const fs::path bad = writeFile("bad" + ext, b);
      const std::string what = ext + " damage " + std::to_string(k);
      for (const bool skip : {false, true}) {
        ReadOptions o;
        o.skip_invalid = skip;
        try {
          const EventChunk c = readEventFile(bad, o);
          expectSane(c, kEvk4, what);
          ++read;
        } catch (const Error&) {
          ++errors;
        } catch (const std::exception& e) {
          ADD_FAILURE() << what << ": not an Error: " << e.what();
        }
        EXPECT_EQ(openHdf5Objects(), 0) << what << ": an HDF5 handle stayed open";
      }
    }
    // Both outcomes occur: the damage is found, and skipping reads past some of it.
    EXPECT_GT(errors, 0) << ext;
    EXPECT_GT(read, 0) << ext;
  }
}

}  // namespace
}  // namespace rallies::io::test
