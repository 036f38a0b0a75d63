// The EVT 2.0 and 2.1 writers: exact round trips through our readers (2^34 us wraps, a time
// base, long gaps, triggers, both 2.1 byte orders), 32-pixel groups in EVT 2.1, conversions
// from EVT 3.0 and back, and refusal of unsorted or off-sensor input.
#include <gtest/gtest.h>

#include "event_test_util.hpp"
#include "rallies/io/event_file.hpp"
#include "rallies/io/evt2_writer.hpp"
#include "rallies/io/raw_header.hpp"

namespace rallies::io::test {
namespace {

constexpr TimeUs kWrap34 = TimeUs{1} << 34;

struct Flavour {
  Evt2WriterOptions options;
  EventFormat format;
  const char* name;
};
const Flavour kFlavours[] = {{{false, false}, EventFormat::Evt2, "EVT 2.0"},
                             {{true, false}, EventFormat::Evt21, "EVT 2.1"},
                             {{true, true}, EventFormat::Evt21, "EVT 2.1 legacy"}};

std::uint64_t writeAll(const fs::path& file, const Flavour& f, const std::vector<Event>& events,
                       const std::vector<TriggerEvent>& triggers) {
  Evt2Writer w(file, kEvk4, {{"serial_number", "00ab"}, {"format", "ignored"}}, f.options);
  w.writeTriggers(triggers);
  std::size_t i = 0;
  for (std::size_t step = 1; i < events.size(); step = step * 3 + 1) {
    const std::size_t n = std::min(step, events.size() - i);
    w.write(std::span(events).subspan(i, n));
    i += n;
  }
  w.close();
  EXPECT_EQ(w.eventsWritten(), events.size()) << f.name;
  EXPECT_EQ(w.triggersWritten(), triggers.size()) << f.name;
  return w.wordsWritten();
}

// The TIME_HIGH values of a file we wrote, in order.
std::vector<std::uint32_t> timeHighs(const fs::path& file, const Flavour& f) {
  const RawHeader h = readRawHeader(file);
  std::ifstream in(file, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<std::uint32_t> out;
  const std::size_t step = f.options.evt21 ? 8 : 4;
  for (std::size_t at = h.size_bytes; at + step <= bytes.size(); at += step) {
    std::uint32_t a = 0, b = 0;
    std::memcpy(&a, bytes.data() + at, 4);
    if (step == 8) std::memcpy(&b, bytes.data() + at + 4, 4);
    // The word's upper half (type and TIME_HIGH value): the only half in 2.0, the second in
    // the normal 2.1 order, the first in the legacy one.
    const std::uint32_t top = step == 4 ? a : (f.options.legacy_order ? a : b);
    if ((top >> 28) == 0x8) out.push_back(top & 0x0FFFFFFFu);
  }
  return out;
}

// Prophesee's decoders (OpenEB) follow TIME_HIGH forward and count a wrap of its 28 bits only as
// the step from 0x0FFFFFFF to 0: every file we write must keep to that.
void expectFollowable(const std::vector<std::uint32_t>& th, const char* name) {
  for (std::size_t k = 1; k < th.size(); ++k)
    ASSERT_TRUE(th[k] >= th[k - 1] || (th[k - 1] == 0x0FFFFFFFu && th[k] == 0))
        << name << ": TIME_HIGH " << th[k - 1] << " then " << th[k];
}

TEST_F(EventFiles, Evt2RoundTripsAreExactAcrossWrapsAndAtLateTimes) {
  // Dense rows (many events of one time and row: EVT 2.1 groups them), triggers, and a start
  // beyond the 34-bit time range (the header's time base) crossing a 2^34 us wrap.
  for (const TimeUs t0 : {TimeUs{1000}, 3 * kWrap34 - 1'000'000}) {
    const auto events = randomEvents(60000, t0, 2'000'000, kEvk4, 5);
    const auto triggers = triggerEdges(t0, events.back().t_us + 10, 5000, 3);
    for (const Flavour& f : kFlavours) {
      const fs::path file = path("r.raw");
      const std::uint64_t words = writeAll(file, f, events, triggers);
      const auto reader = openEventFile(file);
      EXPECT_EQ(reader->info().format, f.format) << f.name;
      EXPECT_EQ(reader->info().legacy_byte_order, f.options.legacy_order) << f.name;
      // As Prophesee's files: the header names the legacy order; the normal one is the
      // default, which the reader confirms from the data.
      EXPECT_EQ(reader->info().byte_order_from_data,
                f.format == EventFormat::Evt21 && !f.options.legacy_order)
          << f.name;
      EXPECT_EQ(reader->info().time_base_us, (t0 >> 34) << 34) << f.name;
      DecodeStats st;
      const auto back = readEventFile(file, {}, &st);
      EXPECT_EQ(back.events, events) << f.name << " from " << t0;
      EXPECT_EQ(back.triggers, triggers) << f.name << " from " << t0;
      EXPECT_EQ(st.skipped(), 0u) << f.name;
      const Metadata camera = cameraMetadata(reader->info().metadata);
      EXPECT_NE(std::find(camera.begin(), camera.end(),
                          std::pair<std::string, std::string>("serial_number", "00ab")),
                camera.end())
          << f.name;
      const auto th = timeHighs(file, f);
      expectFollowable(th, f.name);
      if (t0 > kWrap34) {  // the stream crosses a multiple of 2^34 us: a wrap of TIME_HIGH
        EXPECT_NE(std::find(th.begin(), th.end(), 0x0FFFFFFFu), th.end()) << f.name;
        EXPECT_NE(std::find(th.begin(), th.end(), 0u), th.end()) << f.name;
      }
      if (f.options.evt21) {
        EXPECT_LT(words, events.size()) << f.name << ": no 32-pixel groups";
      } else {
        EXPECT_GT(words, events.size()) << f.name;  // one word per event, plus TIME_HIGHs
      }
    }
  }
}

TEST_F(EventFiles, Evt2LongGapsKeepAbsoluteTimes) {
  // Three hours without an event: more than half the 28-bit TIME_HIGH range (2.4 h), so the
  // writer steps through it.
  const std::vector<Event> events = {
      {100, 1, 2, 1}, {100, 3, 2, 1}, {10'800'000'100, 5, 6, 0}, {10'800'000'170, 1279, 719, 1}};
  // Around a wrap of the 34-bit time, and six hours on: wraps inside gaps are written too.
  const std::vector<Event> wrapping = {{kWrap34 - 100'000, 1, 1, 1},
                                       {kWrap34 + 100'000, 2, 2, 0},
                                       {kWrap34 + 100'100, 3, 3, 1},
                                       {kWrap34 + 100'100 + 21'600'000'000, 4, 4, 0}};
  for (const Flavour& f : kFlavours) {
    for (const auto* ev : {&events, &wrapping}) {
      const fs::path file = path("gap.raw");
      (void)writeAll(file, f, *ev, {});
      EXPECT_EQ(readEventFile(file).events, *ev) << f.name;
      expectFollowable(timeHighs(file, f), f.name);
    }
  }
}

TEST_F(EventFiles, Evt2ConvertsToAndFromEvt3Exactly) {
  const auto events = randomEvents(20000, 5'000'000'000, 600'000, kEvk4, 9);
  const auto triggers = triggerEdges(5'000'000'000, events.back().t_us, 2500, 1);
  const fs::path evt3 = path("a.raw");
  {
    auto w = createEventWriter(evt3, EventFormat::Evt3, kEvk4, {{"camera_name", "ev_x"}});
    w->write(events, triggers);
    w->close();
  }
  for (const Flavour& f : kFlavours) {
    const fs::path out = path("b.raw"), again = path("c.raw");
    const ConvertSummary s = convertEventFile(evt3, out, f.format, {}, f.options.legacy_order);
    EXPECT_EQ(s.events_written, events.size());
    EXPECT_EQ(openEventFile(out)->info().format, f.format);
    (void)convertEventFile(out, again, EventFormat::Evt3);
    const auto back = readEventFile(again);
    EXPECT_EQ(back.events, events) << f.name;
    EXPECT_EQ(back.triggers, triggers) << f.name;
    const Metadata m = cameraMetadata(openEventFile(again)->info().metadata);
    EXPECT_NE(
        std::find(m.begin(), m.end(), std::pair<std::string, std::string>("camera_name", "ev_x")),
        m.end())
        << f.name;
  }
}

TEST_F(EventFiles, Evt2WriterRefusesBadInput) {
  const auto msg = [&](const std::function<void(Evt2Writer&)>& fn) {
    Evt2Writer w(path("bad.raw"), kEvk4, {}, {true, false});
    return errorOf([&] { fn(w); });
  };
  EXPECT_NE(msg([](Evt2Writer& w) {
              w.write(std::vector<Event>{{10, 1, 1, 1}, {9, 1, 1, 1}});
            }).find("out of time order"),
            std::string::npos);
  EXPECT_NE(msg([](Evt2Writer& w) {
              w.write(std::vector<Event>{{10, 1279, 1, 1}, {10, 1280, 1, 1}});
            }).find("(x 1280, y 1, p 1) is not a pixel"),
            std::string::npos);
  EXPECT_NE(msg([](Evt2Writer& w) {
              w.write(std::vector<Event>{{10, 1, 1, 2}});
            }).find("polarity 0 or 1"),
            std::string::npos);
  EXPECT_NE(msg([](Evt2Writer& w) {
              w.writeTriggers(std::vector<TriggerEvent>{{10, 1, 32}});
            }).find("id 0 to 31"),
            std::string::npos);
  EXPECT_NE(errorOf([&] {
              Evt2Writer w(path("big.raw"), SensorGeometry{4096, 720});
            }).find("1 to 2048 pixels"),
            std::string::npos);
  EXPECT_NE(errorOf([&] {
              Evt2Writer w(path("l.raw"), kEvk4, {}, {false, true});
            }).find("an EVT 2.1 option"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(path("l.raw")));
  EXPECT_FALSE(fs::exists(path("big.raw")));
  // Nothing is written after close.
  Evt2Writer w(path("c.raw"), kEvk4);
  w.close();
  EXPECT_NE(errorOf([&] { w.write(std::vector<Event>{}); }).find("write after close"),
            std::string::npos);
}

}  // namespace
}  // namespace rallies::io::test
