#include "pneuma/common/yaml_reader.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fmt/format.h>
#include <yaml-cpp/eventhandler.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>
#include <string_view>
#include <system_error>

namespace pneuma::yaml {
namespace {

std::string LineOf(const YAML::Mark& m) { return m.line >= 0 ? fmt::format(" (line {})", m.line + 1) : ""; }

bool IsQuoted(const YAML::Node& n) {
  const std::string& tag = n.Tag();
  return tag == "!" || tag == "tag:yaml.org,2002:str";
}

std::string Shorten(std::string s) {
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  for (char& ch : s)
    if (static_cast<unsigned char>(ch) < 0x20) ch = ' ';
  return s;
}

std::size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      const bool same = std::tolower(static_cast<unsigned char>(a[i - 1])) ==
                        std::tolower(static_cast<unsigned char>(b[j - 1]));
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (same ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

// ---- scalars -----------------------------------------------------------------

bool IsDigits(std::string_view s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char ch) { return ch >= '0' && ch <= '9'; });
}

/// [-+]?(digits(.digits*)?|.digits)([eE][-+]?digits)?, the YAML 1.2 core float without inf/nan.
bool IsDecimal(std::string_view s) {
  if (!s.empty() && (s[0] == '-' || s[0] == '+')) s.remove_prefix(1);
  const std::size_t e = s.find_first_of("eE");
  std::string_view mant = s.substr(0, e);
  if (e != std::string_view::npos) {
    std::string_view ex = s.substr(e + 1);
    if (!ex.empty() && (ex[0] == '-' || ex[0] == '+')) ex.remove_prefix(1);
    if (!IsDigits(ex)) return false;
  }
  const std::size_t dot = mant.find('.');
  if (dot == std::string_view::npos) return IsDigits(mant);
  const std::string_view ip = mant.substr(0, dot), fp = mant.substr(dot + 1);
  if (ip.empty()) return IsDigits(fp);
  return IsDigits(ip) && (fp.empty() || IsDigits(fp));
}

bool IsYamlInfNan(std::string_view s) {
  if (!s.empty() && (s[0] == '-' || s[0] == '+')) s.remove_prefix(1);
  return s == ".inf" || s == ".Inf" || s == ".INF" || s == ".nan" || s == ".NaN" || s == ".NAN";
}

std::string Expectation(Bound b, const char* unit, bool finite) {
  std::string s = finite ? "a finite number" : "a number";
  if (b == Bound::kPositive) s += " > 0";
  if (b == Bound::kNonNegative) s += " >= 0";
  if (unit && *unit) s += fmt::format(" ({})", unit);
  return s;
}

double ParseNumber(const Source& c, const std::string& key, const YAML::Node& n, const YAML::Mark& mark, Bound b,
                   const char* unit) {
  const auto fail = [&](bool finite) { Fail(c, key, "expected " + Expectation(b, unit, finite) + ", got " + Found(n), mark); };
  if (!n.IsScalar() || IsQuoted(n)) fail(false);
  std::string_view s = n.Scalar();
  if (IsYamlInfNan(s)) fail(true);
  if (!IsDecimal(s)) fail(false);
  if (s[0] == '+') s.remove_prefix(1);
  double v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size() || !std::isfinite(v)) fail(true);
  if (std::abs(v) > kMaxNumberMagnitude)
    Fail(c, key, fmt::format("expected {} of magnitude at most 1e12, got {}", Expectation(b, unit, true), Found(n)), mark);
  if ((b == Bound::kPositive && !(v > 0)) || (b == Bound::kNonNegative && !(v >= 0))) fail(false);
  return v;
}

std::int64_t ParseInteger(const Source& c, const std::string& key, const YAML::Node& n, const YAML::Mark& mark,
                          std::int64_t lo, std::int64_t hi) {
  const std::string expect = hi == std::numeric_limits<std::int64_t>::max()
                                 ? fmt::format("an integer >= {}", lo)
                                 : fmt::format("an integer in [{}, {}]", lo, hi);
  const auto fail = [&] { Fail(c, key, "expected " + expect + ", got " + Found(n), mark); };
  if (!n.IsScalar() || IsQuoted(n)) fail();
  std::string_view s = n.Scalar();
  if (!s.empty() && s[0] == '+') s.remove_prefix(1);
  const std::string_view digits = (!s.empty() && s[0] == '-') ? s.substr(1) : s;
  if (!IsDigits(digits)) fail();
  std::int64_t v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size() || v < lo || v > hi) fail();
  return v;
}

std::uint64_t ParseSeed(const Source& c, const std::string& key, const YAML::Node& n, const YAML::Mark& mark) {
  const auto fail = [&] { Fail(c, key, "expected an integer in [0, 2^64 - 1], got " + Found(n), mark); };
  if (!n.IsScalar() || IsQuoted(n)) fail();
  std::string_view s = n.Scalar();
  if (!s.empty() && s[0] == '+') s.remove_prefix(1);
  if (!IsDigits(s)) fail();
  std::uint64_t v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size()) fail();
  return v;
}

// ---- bounded parse -------------------------------------------------------------

/// Counts documents, nodes and nesting on yaml-cpp's event stream (no tree is
/// built) and stops the parse as soon as a limit is passed.
class Bounds final : public YAML::EventHandler {
 public:
  explicit Bounds(const Source& src) : src_(src) {}
  std::vector<YAML::Mark> starts;  ///< of each document

  void OnDocumentStart(const YAML::Mark& mark) override { starts.push_back(mark); }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& m, YAML::anchor_t) override { Node(m); }
  void OnAlias(const YAML::Mark& m, YAML::anchor_t) override { Node(m); }
  void OnScalar(const YAML::Mark& m, const std::string&, YAML::anchor_t, const std::string&) override { Node(m); }
  void OnSequenceStart(const YAML::Mark& m, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {
    Open(m);
  }
  void OnSequenceEnd() override { --depth_; }
  void OnMapStart(const YAML::Mark& m, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {
    Open(m);
  }
  void OnMapEnd() override { --depth_; }

 private:
  void Node(const YAML::Mark& m) {
    if (++nodes_ > kMaxNodes)
      throw YamlError(fmt::format("{}: YAML too large at line {}: expected at most {} values, sequences and mappings "
                                  "in one file (docs/yaml-limits.md), got more{}",
                                  src_.origin, m.line + 1, kMaxNodes, src_.note));
  }
  void Open(const YAML::Mark& m) {
    Node(m);
    if (++depth_ > kMaxDepth)
      throw YamlError(fmt::format("{}: YAML nested too deep at line {}: expected at most {} levels of sequences and "
                                  "mappings (docs/yaml-limits.md), got more{}",
                                  src_.origin, m.line + 1, kMaxDepth, src_.note));
  }

  const Source& src_;
  std::size_t nodes_ = 0;
  int depth_ = 0;
};

[[noreturn]] void FailMalformed(const Source& c, const YAML::Mark& mark, const std::string& msg) {
  throw YamlError(
      fmt::format("{}: malformed YAML at line {}, column {}: {}{}", c.origin, mark.line + 1, mark.column + 1, msg, c.note));
}

}  // namespace

[[noreturn]] void Fail(const Source& c, const std::string& key, const std::string& msg, const YAML::Mark& mark) {
  throw YamlError(fmt::format("{}: {}{}{}{}", c.origin, key.empty() ? "" : key + ": ", msg, LineOf(mark), c.note));
}

std::string Found(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Null:
      return "nothing (null)";
    case YAML::NodeType::Scalar:
      return IsQuoted(n) ? fmt::format("the string \"{}\"", Shorten(n.Scalar())) : Shorten(n.Scalar());
    case YAML::NodeType::Sequence:
      return "a sequence";
    case YAML::NodeType::Map:
      return "a mapping";
    case YAML::NodeType::Undefined:
      break;
  }
  return "nothing";
}

std::string Join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

bool IsNumber(const YAML::Node& n) { return n.IsScalar() && !IsQuoted(n) && IsDecimal(n.Scalar()); }

bool ReadTextFile(const std::filesystem::path& path, std::string& text, std::string& why, const char* typical,
                  std::uintmax_t max_bytes) {
  // O_NONBLOCK: opening a FIFO must not wait for a writer; fstat on the open
  // descriptor then decides (no window between the check and the read).
  const int fd = ::open(path.c_str(), O_RDONLY | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    why = err == ENOENT ? "no such file" : err == EACCES ? "cannot open it (permission denied)" : std::strerror(err);
    return false;
  }
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    why = std::strerror(errno);
    return false;
  }
  if (S_ISDIR(st.st_mode)) {
    why = "it is a directory, not a file";
    return false;
  }
  if (!S_ISREG(st.st_mode)) {
    why = "not a regular file";
    return false;
  }
  if (static_cast<std::uintmax_t>(st.st_size) > max_bytes) {
    why = fmt::format("file too large ({} bytes, at most {}; {})", st.st_size, max_bytes, typical);
    return false;
  }
  std::string buf(static_cast<std::size_t>(st.st_size), '\0');
  std::size_t got = 0;
  // Read at most max_bytes even if the file grows meanwhile.
  while (got < buf.size()) {
    const ssize_t n = ::read(fd, buf.data() + got, buf.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      why = fmt::format("read error: {}", std::strerror(errno));
      return false;
    }
    if (n == 0) break;
    got += static_cast<std::size_t>(n);
  }
  buf.resize(got);
  text = std::move(buf);
  return true;
}

YAML::Node LoadDocument(const Source& c, const std::string& text, const char* what, bool allow_empty) {
  YAML::Node doc;
  std::size_t n_docs = 0;
  try {
    // One event pass first: it bounds the input before a tree is built, and
    // counts the documents without YAML::LoadAll, which never returns on some
    // malformed text in yaml-cpp 0.7 (e.g. ",A": a token that starts no node
    // is not consumed, so every further "document" is an empty one at the
    // same place; fixed upstream after 0.7, pull request 1319). Only the
    // first document is built.
    std::istringstream in(text);
    YAML::Parser parser(in);
    Bounds b(c);
    while (parser.HandleNextDocument(b)) {
      const std::size_t n = b.starts.size();
      if (n >= 2 && b.starts[n - 1].pos == b.starts[n - 2].pos)
        FailMalformed(c, b.starts[n - 1], "unexpected token (it starts no value)");
    }
    n_docs = b.starts.size();
    if (n_docs == 1) doc = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    FailMalformed(c, e.mark, e.msg);
  } catch (const YAML::Exception& e) {
    throw YamlError(fmt::format("{}: malformed YAML: {}{}", c.origin, e.what(), c.note));
  }
  if (n_docs > 1)
    throw YamlError(fmt::format("{}: expected one YAML document, got {} (separated by ---){}", c.origin, n_docs, c.note));
  if (n_docs == 0 || doc.IsNull()) {
    if (allow_empty) return YAML::Node(YAML::NodeType::Null);
    throw YamlError(fmt::format("{}: empty document: expected a mapping of {}{}", c.origin, what, c.note));
  }
  if (!doc.IsMap())
    throw YamlError(
        fmt::format("{}: expected a mapping of {} at the top level, got {}{}", c.origin, what, Found(doc), c.note));
  return doc;
}

// ---- MapReader -------------------------------------------------------------------

MapReader::MapReader(Source src, std::string prefix, const YAML::Mark& mark)
    : src_(std::move(src)), prefix_(std::move(prefix)), mark_(mark) {}

MapReader::MapReader(Source src, std::string prefix, const YAML::Node& node, const YAML::Mark& mark,
                     std::vector<std::string> keys)
    : MapReader(std::move(src), std::move(prefix), mark) {
  Collect(node, &keys, "keys " + Join(keys));
}

MapReader MapReader::AnyKeys(Source src, std::string prefix, const YAML::Node& node, const YAML::Mark& mark,
                             const std::string& what) {
  MapReader r(std::move(src), std::move(prefix), mark);
  r.Collect(node, nullptr, what);
  return r;
}

void MapReader::Collect(const YAML::Node& node, const std::vector<std::string>* keys, const std::string& what) {
  if (node.IsNull()) return;  // `section:` with nothing under it: no overrides
  if (!node.IsMap()) Fail(src_, prefix_, fmt::format("expected a mapping with {}, got {}", what, Found(node)), mark_);
  const std::string where = prefix_.empty() ? "the top level" : prefix_;
  for (auto it = node.begin(); it != node.end(); ++it) {
    const YAML::Node k = it->first;
    if (!k.IsScalar()) Fail(src_, prefix_, "expected a key name, got " + Found(k) + " as a key", k.Mark());
    const std::string name = k.Scalar();
    if (keys && std::find(keys->begin(), keys->end(), name) == keys->end()) {
      std::string hint;
      std::size_t best = 3;
      for (const auto& valid : *keys) {
        const std::size_t d = EditDistance(name, valid);
        if (d < best && d < std::min(name.size(), valid.size())) best = d, hint = fmt::format("did you mean '{}'? ", valid);
      }
      Fail(src_, Key(name), fmt::format("unknown key; {}valid keys at {}: {}", hint, where, Join(*keys)), k.Mark());
    }
    for (const Entry& e : entries_)
      if (e.key == name) Fail(src_, Key(name), fmt::format("duplicate key (first given on line {})", e.mark.line + 1), k.Mark());
    entries_.push_back({name, it->second, k.Mark()});
  }
}

const Entry* MapReader::Find(const std::string& k) const {
  for (const Entry& e : entries_)
    if (e.key == k) return &e;
  return nullptr;
}

void MapReader::FailAt(const std::string& k, const std::string& msg) const {
  const Entry* e = Find(k);
  Fail(src_, Key(k), msg, e ? e->mark : mark_);
}

bool MapReader::Number(const std::string& k, double& out, Bound b, const char* unit) const {
  const Entry* e = Find(k);
  if (e) out = ParseNumber(src_, Key(k), e->value, e->mark, b, unit);
  return e;
}

bool MapReader::Integer(const std::string& k, int& out, int lo, int hi) const {
  const Entry* e = Find(k);
  if (e) out = static_cast<int>(ParseInteger(src_, Key(k), e->value, e->mark, lo, hi));
  return e;
}

bool MapReader::Seed(const std::string& k, std::uint64_t& out) const {
  const Entry* e = Find(k);
  if (e) out = ParseSeed(src_, Key(k), e->value, e->mark);
  return e;
}

bool MapReader::String(const std::string& k, std::string& out, const char* what) const {
  const Entry* e = Find(k);
  if (!e) return false;
  if (!e->value.IsScalar()) Fail(src_, Key(k), fmt::format("expected {}, got {}", what, Found(e->value)), e->mark);
  out = e->value.Scalar();
  return true;
}

bool MapReader::Bool(const std::string& k, bool& out) const {
  const Entry* e = Find(k);
  if (!e) return false;
  if (e->value.IsScalar() && !IsQuoted(e->value)) {
    const std::string& s = e->value.Scalar();
    if (s == "true" || s == "True" || s == "TRUE") return out = true, true;
    if (s == "false" || s == "False" || s == "FALSE") return out = false, true;
  }
  Fail(src_, Key(k), "expected true or false, got " + Found(e->value), e->mark);
}

bool MapReader::Numbers(const std::string& k, std::vector<double>& out, const char* unit) const {
  const Entry* e = Find(k);
  if (!e) return false;
  if (!e->value.IsSequence())
    Fail(src_, Key(k), fmt::format("expected a sequence of numbers ({}), got {}", unit, Found(e->value)), e->mark);
  std::vector<double> v;
  for (std::size_t i = 0; i < e->value.size(); ++i) {
    const YAML::Node item = e->value[i];
    const YAML::Mark m = item.Mark().line >= 0 ? item.Mark() : e->mark;
    v.push_back(ParseNumber(src_, fmt::format("{}[{}]", Key(k), i), item, m, Bound::kAny, unit));
  }
  out = std::move(v);
  return true;
}

bool MapReader::Strings(const std::string& k, std::vector<std::string>& out, const char* what) const {
  const Entry* e = Find(k);
  if (!e) return false;
  if (!e->value.IsSequence())
    Fail(src_, Key(k), fmt::format("expected a list of {}, got {}", what, Found(e->value)), e->mark);
  std::vector<std::string> v;
  for (std::size_t i = 0; i < e->value.size(); ++i) {
    const YAML::Node item = e->value[i];
    const YAML::Mark m = item.Mark().line >= 0 ? item.Mark() : e->mark;
    if (!item.IsScalar())
      Fail(src_, fmt::format("{}[{}]", Key(k), i), fmt::format("expected {}, got {}", what, Found(item)), m);
    v.push_back(item.Scalar());
  }
  if (v.empty()) Fail(src_, Key(k), fmt::format("expected a non-empty list of {}, got an empty one", what), e->mark);
  out = std::move(v);
  return true;
}

std::optional<MapReader> MapReader::Sub(const std::string& k, std::vector<std::string> keys) const {
  const Entry* e = Find(k);
  if (!e) return std::nullopt;
  return MapReader(src_, Key(k), e->value, e->mark, std::move(keys));
}

MapReader MapReader::SubOrEmpty(const std::string& k, std::vector<std::string> keys) const {
  if (auto s = Sub(k, keys)) return std::move(*s);
  return MapReader(src_, Key(k), mark_);
}

std::optional<MapReader> MapReader::SubAnyKeys(const std::string& k, const std::string& what) const {
  const Entry* e = Find(k);
  if (!e) return std::nullopt;
  return AnyKeys(src_, Key(k), e->value, e->mark, what);
}

}  // namespace pneuma::yaml
