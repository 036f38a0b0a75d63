// The EVT 3.0 writer: exact round trips (vectors, 2^24 us wraps, long gaps, a time base),
// triggers in time order, and refusal of unsorted or off-sensor input.
#include <gtest/gtest.h>

#include "event_test_util.hpp"
#include "rallies/io/event_file.hpp"
#include "rallies/io/evt2_writer.hpp"
#include "rallies/io/evt3.hpp"
#include "rallies/io/raw_header.hpp"

namespace rallies::io::test {
namespace {

constexpr TimeUs kWrap24 = TimeUs{1} << 24;

/// The data words of an EVT 3.0 file we wrote.
std::vector<std::uint16_t> dataWords(const fs::path& file) {
  const RawHeader h = readRawHeader(file);
  std::ifstream in(file, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<std::uint16_t> w((bytes.size() - h.size_bytes) / 2);
  std::memcpy(w.data(), bytes.data() + h.size_bytes, w.size() * 2);
  return w;
}

std::size_t countType(const std::vector<std::uint16_t>& words, std::uint16_t type) {
  return std::size_t(std::count_if(words.begin(), words.end(),
                                   [&](std::uint16_t w) { return (w >> 12) == type; }));
}

TEST_F(EventFiles, Evt3RoundTripIsExactAcrossWraps) {
  // GIVEN random events with dense rows over 2.5 wraps of the 24-bit time, and triggers,
  const auto events = randomEvents(150000, 1000, 5 * kWrap24 / 2, kEvk4, 7);
  const auto triggers = triggerEdges(0, events.back().t_us + 10, 5000, 3);
  const auto file = path("r.raw");
  {
    Evt3Writer w(file, kEvk4, {{"serial_number", "00ab"}, {"format", "ignored"}});
    // WHEN written in uneven pieces (triggers queued ahead of the events),
    w.writeTriggers(triggers);
    std::size_t i = 0;
    for (std::size_t step = 1; i < events.size(); step = step * 3 + 1) {
      const std::size_t n = std::min(step, events.size() - i);
      w.write(std::span(events).subspan(i, n));
      i += n;
    }
    w.close();
    EXPECT_EQ(w.eventsWritten(), events.size());
    EXPECT_EQ(w.triggersWritten(), triggers.size());
  }
  // THEN reading gives exactly the same events and triggers,
  DecodeStats st;
  const auto back = readEventFile(file, {}, &st);
  EXPECT_EQ(back.events, events);
  EXPECT_EQ(back.triggers, triggers);
  EXPECT_EQ(st.skipped(), 0u);
  EXPECT_EQ(st.before_first_time, 0u);
  // dense runs became full VECT_BASE_X + 12 + 12 + 8 vectors,
  const auto words = dataWords(file);
  const std::size_t bases = countType(words, evt3::kVectBaseX);
  EXPECT_GT(bases, 1000u);
  EXPECT_EQ(countType(words, evt3::kVect12), 2 * bases);
  EXPECT_EQ(countType(words, evt3::kVect8), bases);
  {
    // Without vectors the same stream takes more words.
    Evt3Writer singles(path("s.raw"), kEvk4, {}, Evt3WriterOptions{1 << 30});
    singles.write(events);
    singles.close();
    EXPECT_LT(words.size(), dataWords(path("s.raw")).size());
    EXPECT_EQ(readEventFile(path("s.raw")).events, events);
  }
  // and the header is an EVK4-like one carrying the camera keys.
  const RawHeader h = readRawHeader(file);
  ASSERT_NE(h.find("format"), nullptr);
  EXPECT_EQ(*h.find("format"), "EVT3;height=720;width=1280");
  EXPECT_EQ(*h.find("evt"), "3.0");
  EXPECT_EQ(*h.find("geometry"), "1280x720");
  EXPECT_EQ(*h.find("serial_number"), "00ab");
  EXPECT_EQ(h.find("time_base_us"), nullptr);
  EXPECT_TRUE(h.has_end);
}

TEST_F(EventFiles, Evt3LongGapsAndLateStartsKeepAbsoluteTimes) {
  // Gaps longer than half the 24-bit range, and a first time beyond 2^24 us.
  const TimeUs t0 = 3 * kWrap24 + 12345;
  const std::vector<Event> events = {{t0, 1, 2, 1},
                                     {t0 + 10'000'000, 3, 4, 0},
                                     {t0 + 60'000'000, 5, 6, 1},
                                     {t0 + 60'000'001, 1279, 719, 0}};
  const std::vector<TriggerEvent> triggers = {{t0 + 70'000'000, 1, 0}};
  const auto file = path("g.raw");
  Evt3Writer w(file, kEvk4);
  w.write(events);
  w.writeTriggers(triggers);
  w.close();
  const auto back = readEventFile(file);
  EXPECT_EQ(back.events, events);
  EXPECT_EQ(back.triggers, triggers);
  const RawHeader h = readRawHeader(file);
  ASSERT_NE(h.find("time_base_us"), nullptr);
  EXPECT_EQ(*h.find("time_base_us"), std::to_string(3 * kWrap24));
}

TEST_F(EventFiles, Evt3VectorThresholdAndWordOrder) {
  // 5 neighbours at one time become one vector; 4 stay single ADDR_X words.
  const std::vector<Event> five = {
      {100, 10, 3, 1}, {100, 11, 3, 1}, {100, 13, 3, 1}, {100, 20, 3, 1}, {100, 41, 3, 1}};
  const std::vector<Event> four(five.begin(), five.begin() + 4);
  for (const auto& events : {five, four}) {
    const auto file = path("t.raw");
    Evt3Writer w(file, kEvk4);
    w.write(events);
    w.close();
    const auto words = dataWords(file);
    using namespace evt3;
    if (events.size() == 5) {
      const std::vector<std::uint16_t> expected = {timeHigh(0),      timeLow(100),  addrY(3),
                                                   vectBaseX(10, 1), vect12(0x40B), vect12(0x000),
                                                   vect8(0x80)};
      EXPECT_EQ(words, expected);
    } else {
      EXPECT_EQ(countType(words, kAddrX), 4u);
    }
    EXPECT_EQ(readEventFile(file).events, events);
  }
}

TEST_F(EventFiles, Evt3WriterRefusesBadInput) {
  const auto file = path("bad.raw");
  {
    Evt3Writer w(file, kEvk4);
    w.write(std::vector<Event>{{10, 1, 1, 1}});
    const std::string msg = errorOf([&] { w.write(std::vector<Event>{{9, 1, 1, 1}}); });
    EXPECT_NE(msg.find("out of time order"), std::string::npos) << msg;
    EXPECT_NE(msg.find("bad.raw"), std::string::npos) << msg;
  }
  {
    Evt3Writer w(file, kEvk4);
    const std::string msg = errorOf([&] { w.write(std::vector<Event>{{10, 1280, 1, 1}}); });
    EXPECT_NE(msg.find("1280x720"), std::string::npos) << msg;
  }
  {
    Evt3Writer w(file, kEvk4);
    w.write(std::vector<Event>{{100, 1, 1, 1}});
    const std::string msg = errorOf([&] {
      w.writeTriggers(std::vector<TriggerEvent>{{50, 1, 0}});
    });
    EXPECT_NE(msg.find("out of time order"), std::string::npos) << msg;
    const std::string id = errorOf([&] {
      w.writeTriggers(std::vector<TriggerEvent>{{200, 1, 16}});
    });
    EXPECT_NE(id.find("id 0 to 15"), std::string::npos) << id;
  }
  {
    // A gap of more than a day, a damaged time (2^62 us would be terabytes of time words), is
    // refused in both RAW writers, for events and for triggers; a day is written.
    Evt3Writer w(file, kEvk4);
    Evt2Writer w2(path("bad2.raw"), kEvk4);
    const std::vector<Event> first{{100, 1, 1, 1}}, day{{100 + 86'400'000'000, 1, 1, 1}};
    w.write(first);
    w2.write(first);
    EXPECT_NO_THROW(w.write(day));
    for (const std::string& msg :
         {errorOf([&] {
            w.write(std::vector<Event>{{TimeUs{1} << 62, 1, 1, 1}});
          }),
          errorOf([&] {
            w2.write(std::vector<Event>{{200 + 86'400'000'000, 1, 1, 1}});
          }),
          errorOf([&] {
            w2.writeTriggers(std::vector<TriggerEvent>{{200 + 86'400'000'000, 1, 0}});
          })}) {
      EXPECT_NE(msg.find("h after the last event or trigger"), std::string::npos) << msg;
      EXPECT_NE(msg.find("a damaged time in the input?"), std::string::npos) << msg;
    }
  }
  EXPECT_NE(errorOf([] { Evt3Writer w("/nonexistent/dir/x.raw", kEvk4); }).find("cannot write"),
            std::string::npos);
}

}  // namespace
}  // namespace rallies::io::test
