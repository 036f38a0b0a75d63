// config::Node: typed getters and the location in their error messages.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "rallies/core/config.hpp"
#include "rallies/core/error.hpp"
#include "rallies/core/rig.hpp"
#include "rallies/test_support/temp_dir.hpp"

namespace rallies::config {
namespace {

const char* kText =
    "text: abc\n"                // 1
    "half: 1.5\n"                // 2
    "big: 3000000000\n"          // 3
    "negative: -1\n"             // 4
    "flag: maybe\n"              // 5
    "short: [1, 2]\n"            // 6
    "mixed: [1, x, 3]\n"         // 7
    "nan: .nan\n"                // 8
    "inf: .inf\n"                // 9
    "nested:\n"                  // 10
    "  value: 7\n"               // 11
    "  list: [1.5, 2.5, 3.5]\n"  // 12
    "  enabled: true\n"          // 13
    "map: {a: 1}\n";             // 14

Node root() {
  return Node::parse(kText, "settings.yaml");
}

/// Runs `f`, expects an Error whose message contains every one of `needles`.
template <typename F>
void expectError(F f, std::initializer_list<std::string> needles) {
  try {
    f();
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    const std::string msg = e.what();
    for (const auto& n : needles) EXPECT_NE(msg.find(n), std::string::npos) << msg << " / " << n;
    EXPECT_EQ(msg.find('\n'), std::string::npos) << "one line: " << msg;
  }
}

TEST(ConfigNode, ReadsTypedValues) {
  const Node r = root();
  EXPECT_EQ(r["half"].asDouble(), 1.5);
  EXPECT_EQ(r["nested"]["value"].asInt(), 7);
  EXPECT_EQ(r["big"].asUInt64(), 3000000000ULL);
  EXPECT_TRUE(r["nested"]["enabled"].asBool());
  EXPECT_EQ(r["text"].asString(), "abc");
  EXPECT_EQ(r["nested"]["list"].asDoubles(3), (std::vector<double>{1.5, 2.5, 3.5}));
  EXPECT_EQ(r["nested"]["list"].asVec3(), Vec3(1.5, 2.5, 3.5));
  EXPECT_EQ(r.number("absent", 4.25), 4.25);
  EXPECT_EQ(r.number("half", 4.25), 1.5);
  EXPECT_EQ(r.integer("absent", -3), -3);
  EXPECT_EQ(r.string("absent", "x"), "x");
  EXPECT_FALSE(r.boolean("absent", false));
  EXPECT_TRUE(r.has("nested"));
  EXPECT_FALSE(r.has("absent"));
  EXPECT_FALSE(r.get("absent").has_value());
  EXPECT_EQ(r["nested"]["list"].size(), 3u);
  EXPECT_EQ(r["nested"]["list"].at(1).asDouble(), 2.5);
}

TEST(ConfigNode, NotANumber) {
  const Node r = root();
  expectError([&] { (void)r["text"].asDouble(); },
              {"settings.yaml:1:", "text:", "expected a number, got 'abc'"});
  expectError([&] { (void)r["map"].asDouble(); }, {"settings.yaml:14:", "expected a number"});
  expectError([&] { (void)r["nan"].asDouble(); }, {"settings.yaml:8:", "finite"});
  expectError([&] { (void)r["inf"].asDouble(); }, {"settings.yaml:9:", "finite"});
  expectError([&] { (void)r["mixed"].asDoubles(); },
              {"settings.yaml:7:", "mixed[1]", "expected a number, got 'x'"});
}

TEST(ConfigNode, NotAnInteger) {
  const Node r = root();
  expectError([&] { (void)r["half"].asInt(); },
              {"settings.yaml:2:", "half:", "expected an integer, got '1.5'"});
  expectError([&] { (void)r["big"].asInt(); }, {"settings.yaml:3:", "expected an integer"});
  expectError([&] { (void)r["negative"].asUInt64(); },
              {"settings.yaml:4:", "expected a non-negative integer, got '-1'"});
  expectError([&] { (void)r["flag"].asBool(); },
              {"settings.yaml:5:", "expected true or false, got 'maybe'"});
  expectError([&] { (void)r["map"].asString(); }, {"settings.yaml:14:", "expected a string"});
}

// A quoted value is text, even when it reads as a number or a boolean; a plain one with an
// explicit tag, and a quoted string, read as before.
TEST(ConfigNode, AQuotedNumberIsText) {
  const Node r = Node::parse(
      "f: '851'\n"
      "g: \"1.5\"\n"
      "n: \"7\"\n"
      "b: 'true'\n"
      "l: [1, \"2\", 3]\n"
      "ok: !!float 2.5\n"
      "s: '851'\n",
      "rig.yaml");
  expectError([&] { (void)r["f"].asDouble(); },
              {"rig.yaml:1:", "expected a number, got the quoted text '851'"});
  expectError([&] { (void)r["g"].asDouble(); }, {"rig.yaml:2:", "quoted text '1.5'"});
  expectError([&] { (void)r["n"].asInt(); }, {"rig.yaml:3:", "expected an integer"});
  expectError([&] { (void)r["n"].asUInt64(); }, {"rig.yaml:3:", "quoted text '7'"});
  expectError([&] { (void)r["b"].asBool(); }, {"rig.yaml:4:", "expected true or false"});
  expectError([&] { (void)r["l"].asDoubles(3); }, {"rig.yaml:5:", "l[1]", "quoted text '2'"});
  EXPECT_DOUBLE_EQ(r["ok"].asDouble(), 2.5);
  EXPECT_EQ(r["s"].asString(), "851");
  EXPECT_DOUBLE_EQ(root()["half"].asDouble(), 1.5);
}

TEST(ConfigNode, WrongListLength) {
  const Node r = root();
  expectError([&] { (void)r["short"].asDoubles(3); },
              {"settings.yaml:6:", "short:", "expected 3 numbers, got 2"});
  expectError([&] { (void)r["short"].asVec3(); }, {"expected 3 numbers, got 2"});
  expectError([&] { (void)r["text"].asDoubles(2); }, {"expected a list of 2 numbers"});
  expectError([&] { (void)r["short"].at(5); }, {"index 5 out of range"});
}

TEST(ConfigNode, OutOfRange) {
  const Node r = root();
  const Node v = r["nested"]["value"];
  EXPECT_EQ(inRange(v, v.asDouble(), 0, 10), 7.0);
  EXPECT_EQ(inRange(v, v.asDouble(), 7, 7), 7.0);
  expectError([&] { inRange(v, v.asDouble(), 0, 5); },
              {"settings.yaml:11:", "nested.value:", "value 7 out of range [0, 5]"});
  expectError([&] { inRange(v, std::nan(""), 0, 5); }, {"out of range"});
}

TEST(ConfigNode, IntegerInRange) {
  const Node r = root();
  EXPECT_EQ(r["nested"].integerInRange("value", 3, 0, 10), 7);
  EXPECT_EQ(r["nested"].integerInRange("absent", 3, 0, 10), 3);
  expectError([&] { (void)r["nested"].integerInRange("value", 3, 8, 10); },
              {"settings.yaml:11:", "nested.value:", "value 7 out of range [8, 10]"});
  expectError([&] { (void)r.integerInRange("half", 3, 0, 10); },
              {"settings.yaml:2:", "expected an integer, got '1.5'"});
}

TEST(ConfigNode, MissingAndUnknownKeys) {
  const Node r = root();
  expectError([&] { (void)r["nested"]["valeu"]; },
              {"settings.yaml:11:", "nested:", "missing field 'valeu'"});
  expectError(
      [&] {
        r["nested"].allowKeys({"value", "list"});
      },
      {"settings.yaml:13:", "nested.enabled:", "unknown key 'enabled'", "allowed: value, list"});
  EXPECT_NO_THROW(r["nested"].allowKeys({"value", "list", "enabled"}));
}

TEST(ConfigNode, AKeyWithoutAValueIsNamedAtItsOwnLine) {
  // yaml-cpp places the missing value (a null node) on the next line.
  const Node r = Node::parse("a: 1\nempty:\nb: 2\nsection:\n  inner:\n  after: 3\n", "e.yaml");
  expectError([&] { (void)r["empty"].asDouble(); }, {"e.yaml:2:", "empty:", "expected a number"});
  expectError([&] { (void)r["section"]["inner"].asDoubles(3); },
              {"e.yaml:5:", "section.inner:", "expected a list of 3 numbers"});
  EXPECT_EQ(r["b"].asInt(), 2);
}

TEST(ConfigNode, ParseAndLoadErrors) {
  expectError([] { Node::parse("a: [1, 2\nb: 3\n", "broken.yaml"); },
              {"broken.yaml:", "invalid YAML"});
  expectError([] { Node::parse("- 1\n- 2\n", "list.yaml"); },
              {"list.yaml", "expected a YAML mapping at the top level"});
  expectError([] { Node::loadFile("/nonexistent/dir/none.yaml"); },
              {"cannot read config file '/nonexistent/dir/none.yaml'"});

  const test_support::TempDir tmp("config");
  const auto file = tmp / "config.yaml";
  {
    std::ofstream out(file);
    out << "x: 1\ny: oops\n";
  }
  const Node n = Node::loadFile(file);
  EXPECT_EQ(n["x"].asInt(), 1);
  expectError([&] { (void)n["y"].asDouble(); }, {file.string() + ":2:", "y:"});
  // A file of nothing (or white space) is refused; a comment or {} gives the defaults.
  const auto blank = tmp / "blank.yaml";
  std::ofstream(blank) << " \n\n";
  expectError([&] { (void)Node::loadFile(blank); }, {"blank.yaml' is empty"});
  std::ofstream(blank) << "# the defaults\n";
  EXPECT_FALSE(Node::loadFile(blank).has("x"));
  std::ofstream(blank) << "{}\n";
  EXPECT_FALSE(Node::loadFile(blank).has("x"));
  // A folder, or a binary file, named as a config: said so, not "empty" or a YAML parse error.
  expectError([&] { (void)Node::loadFile(tmp.path()); }, {"is a folder, not a file"});
  const auto binary = tmp / "model.pt";
  std::ofstream(binary, std::ios::binary) << std::string("PK\x03\x04\0\0x: 1", 11);
  expectError([&] { (void)Node::loadFile(binary); }, {"model.pt' is not a text (YAML) file"});
  // A rig has no defaults: its empty file is not told to write {}.
  std::ofstream(blank) << "\n";
  const std::string rig_error = [&] {
    try {
      (void)loadRig(blank);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  }();
  EXPECT_NE(rig_error.find("is empty"), std::string::npos) << rig_error;
  EXPECT_EQ(rig_error.find("defaults"), std::string::npos) << rig_error;
}

}  // namespace
}  // namespace rallies::config
