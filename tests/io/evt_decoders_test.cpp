// Decoding hand-built word sequences: EVT 3.0 (state, vectors, wraps, triggers, padding),
// EVT 2.0, EVT 2.1 in both byte orders, and DAT; the checked and unchecked paths agree.
#include <gtest/gtest.h>

#include "event_test_util.hpp"
#include "rallies/io/dat.hpp"
#include "rallies/io/event_file.hpp"
#include "rallies/io/evt2.hpp"
#include "rallies/io/evt21.hpp"
#include "rallies/io/evt3.hpp"
#include "rallies/test_support/dat_file.hpp"

namespace rallies::io::test {
namespace {

using W16 = std::vector<std::uint16_t>;

constexpr TimeUs kWrap24 = TimeUs{1} << 24;

template <template <class> class Decoder, class... Args>
EventChunk decodeBoth(const std::string& bytes, DecodeStats* stats, Args... args) {
  // GIVEN one stream, WHEN decoded checked (all at once and word by word) and unchecked,
  // THEN all three give the same events.
  Decoder<Validated> v(kEvk4, {}, "test", args...);
  const EventChunk a = decodeAll(v, bytes);
  Decoder<Validated> v1(kEvk4, {}, "test", args...);
  const EventChunk b = decodeAll(v1, bytes, 1);
  Decoder<Trusted> t(kEvk4, {}, "test", args...);
  const EventChunk c = decodeAll(t, bytes);
  EXPECT_EQ(a.events, b.events);
  EXPECT_EQ(a.triggers, b.triggers);
  EXPECT_EQ(a.events, c.events);
  EXPECT_EQ(a.triggers, c.triggers);
  if (stats != nullptr) *stats = v.stats();
  return a;
}

TEST(Evt3Decoder, StateWordsVectorsTriggersAndPadding) {
  using namespace evt3;
  const TimeUs t1 = 0x1234, t2 = 0x1300;
  const W16 words = {timeHigh(0x001), timeLow(0x234), addrY(5), addrX(10, 1),
                     // A full vector: VECT_BASE_X, VECT_12, VECT_12, VECT_8.
                     vectBaseX(100, 0), vect12(0b101), vect12(0x800), vect8(0x81), extTrigger(1, 3),
                     // OTHERS with its CONTINUED words, and padding: skipped.
                     word(kOthers, 0x123), word(kContinued12, 0xFFF), word(kContinued4, 0x00F),
                     0xFFFF, timeLow(0x300), addrX(11, 0),
                     // Lone vector words continue from the last base.
                     vectBaseX(200, 1), vect8(0x03), vect12(0x001)};
  DecodeStats st;
  const EventChunk out = decodeBoth<Evt3Decoder>(bytesOf(words), &st);
  const std::vector<Event> expected = {
      {t1, 10, 5, 1},  {t1, 100, 5, 0}, {t1, 102, 5, 0}, {t1, 123, 5, 0}, {t1, 124, 5, 0},
      {t1, 131, 5, 0}, {t2, 11, 5, 0},  {t2, 200, 5, 1}, {t2, 201, 5, 1}, {t2, 208, 5, 1}};
  EXPECT_EQ(out.events, expected);
  ASSERT_EQ(out.triggers.size(), 1u);
  EXPECT_EQ(out.triggers[0], (TriggerEvent{t1, 1, 3}));
  EXPECT_EQ(st.events, expected.size());
  EXPECT_EQ(st.triggers, 1u);
  EXPECT_EQ(st.ignored_words, 4u);
  EXPECT_EQ(st.words, words.size());
  EXPECT_EQ(st.skipped(), 0u);
}

TEST(Evt3Decoder, TimeHighWrapsGiveMonotonicTimes) {
  using namespace evt3;
  const W16 words = {timeHigh(0xFFE), timeLow(0xFFF),  addrY(1),        addrX(1, 1),
                     timeHigh(0xFFF), timeLow(0xFFF),  addrX(2, 1),     timeHigh(0x000),
                     timeLow(0x001),  addrX(3, 1),     timeHigh(0x7FF), addrX(4, 0),
                     timeHigh(0xFFE), timeHigh(0x001), timeLow(0x002),  addrX(5, 0)};
  const EventChunk out = decodeBoth<Evt3Decoder>(bytesOf(words), nullptr);
  ASSERT_EQ(out.events.size(), 5u);
  EXPECT_EQ(out.events[0].t_us, 0xFFEFFF);
  EXPECT_EQ(out.events[1].t_us, 0xFFFFFF);
  EXPECT_EQ(out.events[2].t_us, kWrap24 + 1);
  EXPECT_EQ(out.events[3].t_us, kWrap24 + (0x7FF << 12));
  EXPECT_EQ(out.events[4].t_us, 2 * kWrap24 + (1 << 12) + 2);
}

TEST(Evt3Decoder, EventsBeforeTheFirstTimeHighAreDroppedAndCounted) {
  using namespace evt3;
  const W16 words = {addrY(7),         addrX(1, 1),   vectBaseX(10, 0), vect12(0b111),
                     extTrigger(0, 1), timeLow(0x10), timeHigh(0x002),  addrX(2, 0)};
  DecodeStats st;
  const EventChunk out = decodeBoth<Evt3Decoder>(bytesOf(words), &st);
  ASSERT_EQ(out.events.size(), 1u);
  // The row set before the first TIME_HIGH still holds.
  EXPECT_EQ(out.events[0], (Event{0x2000, 2, 7, 0}));
  EXPECT_TRUE(out.triggers.empty());
  EXPECT_EQ(st.before_first_time, 5u);
  EXPECT_EQ(st.skipped(), 0u);
}

TEST(Evt3Decoder, TimeBaseFromTheHeaderIsAdded) {
  using namespace evt3;
  const W16 words = {timeHigh(0x001), timeLow(0x002), addrY(0), addrX(0, 0)};
  Evt3Decoder<Validated> d(kEvk4, {}, "test", 5 * kWrap24);
  const EventChunk out = decodeAll(d, bytesOf(words));
  ASSERT_EQ(out.events.size(), 1u);
  EXPECT_EQ(out.events[0].t_us, 5 * kWrap24 + 0x1002);
}

TEST(Evt2Decoder, EventsTriggersAndThe34BitWrap) {
  using namespace evt2;
  const std::uint64_t th_max = 0x0FFFFFFF;
  const TimeUs th0 = TimeUs(th_max) - 5;
  const std::vector<std::uint32_t> words = {cdWord(1, 3, 4, 0),  // before any TIME_HIGH: dropped
                                            timeHighWord(std::uint64_t(th0)),
                                            cdWord(1, 3, 4, 5),
                                            cdWord(0, 1279, 719, 63),
                                            triggerWord(1, 17, 63),
                                            (kOthers << 28) | 5u,
                                            (kImu << 28),
                                            0xFFFFFFFFu,  // skipped by design
                                            timeHighWord(th_max),
                                            cdWord(1, 0, 0, 63),
                                            timeHighWord(0),
                                            cdWord(0, 1, 1, 0)};
  DecodeStats st;
  const EventChunk out = decodeBoth<Evt2Decoder>(bytesOf(words), &st);
  const std::vector<Event> expected = {{th0 * 64 + 5, 3, 4, 1},
                                       {th0 * 64 + 63, 1279, 719, 0},
                                       {TimeUs((th_max << 6) | 63), 0, 0, 1},
                                       {TimeUs{1} << 34, 1, 1, 0}};
  EXPECT_EQ(out.events, expected);
  ASSERT_EQ(out.triggers.size(), 1u);
  EXPECT_EQ(out.triggers[0], (TriggerEvent{th0 * 64 + 63, 1, 17}));
  EXPECT_EQ(st.before_first_time, 1u);
  EXPECT_EQ(st.ignored_words, 3u);
}

std::string evt21Bytes(const std::vector<std::uint64_t>& logical, bool legacy) {
  std::vector<std::uint32_t> halves;
  for (const auto w : logical) {
    const auto f = evt21::toFile(w, legacy);
    halves.push_back(f.first);
    halves.push_back(f.second);
  }
  return bytesOf(halves);
}

TEST(Evt21Decoder, VectorWordsInBothByteOrders) {
  using namespace evt21;
  const std::vector<std::uint64_t> words = {timeHighWord(10),
                                            cdWord(1, 32, 7, 3, 0x80000001u),
                                            triggerWord(0, 2, 4),
                                            cdWord(0, 0, 8, 5, 0x6u),
                                            kOthers << 60,
                                            timeHighWord(11),
                                            cdWord(1, 1248, 719, 0, 0xFFFFFFFFu)};
  const std::vector<Event> head = {
      {643, 32, 7, 1}, {643, 63, 7, 1}, {645, 1, 8, 0}, {645, 2, 8, 0}};
  for (const bool legacy : {false, true}) {
    SCOPED_TRACE(legacy ? "legacy" : "normal");
    DecodeStats st;
    const EventChunk out = decodeBoth<Evt21Decoder>(evt21Bytes(words, legacy), &st, legacy);
    ASSERT_EQ(out.events.size(), 4u + 32u);
    EXPECT_EQ(std::vector<Event>(out.events.begin(), out.events.begin() + 4), head);
    EXPECT_EQ(out.events.back(), (Event{704, 1279, 719, 1}));
    ASSERT_EQ(out.triggers.size(), 1u);
    EXPECT_EQ(out.triggers[0], (TriggerEvent{644, 0, 2}));
    EXPECT_EQ(st.ignored_words, 1u);
  }
}

TEST(Evt21Decoder, TheWrongByteOrderIsNoticed) {
  // GIVEN legacy-ordered words, WHEN decoded as normal ones, THEN the checked path refuses them
  // (the mask half is read as the type), rather than returning wrong events.
  using namespace evt21;
  const std::vector<std::uint64_t> words = {timeHighWord(10), cdWord(1, 32, 7, 3, 0x90000001u)};
  Evt21Decoder<Validated> d(kEvk4, {}, "cam.raw", false);
  const std::string msg = errorOf([&] { decodeAll(d, evt21Bytes(words, true)); });
  EXPECT_NE(msg.find("cam.raw: byte "), std::string::npos) << msg;
  EXPECT_NE(msg.find("unknown word type"), std::string::npos) << msg;
}

TEST_F(EventFiles, Evt21HeaderSelectsTheByteOrder) {
  using namespace evt21;
  const std::vector<std::uint64_t> words = {timeHighWord(1), cdWord(1, 100, 200, 1, 0x3u)};
  const std::string normal = "% evt 2.1\n% format EVT21;height=720;width=1280\n% end\n";
  const std::string legacy =
      "% format EVT21;height=720;width=1280;endianness=legacy\n% geometry 1280x720\n";
  const auto a = readEventFile(writeFile("n.raw", normal + evt21Bytes(words, false)));
  const auto b = readEventFile(writeFile("l.raw", legacy + evt21Bytes(words, true)));
  const std::vector<Event> expected = {{65, 100, 200, 1}, {65, 101, 200, 1}};
  EXPECT_EQ(a.events, expected);
  EXPECT_EQ(b.events, expected);
  EXPECT_TRUE(openEventFile(path("l.raw"))->info().legacy_byte_order);
  EXPECT_FALSE(openEventFile(path("n.raw"))->info().legacy_byte_order);
}

// A header without the byte order: the data tell it. Sparse masks (no bit above 27) are the hard
// case: in the wrong order every word reads as a CD word whose "mask" is the other half.
TEST_F(EventFiles, Evt21ByteOrderFromTheDataWhenTheHeaderDoesNotSay) {
  using namespace evt21;
  std::vector<std::uint64_t> words;
  std::vector<Event> expected;
  for (TimeUs t = 0; t < 3000; t += 16) {
    if (t % 64 == 0) words.push_back(timeHighWord(std::uint64_t(t) >> 6));
    const auto bit = unsigned(t / 16 % 28);
    const unsigned x = 200 + unsigned(t % 300), y = 100 + unsigned(t % 50);
    words.push_back(cdWord(1, x, y, unsigned(t % 64), std::uint32_t{1} << bit));
    expected.push_back({t, std::uint16_t(x + bit), std::uint16_t(y), 1});
  }
  const std::string header = "% evt 2.1\n% format EVT21;height=720;width=1280\n% end\n";
  for (const bool legacy : {false, true}) {
    const auto file = writeFile(legacy ? "l.raw" : "n.raw", header + evt21Bytes(words, legacy));
    const auto info = openEventFile(file)->info();
    EXPECT_EQ(info.legacy_byte_order, legacy);
    EXPECT_TRUE(info.byte_order_from_data);
    EXPECT_EQ(readEventFile(file).events, expected) << legacy;
    // Asked for, the order is taken as given.
    ReadOptions forced;
    forced.evt21_legacy = legacy;
    EXPECT_FALSE(openEventFile(file, forced)->info().byte_order_from_data);
  }
  // Two words do not tell: the normal order.
  const auto few = writeFile("few.raw", header + evt21Bytes({timeHighWord(1), words[1]}, true));
  EXPECT_FALSE(openEventFile(few)->info().legacy_byte_order);
}

// Events of the last pixel of a 32-pixel group (mask bit 31): in the wrong order each reads as
// a TIME_HIGH word of value 0, a chain that does not move; the real chain does.
TEST(Evt21ByteOrder, ConstantTimeHighLookalikesDoNotOutvoteTheRealChain) {
  using namespace evt21;
  std::vector<std::uint64_t> words;
  for (std::uint64_t th = 1; th <= 40; ++th) {
    words.push_back(timeHighWord(th));
    for (unsigned k = 0; k < 6; ++k) words.push_back(cdWord(1, 32 * k, 7, k, 0x80000000u));
  }
  for (const bool legacy : {false, true}) {
    const std::string bytes = evt21Bytes(words, legacy);
    const auto guess = guessLegacyByteOrder(std::as_bytes(std::span(bytes.data(), bytes.size())));
    ASSERT_TRUE(guess.has_value()) << legacy;
    EXPECT_EQ(*guess, legacy);
  }
}

std::string datFile(const std::vector<std::pair<std::uint32_t, std::uint32_t>>& records) {
  return test_support::datFile(
      "% Date 2020-01-01 00:00:00\n% Version 2\n% Width 640\n% Height 480\n", records);
}

TEST_F(EventFiles, DatSensorBeyond2048PixelsIsAnError) {
  std::string text = datFile({{5, dat::cdData(1, 2, 1)}});
  text.replace(text.find("Width 640"), 9, "Width 20000");
  const auto file = writeFile("wide.dat", text);
  const std::string msg = errorOf([&] { (void)openEventFile(file); });
  EXPECT_NE(msg.find("wide.dat: header: Width 20000 x Height 480 (expected 1 to 2048"),
            std::string::npos)
      << msg;
}

TEST_F(EventFiles, DatCdRecordsAndThe32BitWrap) {
  const auto file = writeFile("a.dat", datFile({{5, dat::cdData(1, 2, 1)},
                                                {0x70000000u, dat::cdData(639, 479, 0)},
                                                {0xE0000000u, dat::cdData(0, 0, 0)},
                                                {3, dat::cdData(10, 20, 1)}}));
  EXPECT_EQ(detectEventFormat(file), EventFormat::Dat);
  const auto reader = openEventFile(file);
  EXPECT_EQ(reader->info().geometry, (SensorGeometry{640, 480}));
  // Each step is forward by less than half the 32-bit range; the last one wraps.
  const auto out = readEventFile(file);
  const std::vector<Event> expected = {{5, 1, 2, 1},
                                       {0x70000000, 639, 479, 0},
                                       {0xE0000000, 0, 0, 0},
                                       {(TimeUs{1} << 32) + 3, 10, 20, 1}};
  EXPECT_EQ(out.events, expected);
  // A step back after the wrap names the time it would have had, not its raw 32-bit value.
  const auto back = writeFile("b.dat", datFile({{0xFFFFFF00u, dat::cdData(1, 2, 1)},
                                                {100, dat::cdData(1, 2, 1)},
                                                {50, dat::cdData(1, 2, 1)}}));
  const std::string msg = errorOf([&] { (void)readEventFile(back); });
  EXPECT_NE(msg.find("time goes backwards: event at t = 4294967346 us after t = 4294967396 us"),
            std::string::npos)
      << msg;
  // The same 32-bit time could be a forward jump of 2^32 - 50 us: the message says so.
  EXPECT_NE(msg.find("its 32-bit time 50 us could also be 71.6 min ahead, more than the 35.8 min "
                     "a DAT file can step at once"),
            std::string::npos)
      << msg;
}

TEST_F(EventFiles, SmallBuffersGiveTheSameEvents) {
  // GIVEN an EVT 3.0 file, WHEN read with buffers of 64 bytes and of 1 MiB, THEN the events are
  // the same (the decoder state carries over between buffers).
  using namespace evt3;
  W16 words = {timeHigh(0), timeLow(1)};
  for (unsigned i = 0; i < 2000; ++i) {
    words.push_back(addrY(i % 720));
    words.push_back(vectBaseX(i % 1200, i & 1));
    words.push_back(vect12(i & 0xFFF));
    words.push_back(vect12(~i & 0xFFF));
    words.push_back(vect8(i & 0xFF));
    words.push_back(timeLow(2 + i));
  }
  const auto file = writeFile("v.raw", kEvt3Header + bytesOf(words));
  ReadOptions small;
  small.buffer_bytes = 64;
  const auto a = readEventFile(file);
  const auto b = readEventFile(file, small);
  EXPECT_GT(a.events.size(), 30000u);
  EXPECT_EQ(a.events, b.events);
}

}  // namespace
}  // namespace rallies::io::test
