#pragma once
// Validated reading of YAML configuration. Every error names the file, line, the key path and
// what was expected, e.g. "configs/lab_a.yaml:12: cameras[2].intrinsics: expected 4 numbers".
// Include only from .cpp files: it pulls in yaml-cpp.
#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <optional>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "rallies/core/types.hpp"

namespace rallies::config {

class Node {
 public:
  Node(YAML::Node node, std::string path, std::string source);

  /// Parses a file; throws Error if it cannot be read or is not valid YAML.
  static Node loadFile(const std::filesystem::path& file);
  /// Parses text; `source` names it in errors. The top level must be a mapping (an empty text
  /// is an empty one); a key given twice in a mapping is an error.
  static Node parse(const std::string& text, const std::string& source);

  [[nodiscard]] bool has(const std::string& key) const;
  /// Required child; throws "missing field".
  [[nodiscard]] Node operator[](const std::string& key) const;
  [[nodiscard]] std::optional<Node> get(const std::string& key) const;
  [[nodiscard]] std::size_t size() const;
  [[nodiscard]] Node at(std::size_t i) const;
  [[nodiscard]] bool isMap() const { return node_.IsMap(); }
  [[nodiscard]] bool isSequence() const { return node_.IsSequence(); }

  [[nodiscard]] double asDouble() const;
  [[nodiscard]] int asInt() const;
  [[nodiscard]] std::uint64_t asUInt64() const;
  [[nodiscard]] bool asBool() const;
  [[nodiscard]] std::string asString() const;
  /// A sequence of numbers; `expected` = 0 accepts any length.
  [[nodiscard]] std::vector<double> asDoubles(std::size_t expected = 0) const;
  [[nodiscard]] Vec3 asVec3() const;

  /// Shorthands for an optional child with a default.
  [[nodiscard]] double number(const std::string& key, double fallback) const;
  /// An optional number that must lie in [lo, hi]; out of range fails naming the key's line
  /// and path.
  [[nodiscard]] double numberInRange(const std::string& key, double fallback, double lo,
                                     double hi) const;
  [[nodiscard]] int integer(const std::string& key, int fallback) const;
  /// An optional integer that must lie in [lo, hi]; out of range fails naming the key's line
  /// and path, as numberInRange.
  [[nodiscard]] int integerInRange(const std::string& key, int fallback, int lo, int hi) const;
  [[nodiscard]] std::string string(const std::string& key, const std::string& fallback) const;
  [[nodiscard]] bool boolean(const std::string& key, bool fallback) const;

  /// Requires this node to be a map and every key to be one of `allowed`; an unknown key (a typo)
  /// is an error that lists the allowed ones.
  void allowKeys(std::initializer_list<const char*> allowed) const;

  /// Throws Error with this node's location prefixed.
  [[noreturn]] void fail(const std::string& message) const;

  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] const std::string& source() const { return source_; }
  [[nodiscard]] const YAML::Node& raw() const { return node_; }

 private:
  /// fail()s when the value is quoted (text, not the number or boolean `expected`).
  void refuseQuoted(const char* expected) const;
  YAML::Node node_;
  std::string path_;
  std::string source_;
  /// Line (0-based) errors name instead of the node's own: a key without a value is a null node
  /// that yaml-cpp places on the next line, so its key's line is used.
  int line_ = -1;
};

/// Whether a config of some kind may be `{}`: every key has a default (a rig has none).
enum class Defaults : std::uint8_t { Exist, None };
/// The whole text of a file; throws Error "cannot read <what> '<file>'" when it cannot be read,
/// and one naming it when it is a folder, holds a NUL byte (not text: a model, an HDF5 file), or
/// holds nothing but white space (a comment, or `{}`, is a choice of the defaults; nothing at all
/// is taken for a mistake).
std::string readTextFile(const std::filesystem::path& file, const std::string& what,
                         Defaults defaults = Defaults::Exist);

/// Checks that `value` lies in [lo, hi]; else fails on `node` naming `what`.
double inRange(const Node& node, double value, double lo, double hi);

}  // namespace rallies::config
