#include "rallies/core/config.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "rallies/core/error.hpp"

namespace rallies::config {

Node::Node(YAML::Node node, std::string path, std::string source)
    : node_(std::move(node)), path_(std::move(path)), source_(std::move(source)) {}

std::string readTextFile(const std::filesystem::path& file, const std::string& what,
                         Defaults defaults) {
  if (std::filesystem::is_directory(file))
    throw Error(what + " '" + file.string() + "' is a folder, not a file");
  std::ifstream in(file);
  if (!in) throw Error("cannot read " + what + " '" + file.string() + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  if (text.find('\0') != std::string::npos)
    throw Error(what + " '" + file.string() + "' is not a text (YAML) file");
  // A file of nothing at all is a mistake (a failed write, the wrong file), not a choice of the
  // defaults, which `{}` or a comment states.
  if (text.find_first_not_of(" \t\r\n") == std::string::npos)
    throw Error(what + " '" + file.string() + "' is empty: write its settings" +
                (defaults == Defaults::Exist ? ", or {} (or a comment) for the defaults" : ""));
  return text;
}

Node Node::loadFile(const std::filesystem::path& file) {
  return parse(readTextFile(file, "config file"), file.string());
}

namespace {

// A key given twice in one mapping: YAML forbids it, yaml-cpp keeps both and reads the first.
void rejectDuplicateKeys(const YAML::Node& node, const std::string& source) {
  if (node.IsSequence()) {
    for (const auto& child : node) rejectDuplicateKeys(child, source);
    return;
  }
  if (!node.IsMap()) return;
  std::vector<std::string> seen;
  for (auto it = node.begin(); it != node.end(); ++it) {
    if (it->first.IsScalar()) {
      const std::string key = it->first.Scalar();
      if (std::find(seen.begin(), seen.end(), key) != seen.end())
        throw Error(source + ":" + std::to_string(it->first.Mark().line + 1) + ": key '" + key +
                    "' given twice");
      seen.push_back(key);
    }
    rejectDuplicateKeys(it->second, source);
  }
}

}  // namespace

Node Node::parse(const std::string& text, const std::string& source) {
  try {
    YAML::Node root = YAML::Load(text);
    // An empty file (or one of comments only) is an empty mapping: every value its default.
    if (root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
    if (!root.IsMap()) {
      throw Error(source + ": expected a YAML mapping at the top level");
    }
    rejectDuplicateKeys(root, source);
    return Node(root, "", source);
  } catch (const YAML::Exception& e) {
    throw Error(source + ":" + std::to_string(e.mark.line + 1) + ": invalid YAML: " + e.msg);
  }
}

void Node::fail(const std::string& message) const {
  std::ostringstream os;
  os << source_;
  const int line = line_ >= 0 ? line_ : node_.Mark().line;
  if (line >= 0) os << ":" << (line + 1);
  os << ": ";
  if (!path_.empty()) os << path_ << ": ";
  os << message;
  throw Error(os.str());
}

bool Node::has(const std::string& key) const {
  return node_.IsMap() && node_[key];
}

Node Node::operator[](const std::string& key) const {
  if (!node_.IsMap()) fail("expected a mapping");
  YAML::Node child = node_[key];
  if (!child) fail("missing field '" + key + "'");
  Node out(child, path_.empty() ? key : path_ + "." + key, source_);
  if (child.IsNull()) {
    for (const auto& kv : node_) {
      if (kv.first.IsScalar() && kv.first.Scalar() == key) {
        out.line_ = kv.first.Mark().line;
        break;
      }
    }
  }
  return out;
}

std::optional<Node> Node::get(const std::string& key) const {
  if (!has(key)) return std::nullopt;
  return (*this)[key];
}

std::size_t Node::size() const {
  if (!node_.IsSequence()) fail("expected a list");
  return node_.size();
}

Node Node::at(std::size_t i) const {
  if (!node_.IsSequence()) fail("expected a list");
  if (i >= node_.size()) fail("index " + std::to_string(i) + " out of range");
  return Node(node_[i], path_ + "[" + std::to_string(i) + "]", source_);
}

// A quoted scalar is text in YAML ('851' or "851"; yaml-cpp gives it the non-specific tag "!"),
// even where it reads as a number: a value of the wrong type, refused as such.
void Node::refuseQuoted(const char* expected) const {
  if (node_.Tag() == "!")
    fail(std::string("expected ") + expected + ", got the quoted text '" + node_.Scalar() +
         "' (write it without quotes)");
}

double Node::asDouble() const {
  if (!node_.IsScalar()) fail("expected a number");
  refuseQuoted("a number");
  try {
    const double v = node_.as<double>();
    if (!std::isfinite(v)) fail("expected a finite number, got '" + node_.Scalar() + "'");
    return v;
  } catch (const YAML::Exception&) {
    fail("expected a number, got '" + node_.Scalar() + "'");
  }
}

int Node::asInt() const {
  if (!node_.IsScalar()) fail("expected an integer");
  refuseQuoted("an integer");
  try {
    return node_.as<int>();
  } catch (const YAML::Exception&) {
    fail("expected an integer, got '" + node_.Scalar() + "'");
  }
}

std::uint64_t Node::asUInt64() const {
  if (!node_.IsScalar()) fail("expected a non-negative integer");
  refuseQuoted("a non-negative integer");
  try {
    return node_.as<std::uint64_t>();
  } catch (const YAML::Exception&) {
    fail("expected a non-negative integer, got '" + node_.Scalar() + "'");
  }
}

bool Node::asBool() const {
  if (!node_.IsScalar()) fail("expected true or false");
  refuseQuoted("true or false");
  try {
    return node_.as<bool>();
  } catch (const YAML::Exception&) {
    fail("expected true or false, got '" + node_.Scalar() + "'");
  }
}

std::string Node::asString() const {
  if (!node_.IsScalar()) fail("expected a string");
  return node_.Scalar();
}

std::vector<double> Node::asDoubles(std::size_t expected) const {
  if (!node_.IsSequence()) {
    fail(expected ? "expected a list of " + std::to_string(expected) + " numbers"
                  : "expected a list of numbers");
  }
  if (expected != 0 && node_.size() != expected) {
    fail("expected " + std::to_string(expected) + " numbers, got " + std::to_string(node_.size()));
  }
  std::vector<double> out;
  out.reserve(node_.size());
  for (std::size_t i = 0; i < node_.size(); ++i) out.push_back(at(i).asDouble());
  return out;
}

Vec3 Node::asVec3() const {
  const auto v = asDoubles(3);
  return {v[0], v[1], v[2]};
}

double Node::numberInRange(const std::string& key, double fallback, double lo, double hi) const {
  const auto n = get(key);
  return n ? inRange(*n, n->asDouble(), lo, hi) : fallback;
}

double Node::number(const std::string& key, double fallback) const {
  const auto n = get(key);
  return n ? n->asDouble() : fallback;
}
int Node::integerInRange(const std::string& key, int fallback, int lo, int hi) const {
  const auto n = get(key);
  if (!n) return fallback;
  const int v = n->asInt();
  inRange(*n, v, lo, hi);
  return v;
}
int Node::integer(const std::string& key, int fallback) const {
  const auto n = get(key);
  return n ? n->asInt() : fallback;
}
std::string Node::string(const std::string& key, const std::string& fallback) const {
  const auto n = get(key);
  return n ? n->asString() : fallback;
}
bool Node::boolean(const std::string& key, bool fallback) const {
  const auto n = get(key);
  return n ? n->asBool() : fallback;
}

void Node::allowKeys(std::initializer_list<const char*> allowed) const {
  if (!node_.IsMap()) fail("expected a mapping");
  for (const auto& kv : node_) {
    const std::string key = kv.first.as<std::string>();
    bool ok = false;
    for (const char* a : allowed) ok = ok || key == a;
    if (!ok) {
      std::string list;
      for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
      Node(kv.first, path_.empty() ? key : path_ + "." + key, source_)
          .fail("unknown key '" + key + "' (allowed: " + list + ")");
    }
  }
}

double inRange(const Node& node, double value, double lo, double hi) {
  if (!(value >= lo && value <= hi)) {
    std::ostringstream os;
    os << "value " << value << " out of range [" << lo << ", " << hi << "]";
    node.fail(os.str());
  }
  return value;
}

}  // namespace rallies::config
