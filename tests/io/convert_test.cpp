// Conversions between formats keep every event and trigger: EVT 3.0 -> HDF5 -> EVT 3.0 is exact,
// and EVT 2.0, EVT 2.1 (legacy) and DAT inputs convert to the events they hold.
#include <gtest/gtest.h>

#include "event_test_util.hpp"
#include "rallies/io/dat.hpp"
#include "rallies/io/event_file.hpp"
#include "rallies/io/evt2.hpp"
#include "rallies/io/evt21.hpp"
#include "rallies/io/evt3.hpp"

namespace rallies::io::test {
namespace {

TEST_F(EventFiles, Evt3ToHdf5ToEvt3IsExact) {
  const auto events = randomEvents(100000, 16'000'000, 4'000'000, kEvk4, 3);  // crosses 2^24
  const auto triggers = triggerEdges(15'000'000, events.back().t_us, 5000, 0);
  const auto a = path("a.raw");
  {
    Evt3Writer w(a, kEvk4, {{"serial_number", "00050abc"}});
    w.writeTriggers(triggers);
    w.write(events);
    w.close();
  }
  const auto s1 = convertEventFile(a, path("b.hdf5"), EventFormat::Hdf5);
  EXPECT_EQ(s1.input.format, EventFormat::Evt3);
  EXPECT_EQ(s1.events_written, events.size());
  EXPECT_EQ(s1.triggers_written, triggers.size());
  ASSERT_TRUE(s1.t_first_us.has_value());
  EXPECT_EQ(*s1.t_first_us, triggers.front().t_us);
  const auto s2 = convertEventFile(path("b.hdf5"), path("c.raw"), EventFormat::Evt3);
  EXPECT_EQ(s2.input.format, EventFormat::Hdf5);
  EXPECT_EQ(s2.stats.skipped(), 0u);

  const auto back = readEventFile(path("c.raw"));
  EXPECT_EQ(back.events, events);
  EXPECT_EQ(back.triggers, triggers);
  // Camera metadata travels along.
  const auto info = openEventFile(path("c.raw"))->info();
  ASSERT_EQ(info.metadata.size(), 1u);
  EXPECT_EQ(info.metadata[0], (std::pair<std::string, std::string>{"serial_number", "00050abc"}));
  EXPECT_FALSE(fs::exists(path("c.raw.part")));
}

TEST_F(EventFiles, TheShareReadGrowsFromZeroToOneChunkByChunk) {
  const auto events = randomEvents(200000, 0, 2'000'000, kEvk4, 5);
  const auto raw = path("f.raw");
  {
    Evt3Writer w(raw, kEvk4);
    w.write(events);
    w.close();
  }
  convertEventFile(raw, path("f.hdf5"), EventFormat::Hdf5);
  for (const auto& file : {raw, path("f.hdf5")}) {
    SCOPED_TRACE(file.string());
    ReadOptions o;
    o.buffer_bytes = 64 * 1024;  // several chunks
    const auto reader = openEventFile(file, o);
    EXPECT_EQ(reader->fractionRead(), 0.0);
    EventChunk chunk;
    double last = 0.0;
    std::size_t chunks = 0, n = 0;
    while (reader->next(chunk)) {
      ++chunks;
      n += chunk.events.size();
      const double f = reader->fractionRead();
      EXPECT_GE(f, last);
      EXPECT_LE(f, 1.0);
      // Events are spread evenly through the file: the share read follows the events read.
      EXPECT_NEAR(f, double(n) / double(events.size()), 0.02);
      last = f;
    }
    EXPECT_GE(chunks, 3u);
    EXPECT_EQ(n, events.size());
    EXPECT_EQ(reader->fractionRead(), 1.0);
  }
}

TEST_F(EventFiles, OlderFormatsConvertToTheSameEvents) {
  // EVT 2.0
  const std::vector<std::uint32_t> w2 = {evt2::timeHighWord(1000), evt2::cdWord(1, 5, 6, 1),
                                         evt2::triggerWord(1, 2, 3), evt2::cdWord(0, 7, 8, 4)};
  const auto f2 = writeFile("a2.raw", "% evt 2.0\n% geometry 1280x720\n" + bytesOf(w2));
  // EVT 2.1, legacy byte order
  std::vector<std::uint32_t> w21;
  for (const auto w : {evt21::timeHighWord(1000), evt21::cdWord(1, 5, 6, 1, 0x1u),
                       evt21::triggerWord(1, 2, 3), evt21::cdWord(0, 7, 8, 4, 0x1u)}) {
    const auto f = evt21::toFile(w, true);
    w21.push_back(f.first);
    w21.push_back(f.second);
  }
  const auto f21 = writeFile(
      "a21.raw", "% format EVT21;height=720;width=1280;endianness=legacy\n" + bytesOf(w21));
  const std::vector<Event> expected = {{64001, 5, 6, 1}, {64004, 7, 8, 0}};
  const std::vector<TriggerEvent> expected_tr = {{64003, 1, 2}};
  for (const auto& in : {f2, f21}) {
    SCOPED_TRACE(in.string());
    for (const auto format : {EventFormat::Evt3, EventFormat::Hdf5}) {
      const auto out = path(format == EventFormat::Evt3 ? "o.raw" : "o.hdf5");
      convertEventFile(in, out, format);
      const auto got = readEventFile(out);
      EXPECT_EQ(got.events, expected);
      EXPECT_EQ(got.triggers, expected_tr);
    }
  }
  // DAT (no triggers)
  std::string dat = "% Version 2\n% Width 304\n% Height 240\n% Date 2024-01-02 03:04:05\n";
  dat += char(dat::kTypeCd);
  dat += char(dat::kCdRecordBytes);
  dat +=
      bytesOf(std::vector<std::uint32_t>{10, dat::cdData(303, 239, 1), 12, dat::cdData(0, 0, 0)});
  const auto fd = writeFile("a.dat", dat);
  const auto s = convertEventFile(fd, path("d.raw"), writerFormatFor(path("d.raw")));
  EXPECT_EQ(s.input.geometry, (SensorGeometry{304, 240}));
  const auto got = readEventFile(path("d.raw"));
  EXPECT_EQ(got.events, (std::vector<Event>{{10, 303, 239, 1}, {12, 0, 0, 0}}));
  EXPECT_EQ(openEventFile(path("d.raw"))->info().geometry, (SensorGeometry{304, 240}));
  // The DAT container's keys stay behind (the size is the geometry); the camera's are carried.
  for (const auto* out : {"d.raw", "d.hdf5"}) {
    if (std::string(out) == "d.hdf5") convertEventFile(fd, path(out), EventFormat::Hdf5);
    const Metadata m = openEventFile(path(out))->info().metadata;
    SCOPED_TRACE(out);
    for (const auto& [key, value] : m)
      EXPECT_TRUE(key != "Version" && key != "Width" && key != "Height") << key;
    EXPECT_NE(std::find(m.begin(), m.end(),
                        std::pair<std::string, std::string>("Date", "2024-01-02 03:04:05")),
              m.end());
  }
}

// What the output format cannot hold (an EVT 2.0 trigger id above EVT 3.0's 4 bits) is an error
// naming the output asked for, not the temporary file it was written to, which is removed.
TEST_F(EventFiles, WriterErrorsNameTheOutputFile) {
  const std::vector<std::uint32_t> w = {evt2::timeHighWord(10), evt2::triggerWord(1, 20, 3)};
  const auto in = writeFile("t20.raw", "% evt 2.0\n% geometry 1280x720\n" + bytesOf(w));
  const auto out = path("t20_out.raw");
  const std::string msg = errorOf([&] { convertEventFile(in, out, EventFormat::Evt3); });
  EXPECT_EQ(msg.rfind(out.string() + ": ", 0), 0u) << msg;
  EXPECT_EQ(msg.find(".part"), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(out.string() + ".part"));
  EXPECT_FALSE(fs::exists(out));
  // An output that is a folder, or a file of the temporary's name beside it: errors before any
  // work, and that file is kept.
  fs::create_directories(path("a_folder.raw"));
  EXPECT_NE(errorOf([&] {
              convertEventFile(in, path("a_folder.raw"), EventFormat::Evt3);
            }).find("is a folder"),
            std::string::npos);
  const auto mine = writeFile("kept.raw.part", "someone's data");
  EXPECT_NE(
      errorOf([&] { convertEventFile(in, path("kept.raw"), EventFormat::Evt3); }).find("exists"),
      std::string::npos);
  EXPECT_TRUE(fs::exists(mine));
}

TEST(WriterFormat, FromTheExtension) {
  EXPECT_EQ(writerFormatFor("x.raw"), EventFormat::Evt3);
  EXPECT_EQ(writerFormatFor("x.HDF5"), EventFormat::Hdf5);
  EXPECT_EQ(writerFormatFor("x.h5"), EventFormat::Hdf5);
  EXPECT_NE(errorOf([] { writerFormatFor("x.dat"); }).find("cannot tell the output format"),
            std::string::npos);
}

}  // namespace
}  // namespace rallies::io::test
