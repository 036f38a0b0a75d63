// HDF5 event files: exact round trip, the layout of the index, time-range reads through the
// index, and chunked reading through the format-agnostic front.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <cstring>
#include <fstream>
#include <iterator>
#include <string>

#include "event_test_util.hpp"
#include "rallies/io/event_file.hpp"
#include "rallies/io/hdf5_events.hpp"

namespace rallies::io::test {
namespace {

class Hdf5Files : public EventFiles {
 protected:
  void SetUp() override {
    EventFiles::SetUp();
    events_ = randomEvents(120000, 5'000'000'000, 3'000'000, kEvk4, 11);
    triggers_ = triggerEdges(4'999'000'000, events_.back().t_us + 3000, 2500, 1);
    file_ = path("e.hdf5");
    Hdf5EventWriter w(file_, kEvk4, {{"serial_number", "0042"}, {"plugin_name", "evk4"}});
    // Uneven pieces, crossing the 16384-event chunks.
    std::size_t i = 0, j = 0;
    for (std::size_t step = 7; i < events_.size(); step = step * 2 + 5) {
      const std::size_t n = std::min(step, events_.size() - i);
      w.write(std::span(events_).subspan(i, n));
      i += n;
      const std::size_t m = std::min<std::size_t>(step / 50 + 1, triggers_.size() - j);
      w.writeTriggers(std::span(triggers_).subspan(j, m));
      j += m;
    }
    w.writeTriggers(std::span(triggers_).subspan(j));
    w.close();
    EXPECT_EQ(w.eventsWritten(), events_.size());
  }
  std::vector<Event> events_;
  std::vector<TriggerEvent> triggers_;
  fs::path file_;
};

TEST_F(Hdf5Files, WriteThenReadIsExact) {
  Hdf5EventReader r(file_);
  EXPECT_EQ(r.geometry(), kEvk4);
  EXPECT_EQ(r.eventCount(), events_.size());
  EXPECT_EQ(r.triggerCount(), triggers_.size());
  EXPECT_TRUE(r.hasIndex());
  std::vector<Event> ev;
  r.readEvents(0, r.eventCount(), ev);
  EXPECT_EQ(ev, events_);
  std::vector<TriggerEvent> tr;
  r.readTriggers(0, r.triggerCount(), tr);
  EXPECT_EQ(tr, triggers_);
  const Metadata expected = {{"plugin_name", "evk4"}, {"serial_number", "0042"}};
  EXPECT_EQ(r.metadata(), expected);

  // The front reads it in chunks and gives the same streams.
  EXPECT_EQ(detectEventFormat(file_), EventFormat::Hdf5);
  DecodeStats st;
  const auto all = readEventFile(file_, {}, &st);
  EXPECT_EQ(all.events, events_);
  EXPECT_EQ(all.triggers, triggers_);
  EXPECT_EQ(st.events, events_.size());
  EXPECT_EQ(st.skipped(), 0u);
}

TEST_F(Hdf5Files, TheIndexPointsAtTheFirstEventOfEachPeriod) {
  Hdf5EventReader r(file_);
  // lowerBoundEvents goes through the index; compare with the definition on the events.
  std::mt19937_64 rng(5);
  const TimeUs a = events_.front().t_us - 5000, b = events_.back().t_us + 5000;
  for (int k = 0; k < 200; ++k) {
    TimeUs t = a + TimeUs(rng() % std::uint64_t(b - a));
    if (k % 3 == 0) t = t / kHdf5IndexPeriodUs * kHdf5IndexPeriodUs;  // on index entries
    if (k % 7 == 0) t = events_[rng() % events_.size()].t_us;         // on event times
    const auto expected =
        std::uint64_t(std::lower_bound(events_.begin(), events_.end(), t,
                                       [](const Event& e, TimeUs v) { return e.t_us < v; }) -
                      events_.begin());
    ASSERT_EQ(r.lowerBoundEvents(t), expected) << "t = " << t;
  }
  EXPECT_EQ(r.lowerBoundEvents(std::numeric_limits<TimeUs>::min() / 2), 0u);
  EXPECT_EQ(r.lowerBoundEvents(std::numeric_limits<TimeUs>::max() / 2), events_.size());
}

TEST_F(Hdf5Files, TimeRangeReadsEqualAFilteredFullRead) {
  std::mt19937_64 rng(9);
  const TimeUs a = events_.front().t_us - 3000, b = events_.back().t_us + 3000;
  for (int k = 0; k < 25; ++k) {
    TimeUs t0 = a + TimeUs(rng() % std::uint64_t(b - a));
    TimeUs t1 = t0 + TimeUs(rng() % 400'000);
    if (k == 0) {
      t0 = a;
      t1 = b;
    }
    if (k == 1) t1 = t0;  // empty
    const auto got = readEventTimeRange(file_, t0, t1);
    std::vector<Event> ev;
    for (const auto& e : events_) {
      if (e.t_us >= t0 && e.t_us < t1) ev.push_back(e);
    }
    std::vector<TriggerEvent> tr;
    for (const auto& x : triggers_) {
      if (x.t_us >= t0 && x.t_us < t1) tr.push_back(x);
    }
    ASSERT_EQ(got.events, ev) << "[" << t0 << ", " << t1 << ")";
    ASSERT_EQ(got.triggers, tr) << "[" << t0 << ", " << t1 << ")";
  }
}

TEST_F(EventFiles, Hdf5RefusesUnsortedEventsAndNonHdf5Files) {
  {
    Hdf5EventWriter w(path("u.hdf5"), kEvk4);
    w.write(std::vector<Event>{{10, 1, 1, 1}});
    const std::string msg = errorOf([&] { w.write(std::vector<Event>{{9, 1, 1, 1}}); });
    EXPECT_NE(msg.find("u.hdf5: event 1 at t = 9 us is out of time order"), std::string::npos)
        << msg;
  }
  {
    // Two hours without an event: a damaged time, refused (its 1 ms index would need 7.2
    // million rows); memory stays bounded either way.
    Hdf5EventWriter w(path("gap.hdf5"), kEvk4);
    w.write(std::vector<Event>{{10, 1, 1, 1}});
    const std::string msg = errorOf([&] {
      w.write(std::vector<Event>{{TimeUs(7'200'000'000), 1, 1, 1}});
    });
    EXPECT_NE(msg.find("gap.hdf5: event 1 at t = 7200000000 us comes 2.0 h after the previous "
                       "one (t = 10 us): a damaged time?"),
              std::string::npos)
        << msg;
  }
  const auto fake = writeFile("fake.hdf5", "% evt 3.0\nnot hdf5 at all");
  const std::string msg = errorOf([&] { openEventFile(fake); });
  EXPECT_NE(msg.find("fake.hdf5: not an HDF5 file"), std::string::npos) << msg;
}

TEST_F(EventFiles, Hdf5WriterRefusesWhatTheReaderRefuses) {
  Hdf5EventWriter w(path("values.hdf5"), kEvk4);
  std::string msg = errorOf([&] { w.write(std::vector<Event>{{-5, 1, 1, 1}}); });
  EXPECT_NE(msg.find("values.hdf5: event 0 at the negative time t = -5 us"), std::string::npos)
      << msg;
  for (const TriggerEvent& bad :
       {TriggerEvent{-1, 1, 0}, TriggerEvent{5, 3, 0}, TriggerEvent{5, 1, -2}}) {
    msg = errorOf([&] { w.writeTriggers(std::vector<TriggerEvent>{bad}); });
    EXPECT_NE(msg.find(fmt::format("trigger 0 at t = {} us with value {} and id {}: expected",
                                   bad.t_us, bad.p, bad.id)),
              std::string::npos)
        << msg;
  }
  w.write(std::vector<Event>{{10, 2, 2, 0}});
  w.writeTriggers(std::vector<TriggerEvent>{{12, 0, 4}});
  w.close();
  EXPECT_EQ(readEventFile(path("values.hdf5")).triggers, (std::vector<TriggerEvent>{{12, 0, 4}}));
}

std::string fileBytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

void overwrite(const fs::path& file, const std::string& bytes) {
  std::ofstream(file, std::ios::binary | std::ios::trunc) << bytes;
}

EventChunk readSkipping(const fs::path& file, DecodeStats& stats) {
  ReadOptions skip;
  skip.skip_invalid = true;
  return readEventFile(file, skip, &stats);
}

/// Records stored as they are, so that a test can find and patch them in the file's bytes.
Hdf5WriterOptions uncompressed() {
  Hdf5WriterOptions o;
  o.deflate_level = 0;
  o.shuffle = false;
  return o;
}

/// Overwrites the 8 bytes of `from` (little-endian, found once in `bytes`) at `at_offset` from it
/// with `to`'s lowest `width` bytes.
void patchNear(std::string& bytes, std::int64_t from, std::ptrdiff_t at_offset, std::int64_t to,
               std::size_t width) {
  const std::string key(reinterpret_cast<const char*>(&from), 8);
  const auto at = bytes.find(key);
  ASSERT_NE(at, std::string::npos) << from;
  ASSERT_EQ(bytes.find(key, at + 1), std::string::npos) << from;
  std::memcpy(bytes.data() + std::ptrdiff_t(at) + at_offset, &to, width);
}

TEST_F(EventFiles, Hdf5ReaderRefusesNegativeTimesAndBadTriggers) {
  // A file another tool wrote may hold values this writer refuses: written valid and
  // uncompressed, then patched (records: events {x, y, p, pad, t}, triggers {p, pad, t, id, pad}).
  const fs::path file = path("bad_values.hdf5");
  {
    Hdf5EventWriter w(file, kEvk4, {}, uncompressed());
    w.write(std::vector<Event>{{1'000'001, 1, 1, 1}, {1'000'010, 2, 2, 0}, {1'000'020, 3, 3, 1}});
    w.writeTriggers(
        std::vector<TriggerEvent>{{2'000'003, 1, 0}, {2'000'005, 1, 7}, {2'000'018, 1, 0}});
    w.close();
  }
  std::string bytes = fileBytes(file);
  patchNear(bytes, 1'000'001, 0, -5, 8);  // the first event's time
  patchNear(bytes, 2'000'003, -8, 3, 2);  // the first trigger's value
  patchNear(bytes, 2'000'005, 8, -2, 2);  // the second trigger's id
  overwrite(file, bytes);

  const std::string msg = errorOf([&] { (void)readEventFile(file); });
  EXPECT_NE(msg.find("bad_values.hdf5: event 0: event at the negative time t = -5 us"),
            std::string::npos)
      << msg;
  DecodeStats stats;
  const EventChunk c = readSkipping(file, stats);
  EXPECT_EQ(c.events, (std::vector<Event>{{1'000'010, 2, 2, 0}, {1'000'020, 3, 3, 1}}));
  EXPECT_EQ(c.triggers, (std::vector<TriggerEvent>{{2'000'018, 1, 0}}));  // value 3, id -2 dropped
  EXPECT_EQ(stats.invalid_events, 3U);
}

TEST_F(EventFiles, Hdf5OneEventTimeJumpingAheadIsUndone) {
  // Bit 32 of one event's time flipped: the next two events go on from before it, so that event
  // and the first of them are dropped, not every later one (strictly: the first is refused,
  // naming the jump). The event that undoes the jump is checked as any other: here it is off the
  // sensor (x patched to 60000) and dropped.
  const fs::path file = path("jump.hdf5");
  {
    Hdf5EventWriter w(file, kEvk4, {}, uncompressed());
    w.write(std::vector<Event>{{2'000'000, 1, 1, 1},
                               {2'000'010, 2, 2, 0},
                               {2'000'020, 3, 3, 1},
                               {2'000'030, 4, 4, 1},
                               {2'000'040, 5, 5, 1}});
    w.close();
  }
  std::string bytes = fileBytes(file);
  patchNear(bytes, 2'000'010, 0, 2'000'010 + (std::int64_t{1} << 32), 8);
  patchNear(bytes, 2'000'030, -8, 60000, 2);  // the record's x
  overwrite(file, bytes);
  const std::string msg = errorOf([&] { (void)readEventFile(file); });
  EXPECT_NE(msg.find("jump.hdf5: event 2: time goes backwards: event at t = 2000020 us after t = "
                     "4296967306 us (or event 1 before it, which jumped the time 4294967306 us "
                     "ahead, was damaged)"),
            std::string::npos)
      << msg;
  DecodeStats stats;
  const EventChunk c = readSkipping(file, stats);
  EXPECT_EQ(c.events, (std::vector<Event>{{2'000'000, 1, 1, 1}, {2'000'040, 5, 5, 1}}));
  EXPECT_EQ(stats.damaged_jumps, 1U);
  EXPECT_EQ(stats.invalid_events, 3U);  // the jumped event, the first after it, the off-sensor one
}

TEST_F(EventFiles, Hdf5DamagedChunkSizeIsAnErrorNotACrash) {
  // One bit of /CD/events' chunk size flipped in its layout message (16384 -> 49152 rows):
  // libhdf5 1.10 reads past its buffers on such a file; the reader refuses it first.
  const fs::path file = path("chunks.hdf5");
  const auto events = randomEvents(40000, 0, 200'000, kEvk4, 3);
  {
    Hdf5EventWriter w(file, kEvk4);
    w.write(events);
    w.close();
  }
  ASSERT_EQ(readEventFile(file).events, events);
  std::string bytes = fileBytes(file);
  // The chunk size (16384 = 0x4000, 4 bytes) then the record size (16), little-endian.
  const std::string layout("\x00\x40\x00\x00\x10\x00\x00\x00", 8);
  const auto at = bytes.find(layout);
  ASSERT_NE(at, std::string::npos);
  bytes[at + 1] = char(0xC0);
  overwrite(file, bytes);
  const std::string msg = errorOf([&] { (void)readEventFile(file); });
  EXPECT_NE(msg.find("chunks.hdf5: /CD/events:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("(a damaged chunk layout)"), std::string::npos) << msg;
}

TEST_F(EventFiles, EmptyHdf5FileReadsEmpty) {
  Hdf5EventWriter w(path("empty.h5"), SensorGeometry{640, 480});
  w.close();
  const auto reader = openEventFile(path("empty.h5"));
  EXPECT_EQ(reader->info().geometry, (SensorGeometry{640, 480}));
  EventChunk c;
  EXPECT_FALSE(reader->next(c));
  EXPECT_TRUE(readEventTimeRange(path("empty.h5"), 0, 1000).empty());
}

}  // namespace
}  // namespace rallies::io::test
