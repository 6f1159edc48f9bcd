// The one strict YAML reader (common/yaml_reader.h): messages name file,
// dotted key, line, expectation and what was found; the input is bounded
// (file kind and size, nodes, nesting, documents) before a tree is built.
#include "pneuma/common/yaml_reader.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace pneuma::yaml {
namespace {

namespace fs = std::filesystem;

#define EXPECT_CONTAINS(haystack, needle) \
  EXPECT_NE(std::string(haystack).find(needle), std::string::npos) << "message: " << (haystack)

const Source kSrc{"f.yaml", " [note]"};

std::string LoadError(const std::string& text) {
  try {
    LoadDocument(kSrc, text, "test keys");
  } catch (const YamlError& e) {
    return e.what();
  }
  return "(accepted)";
}

template <class F>
std::string ErrorOf(const std::string& text, F&& read) {
  try {
    const YAML::Node doc = LoadDocument(kSrc, text, "test keys");
    read(MapReader(kSrc, "", doc, YAML::Mark::null_mark(), {"alpha", "beta", "section", "list"}));
  } catch (const YamlError& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(YamlReader, ErrorsNameFileDottedKeyLineExpectedAndGot) {
  const auto read = [](const MapReader& top) {
    double a = 0;
    top.Number("alpha", a, Bound::kPositive, "Hz");
    if (auto s = top.Sub("section", {"gamma", "delta"})) {
      int g = 0;
      s->Integer("gamma", g, 1, 10);
    }
  };
  EXPECT_EQ(ErrorOf("alpha: 2\nsection: {gamma: 3}\n", read), "(accepted)");
  EXPECT_EQ(ErrorOf("alpha: -1\n", read), "f.yaml: alpha: expected a number > 0 (Hz), got -1 (line 1) [note]");
  EXPECT_EQ(ErrorOf("alpha: 1\nsection:\n  gamma: 11\n", read),
            "f.yaml: section.gamma: expected an integer in [1, 10], got 11 (line 3) [note]");
  EXPECT_CONTAINS(ErrorOf("alpha: '2'\n", read), "got the string \"2\"");
  EXPECT_CONTAINS(ErrorOf("alpha: .inf\n", read), "expected a finite number > 0 (Hz)");
  EXPECT_CONTAINS(ErrorOf("alpha: [1]\n", read), "got a sequence");
}

TEST(YamlReader, UnknownKeysSuggestTheNearestAndListTheValidOnes) {
  const auto none = [](const MapReader&) {};
  EXPECT_EQ(ErrorOf("alpah: 1\n", none),
            "f.yaml: alpah: unknown key; did you mean 'alpha'? valid keys at the top level: alpha, beta, section, "
            "list (line 1) [note]");
  EXPECT_CONTAINS(ErrorOf("zzzzzz: 1\n", none), "zzzzzz: unknown key; valid keys at the top level");
  EXPECT_CONTAINS(ErrorOf("beta: 1\nbeta: 2\n", none), "f.yaml: beta: duplicate key (first given on line 1) (line 2)");
}

TEST(YamlReader, NumbersAreCappedInMagnitude) {
  const auto read = [](const MapReader& top) {
    double a = 0;
    top.Number("alpha", a);
  };
  EXPECT_EQ(ErrorOf("alpha: 1.0e12\n", read), "(accepted)");
  EXPECT_CONTAINS(ErrorOf("alpha: -1.0e13\n", read), "alpha: expected a finite number of magnitude at most 1e12");
}

TEST(YamlReader, OneDocumentOnly) {
  EXPECT_CONTAINS(LoadError("a: 1\n---\nb: 2\n"), "f.yaml: expected one YAML document, got 2");
  EXPECT_CONTAINS(LoadError(",A"), "f.yaml: malformed YAML at line 1, column 1");
  EXPECT_CONTAINS(LoadError(""), "f.yaml: empty document: expected a mapping of test keys");
  EXPECT_CONTAINS(LoadError("- 1\n"), "expected a mapping of test keys at the top level, got a sequence");
  EXPECT_TRUE(LoadDocument(kSrc, "# only a comment\n", "x", /*allow_empty=*/true).IsNull());
}

TEST(YamlReader, NodeCountIsBoundedBeforeTheTreeIsBuilt) {
  std::string at_limit = "list: [";
  for (std::size_t i = 0; i + 4 < kMaxNodes; ++i) at_limit += "1,";
  at_limit += "1]\n";  // the mapping, the key, the sequence and kMaxNodes - 3 items
  EXPECT_EQ(LoadError(at_limit), "(accepted)");
  const std::string over = "list: [1," + at_limit.substr(7);
  const std::string e = LoadError(over);
  EXPECT_CONTAINS(e, "f.yaml: YAML too large at line 1: expected at most 100000 values, sequences and mappings");
  EXPECT_CONTAINS(e, "[note]");
}

TEST(YamlReader, NestingIsBounded) {
  const auto nested = [](int depth) { return "a: " + std::string(depth - 1, '[') + std::string(depth - 1, ']') + "\n"; };
  EXPECT_EQ(LoadError(nested(kMaxDepth)), "(accepted)");
  EXPECT_CONTAINS(LoadError(nested(kMaxDepth + 1)), "f.yaml: YAML nested too deep at line 1: expected at most 64 levels");
  // Far beyond yaml-cpp's own recursion: refused, not a stack overflow.
  EXPECT_CONTAINS(LoadError(nested(200000)), "nested too deep");
}

class TempDir {
 public:
  TempDir() : path_(fs::temp_directory_path() / ("pneuma_yaml_reader_" + std::to_string(::getpid()))) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

TEST(YamlReader, ReadsRegularFilesOnlyAndCapsTheirSize) {
  TempDir dir;
  std::string text, why;
  const fs::path ok = dir.path() / "ok.yaml";
  std::ofstream(ok) << "a: 1\n";
  ASSERT_TRUE(ReadTextFile(ok, text, why)) << why;
  EXPECT_EQ(text, "a: 1\n");

  EXPECT_FALSE(ReadTextFile(dir.path() / "missing.yaml", text, why));
  EXPECT_EQ(why, "no such file");
  EXPECT_FALSE(ReadTextFile(dir.path(), text, why));
  EXPECT_EQ(why, "it is a directory, not a file");
  // A FIFO without a writer and an endless device: refused at once, never read.
  const fs::path fifo = dir.path() / "fifo.yaml";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_FALSE(ReadTextFile(fifo, text, why));
  EXPECT_EQ(why, "not a regular file");
  EXPECT_FALSE(ReadTextFile("/dev/zero", text, why));
  EXPECT_EQ(why, "not a regular file");
  // Larger than the cap: refused from its size (a sparse file, nothing is read).
  const fs::path big = dir.path() / "big.yaml";
  std::ofstream(big).close();
  fs::resize_file(big, kMaxFileBytes + 1);
  EXPECT_FALSE(ReadTextFile(big, text, why, "these are small"));
  EXPECT_EQ(why, "file too large (16777217 bytes, at most 16777216; these are small)");
  fs::resize_file(big, 10);
  EXPECT_FALSE(ReadTextFile(big, text, why, "tiny", 9));
}

}  // namespace
}  // namespace pneuma::yaml
