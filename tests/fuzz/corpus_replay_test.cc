// Replays every seed and regression input under tests/fuzz/corpus/<target>/
// through the fuzz target's own function (fuzz_targets.h), in the normal
// build: a crash input added to the corpus stays fixed without clang. A
// target that breaks an invariant aborts, which fails this test.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "pneuma/hardware/protocol/wire_protocol.h"
#include "tests/fuzz/fuzz_targets.h"

namespace pneuma::fuzz {
namespace {

namespace fs = std::filesystem;

std::vector<fs::path> CorpusFiles(const std::string& target) {
  const fs::path dir = fs::path(PNEUMA_SOURCE_DIR) / "tests" / "fuzz" / "corpus" / target;
  std::vector<fs::path> files;
  if (fs::is_directory(dir))
    for (const auto& e : fs::directory_iterator(dir))
      if (e.is_regular_file()) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

std::vector<std::uint8_t> ReadBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

class CorpusReplay : public ::testing::TestWithParam<FuzzTarget> {};

TEST_P(CorpusReplay, EveryCorpusFilePassesTheTarget) {
  const FuzzTarget& t = GetParam();
  const auto files = CorpusFiles(t.name);
  // Seeds of real inputs exist for every target (the CI fuzz run starts from them).
  ASSERT_GE(files.size(), 3u) << "tests/fuzz/corpus/" << t.name << " holds too few seeds";
  for (const auto& f : files) {
    SCOPED_TRACE(f.string());
    const auto bytes = ReadBytes(f);
    // An empty vector's data() may be null; libFuzzer passes a valid pointer.
    const std::uint8_t empty = 0;
    EXPECT_EQ(t.run(bytes.empty() ? &empty : bytes.data(), bytes.size()), 0);
  }
}

// Odd inputs that every target must take: nothing, a NUL, a lone newline.
TEST_P(CorpusReplay, DegenerateInputs) {
  const FuzzTarget& t = GetParam();
  const std::uint8_t bytes[] = {0, '\n', '\r', 0xff};
  for (std::size_t n = 0; n <= sizeof bytes; ++n) EXPECT_EQ(t.run(bytes, n), 0);
}

// The wire seeds are datagrams as the encoder writes them (make_wire_seeds.py),
// so the fuzzer starts past the framing; regression inputs (regress_*) are
// not. *_auth seeds carry the fuzz key's tag (bytes 0..31, fuzz_wire.cc).
TEST(FuzzCorpus, WireSeedsAreValidDatagrams) {
  std::uint8_t secret[32];
  for (int i = 0; i < 32; ++i) secret[i] = static_cast<std::uint8_t>(i);
  const AuthKey key = MakeAuthKey(secret, sizeof secret);
  int seeds = 0, authenticated = 0;
  for (const auto& f : CorpusFiles("wire")) {
    const std::string name = f.filename().string();
    if (name.rfind("regress_", 0) == 0) continue;
    SCOPED_TRACE(f.string());
    const auto bytes = ReadBytes(f);
    const bool auth = name.find("_auth.") != std::string::npos;
    Header h;
    // reference_*: the reference endpoint's types (docs/reference-channel.md).
    const auto decode = name.rfind("reference", 0) == 0 ? DecodeReferenceHeader : DecodeHeader;
    EXPECT_EQ(decode(bytes.data(), bytes.size(), &h, auth ? &key : nullptr), DecodeResult::kOk);
    if (auth) {
      EXPECT_EQ(decode(bytes.data(), bytes.size(), &h, nullptr), DecodeResult::kBadPayloadLength);
    }
    ++seeds;
    authenticated += auth;
  }
  EXPECT_GE(seeds, 4);  // one per message type at least
  EXPECT_GE(authenticated, 3);
}

// The replay can fail: a broken invariant aborts with its message.
TEST(FuzzCheckDeathTest, AbortsOnABrokenInvariant) {
  FuzzCheck(true, "holds");
  EXPECT_DEATH(FuzzCheck(false, "the example"), "fuzz invariant broken: the example");
}

INSTANTIATE_TEST_SUITE_P(Fuzz, CorpusReplay, ::testing::ValuesIn(kFuzzTargets),
                         [](const ::testing::TestParamInfo<FuzzTarget>& info) { return std::string(info.param.name); });

}  // namespace
}  // namespace pneuma::fuzz
