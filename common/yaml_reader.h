#pragma once
// Strict YAML reading, the one reader of every YAML file Pneuma takes
// (problem and params files, rig configs, study and sweep files).
//
// Every error is a YamlError "FILE: dotted.key: expected ..., got ... (line N)"
// followed by the source's note. The input is bounded before yaml-cpp builds
// its tree (which costs a few hundred bytes per value): a regular file of at
// most kMaxFileBytes, a single document of at most kMaxNodes nodes nested at
// most kMaxDepth deep (docs/yaml-limits.md). Numbers are plain decimals of
// magnitude at most kMaxNumberMagnitude.
#include <yaml-cpp/yaml.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace pneuma::yaml {

/// A file larger than this is refused before it is read (the largest shipped
/// file is a few kB).
inline constexpr std::uintmax_t kMaxFileBytes = 16u << 20;
/// Scalars, sequences, mappings and aliases in one document: real files have
/// at most a few thousand (a levels reference with a long schedule), and
/// yaml-cpp's tree costs a few hundred bytes per node.
inline constexpr std::size_t kMaxNodes = 100000;
/// Sequences and mappings inside one another (real files: 4).
inline constexpr int kMaxDepth = 64;
/// No physical value in these files' units comes near it; beyond it the SI
/// conversions and the sampling of references could overflow to inf.
inline constexpr double kMaxNumberMagnitude = 1e12;

struct YamlError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

/// Where text came from, for messages.
struct Source {
  std::string origin;  ///< names the file
  std::string note;    ///< appended to every message (e.g. which file named this one)
};

[[noreturn]] void Fail(const Source& src, const std::string& key, const std::string& msg,
                       const YAML::Mark& mark = YAML::Mark::null_mark());

/// Reads a regular file of at most max_bytes (a FIFO, a device or a directory
/// is refused without reading). On failure returns false and why, e.g.
/// "file too large (N bytes; <typical>)".
bool ReadTextFile(const std::filesystem::path& path, std::string& text, std::string& why,
                  const char* typical = "these files are a few kB", std::uintmax_t max_bytes = kMaxFileBytes);

/// The single document of `text`, a mapping of `what`. allow_empty: an empty
/// or comment-only text gives a null node instead of an error.
YAML::Node LoadDocument(const Source& src, const std::string& text, const char* what, bool allow_empty = false);

/// What a node holds, for "got ..." in messages.
std::string Found(const YAML::Node& n);
std::string Join(const std::vector<std::string>& v);
/// An unquoted plain decimal (no inf / nan / hex).
bool IsNumber(const YAML::Node& n);

enum class Bound { kAny, kPositive, kNonNegative };

template <class E>
using EnumTable = std::vector<std::pair<const char*, E>>;

template <class E>
const char* EnumName(const EnumTable<E>& t, E value) {
  for (const auto& [name, v] : t)
    if (v == value) return name;
  return "?";
}

struct Entry {
  std::string key;
  YAML::Node value;
  YAML::Mark mark;  ///< of the key (the value's mark is unreliable for nulls)
};

/// A mapping checked against its valid keys (unknown keys, with a
/// did-you-mean, and duplicate keys are errors); typed accessors that leave
/// the target unchanged when a key is absent and return whether it was there.
class MapReader {
 public:
  /// A null node (`section:` with nothing under it) reads as an empty mapping.
  MapReader(Source src, std::string prefix, const YAML::Node& node, const YAML::Mark& mark,
            std::vector<std::string> keys);
  /// A mapping whose keys are names the caller checks (solver names, setting names).
  static MapReader AnyKeys(Source src, std::string prefix, const YAML::Node& node, const YAML::Mark& mark,
                           const std::string& what);

  std::string Key(const std::string& k) const { return prefix_.empty() ? k : prefix_ + "." + k; }
  const Entry* Find(const std::string& k) const;
  bool Has(const std::string& k) const { return Find(k) != nullptr; }
  const std::vector<Entry>& entries() const { return entries_; }
  const Source& source() const { return src_; }
  const YAML::Mark& mark() const { return mark_; }
  [[noreturn]] void FailAt(const std::string& k, const std::string& msg) const;

  bool Number(const std::string& k, double& out, Bound b = Bound::kAny, const char* unit = "") const;
  bool Integer(const std::string& k, int& out, int lo, int hi) const;
  bool Seed(const std::string& k, std::uint64_t& out) const;
  bool String(const std::string& k, std::string& out, const char* what = "a string") const;
  bool Bool(const std::string& k, bool& out) const;
  template <class E>
  bool Enum(const std::string& k, E& out, const EnumTable<E>& t) const {
    const Entry* e = Find(k);
    if (!e) return false;
    std::vector<std::string> names;
    for (const auto& [name, value] : t) {
      if (e->value.IsScalar() && e->value.Scalar() == name) {
        out = value;
        return true;
      }
      names.push_back(name);
    }
    FailAt(k, "expected one of " + Join(names) + ", got " + Found(e->value));
  }
  /// A sequence of finite numbers.
  bool Numbers(const std::string& k, std::vector<double>& out, const char* unit) const;
  /// A non-empty sequence of scalars.
  bool Strings(const std::string& k, std::vector<std::string>& out, const char* what) const;
  std::optional<MapReader> Sub(const std::string& k, std::vector<std::string> keys) const;
  /// The same, an empty section when absent.
  MapReader SubOrEmpty(const std::string& k, std::vector<std::string> keys) const;
  std::optional<MapReader> SubAnyKeys(const std::string& k, const std::string& what) const;

 private:
  MapReader(Source src, std::string prefix, const YAML::Mark& mark);
  void Collect(const YAML::Node& node, const std::vector<std::string>* keys, const std::string& what);

  Source src_;
  std::string prefix_;
  YAML::Mark mark_;
  std::vector<Entry> entries_;
};

}  // namespace pneuma::yaml
