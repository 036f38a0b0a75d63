// RAW headers: parsing EVK4-style and older headers, the authoritative `format` key, writing.
#include <gtest/gtest.h>

#include "event_test_util.hpp"
#include "rallies/io/raw_header.hpp"

namespace rallies::io::test {
namespace {

const std::string kEvk4Header =
    "% camera_integrator_name Prophesee\n"
    "% date 2024-03-01 10:11:12\n"
    "% evt 3.0\n"
    "% format EVT3;height=720;width=1280\n"
    "% generation 4.2\n"
    "% geometry 1280x720\n"
    "% integrator_name Prophesee\n"
    "% plugin_name hal_plugin_imx636_evk4\n"
    "% serial_number 00050abc\n"
    "% system_ID 49\n"
    "% end\n";

TEST(RawHeader, ParsesAnEvk4Header) {
  const std::string data = "\x01\x80";
  const RawHeader h = parseRawHeader(kEvk4Header + data, true, "cam.raw");
  EXPECT_EQ(h.size_bytes, kEvk4Header.size());
  EXPECT_TRUE(h.has_end);
  ASSERT_EQ(h.entries.size(), 10u);
  EXPECT_EQ(*h.find("date"), "2024-03-01 10:11:12");
  EXPECT_EQ(*h.find("system_ID"), "49");
  const RawFormat f = rawFormat(h, "cam.raw");
  EXPECT_EQ(f.format, EventFormat::Evt3);
  EXPECT_EQ(f.geometry, kEvk4);
  EXPECT_FALSE(f.legacy_byte_order);
  EXPECT_EQ(f.time_base_us, 0);
}

TEST(RawHeader, StopsAtTheFirstLineThatIsNotAHeaderLine) {
  // No "% end": the data starts at the first byte that does not begin "% ".
  const std::string head = "% evt 2.0\r\n% geometry 640x480\n";
  const RawHeader h = parseRawHeader(head + "%x binary", true, "a.raw");
  EXPECT_EQ(h.size_bytes, head.size());
  EXPECT_FALSE(h.has_end);
  const RawFormat f = rawFormat(h, "a.raw");
  EXPECT_EQ(f.format, EventFormat::Evt2);
  EXPECT_EQ(f.geometry, (SensorGeometry{640, 480}));
}

TEST(RawHeader, FormatKeyWinsOverTheOldEvtKey) {
  const RawHeader h = parseRawHeader(
      "% evt 3.0\n% format EVT21;height=720;width=1280;endianness=legacy\n% end\n", true, "b.raw");
  const RawFormat f = rawFormat(h, "b.raw");
  EXPECT_EQ(f.format, EventFormat::Evt21);
  EXPECT_TRUE(f.legacy_byte_order);
  EXPECT_TRUE(f.byte_order_given);
  EXPECT_EQ(f.geometry, kEvk4);
  EXPECT_EQ(rawFormat(parseRawHeader("% evt 2.1\n", true, "c"), "c").format, EventFormat::Evt21);
}

TEST(RawHeader, TwoDifferentSensorSizesAreAnError) {
  const RawHeader h = parseRawHeader(
      "% format EVT3;height=720;width=1280\n% geometry 640x480\n% end\n", true, "g.raw");
  try {
    (void)rawFormat(h, "g.raw");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(
                  "g.raw: header: the geometry line says 640x480, the format line 1280x720"),
              std::string::npos)
        << e.what();
  }
  const RawHeader same = parseRawHeader(
      "% format EVT3;height=720;width=1280\n% geometry 1280x720\n% end\n", true, "s.raw");
  EXPECT_EQ(rawFormat(same, "s.raw").geometry, kEvk4);
}

TEST(RawHeader, ATimeBaseThatWouldOverflowTheTimesIsAnError) {
  const auto base = [](const std::string& v) {
    return rawFormat(parseRawHeader("% evt 3.0\n% geometry 1280x720\n% time_base_us " + v + "\n",
                                    true, "t.raw"),
                     "t.raw")
        .time_base_us;
  };
  EXPECT_EQ(base("4611686018427387904"), TimeUs{1} << 62);
  for (const char* bad : {"4611686018427387905", "9223372036854775000", "-1", "12abc"}) {
    const std::string msg = errorOf([&] { (void)base(bad); });
    EXPECT_NE(msg.find("t.raw: header: bad time_base_us"), std::string::npos) << bad << ": " << msg;
  }
}

TEST(RawHeader, UnterminatedLineInALongHeaderIsAnError) {
  const std::string msg =
      errorOf([] { parseRawHeader("% evt 3.0\n% serial 123", false, "d.raw"); });
  EXPECT_NE(msg.find("d.raw: the header runs past the first 22 bytes (its line at byte 10"),
            std::string::npos)
      << msg;
}

TEST(RawHeader, DamagedHeadersAreErrors) {
  // Cut inside a line: a truncated file, not an empty one.
  std::string msg = errorOf([] { parseRawHeader("% evt 3.0\n% geom", true, "cut.raw"); });
  EXPECT_NE(msg.find("cut.raw: the file ends inside its header (the line at byte 10"),
            std::string::npos)
      << msg;
  // A flipped bit in the newline after "% end" (0x0a -> 0x2a): the data would be read as part
  // of a header line.
  msg = errorOf([] { parseRawHeader(std::string("% end*\x01\x80\x00\x12\n", 11), true, "f.raw"); });
  EXPECT_NE(msg.find("f.raw: the header line at byte 0 holds a non-text byte (0x01 at byte 6)"),
            std::string::npos)
      << msg;
  // Thousands of lines: no camera's header.
  std::string many = "% evt 3.0\n";
  for (int i = 0; i < 5000; ++i) many += "% key" + std::to_string(i) + " x\n";
  msg = errorOf([&] { parseRawHeader(many, true, "m.raw"); });
  EXPECT_NE(msg.find("m.raw: the header has more than 4096 lines"), std::string::npos) << msg;
  // A key given twice: the same value is fine, another is an error.
  EXPECT_EQ(parseRawHeader("% evt 3.0\n% evt 3.0\n% end\n", true, "d.raw").entries.size(), 2U);
  msg = errorOf([] { parseRawHeader("% evt 3.0\n% evt 2.0\n% end\n", true, "d.raw"); });
  EXPECT_NE(msg.find("d.raw: the header gives 'evt' twice, as '3.0' and as '2.0'"),
            std::string::npos)
      << msg;
}

TEST(RawHeader, WritesAnEvk4LikeHeaderThatParsesBack) {
  const Metadata camera = {{"serial_number", "00050abc"},
                           {"plugin_name", "hal_plugin_imx636_evk4"},
                           {"format", "EVT21;height=1;width=1"},  // replaced
                           {"bad key", "dropped"},
                           {"note", "two\nlines"}};  // dropped: would break the header
  const Metadata entries = evt3HeaderEntries(kEvk4, camera, 1 << 24);
  const std::string text = formatRawHeader(entries);
  EXPECT_EQ(text,
            "% evt 3.0\n"
            "% format EVT3;height=720;width=1280\n"
            "% geometry 1280x720\n"
            "% plugin_name hal_plugin_imx636_evk4\n"
            "% serial_number 00050abc\n"
            "% time_base_us 16777216\n"
            "% end\n");
  const RawHeader h = parseRawHeader(text, true, "e.raw");
  EXPECT_EQ(h.entries, entries);
  EXPECT_EQ(rawFormat(h, "e.raw").time_base_us, 1 << 24);
  EXPECT_EQ(cameraMetadata(h.entries).size(), 2u);
}

}  // namespace
}  // namespace rallies::io::test
