// Authentication of the wire protocol (spec "Authentication (optional)"):
// the tag, the CRC-then-tag order, flag bit 2, the key file rules, and the
// session's drops (unauthenticated, replayed HELLO), all without sockets.
#include <gtest/gtest.h>
#include <sodium.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "pneuma/hardware/protocol/key_file.h"
#include "pneuma/hardware/protocol/protocol_session.h"
#include "pneuma/hardware/protocol/wire_protocol.h"

namespace pneuma {
namespace {

using Bytes = std::vector<std::uint8_t>;
namespace fs = std::filesystem;

AuthKey Key(std::uint8_t fill = 7) {
  std::uint8_t secret[32];
  for (int i = 0; i < 32; ++i) secret[i] = static_cast<std::uint8_t>(fill + i);
  return MakeAuthKey(secret, sizeof secret);
}

Bytes HelloBytes(std::uint64_t t_ns, const AuthKey* key, std::uint32_t seq = 1) {
  HelloMessage m;
  m.header.seq = seq;
  m.header.n_act = 2;
  m.header.t_ns = t_ns;
  m.rate_hz = 100;
  Bytes b(kMaxWireDatagramSize);
  b.resize(EncodeHello(m, b.data(), b.size(), key));
  return b;
}

Bytes StateBytes(std::uint32_t seq, const AuthKey* key) {
  StateMessage m;
  m.header.seq = seq;
  m.header.n_act = 2;
  m.header.t_ns = 1000 * seq;
  m.p_c = 6e5;
  m.p_r = 1e5;
  for (int i = 0; i < 2; ++i) {
    m.p[i] = 2e5;
    m.v[i] = 1e-5;
    m.valid[i] = true;
  }
  Bytes b(kMaxWireDatagramSize);
  b.resize(EncodeState(m, b.data(), b.size(), key));
  return b;
}

TEST(WireAuth, TheTagIsTheFirst16BytesOfHmacSha256OverTheSealedHeaderAndPayload) {
  const AuthKey key = Key();
  const Bytes b = HelloBytes(5, &key);
  ASSERT_EQ(b.size(), kHeaderSize + kHelloPayloadLength + kAuthTagSize);
  EXPECT_EQ(b[14] & kFlagAuthenticated, kFlagAuthenticated);
  // payload_len counts the payload only.
  EXPECT_EQ(b[24], kHelloPayloadLength);
  // The CRC covers header + payload (crc field zeroed), not the tag.
  EXPECT_EQ(DatagramCrc(b.data(), b.size() - kAuthTagSize),
            static_cast<std::uint32_t>(b[28] | b[29] << 8 | b[30] << 16 | static_cast<std::uint32_t>(b[31]) << 24));
  std::uint8_t mac[crypto_auth_hmacsha256_BYTES];
  crypto_auth_hmacsha256_state st;
  crypto_auth_hmacsha256_init(&st, key.bytes.data(), key.size);
  crypto_auth_hmacsha256_update(&st, b.data(), b.size() - kAuthTagSize);
  crypto_auth_hmacsha256_final(&st, mac);
  EXPECT_EQ(Bytes(mac, mac + kAuthTagSize), Bytes(b.end() - kAuthTagSize, b.end()));
  HelloMessage out;
  ASSERT_EQ(DecodeHello(b.data(), b.size(), &out, &key), DecodeResult::kOk);
  EXPECT_EQ(out.header.t_ns, 5u);
  EXPECT_EQ(out.header.flags, 0u) << "bit 2 checked, then cleared";
}

TEST(WireAuth, WithAKeyMissingOrWrongTagsAreUnauthenticatedAfterTheCrc) {
  const AuthKey key = Key(), other = Key(99);
  StateMessage s;
  // No tag (an unauthenticated sender), a wrong key, a flipped tag bit.
  EXPECT_EQ(DecodeState(StateBytes(1, nullptr).data(), StateBytes(1, nullptr).size(), &s, &key),
            DecodeResult::kUnauthenticated);
  Bytes b = StateBytes(1, &other);
  EXPECT_EQ(DecodeState(b.data(), b.size(), &s, &key), DecodeResult::kUnauthenticated);
  b = StateBytes(1, &key);
  b.back() ^= 1;
  EXPECT_EQ(DecodeState(b.data(), b.size(), &s, &key), DecodeResult::kUnauthenticated);
  // A tag but no flag bit 2 (resealed CRC, so only the flag is wrong).
  b = StateBytes(1, &key);
  b[14] &= static_cast<std::uint8_t>(~kFlagAuthenticated);
  WriteDatagramCrc(b.data(), b.size() - kAuthTagSize);
  EXPECT_EQ(DecodeState(b.data(), b.size(), &s, &key), DecodeResult::kUnauthenticated);
  // The CRC is checked first: a corrupted payload is bad_crc, not unauthenticated.
  b = StateBytes(1, &key);
  b[40] ^= 0x10;
  EXPECT_EQ(DecodeState(b.data(), b.size(), &s, &key), DecodeResult::kBadCrc);
  // Without a key, bit 2 is reserved (and a tagged datagram has the wrong length).
  b = StateBytes(1, &key);
  EXPECT_EQ(DecodeState(b.data(), b.size(), &s), DecodeResult::kBadPayloadLength);
  b.resize(b.size() - kAuthTagSize);
  EXPECT_EQ(DecodeState(b.data(), b.size(), &s), DecodeResult::kReservedFlags);
  // Reserved bits 3..15 stay reserved with a key.
  b = StateBytes(1, &key);
  b[14] |= 1u << 3;
  EXPECT_EQ(SealDatagram(b.data(), b.size() - kAuthTagSize, b.size(), &key), b.size());
  EXPECT_EQ(DecodeState(b.data(), b.size(), &s, &key), DecodeResult::kReservedFlags);
  EXPECT_STREQ(DecodeResultName(DecodeResult::kUnauthenticated), "unauthenticated");
}

TEST(WireAuth, KeysOutsideTheSizeRangeAreRefused) {
  std::uint8_t secret[600] = {};
  EXPECT_THROW(MakeAuthKey(secret, 31), std::invalid_argument);
  EXPECT_THROW(MakeAuthKey(secret, 513), std::invalid_argument);
  EXPECT_EQ(MakeAuthKey(secret, 32).size, 32u);
}

class KeyFileTest : public ::testing::Test {
 protected:
  KeyFileTest() : dir_(fs::temp_directory_path() / ("pneuma_key_" + std::to_string(::getpid()))) {
    fs::create_directories(dir_);
  }
  ~KeyFileTest() override { fs::remove_all(dir_); }
  std::string Write(const std::string& name, const std::string& text, mode_t mode = 0600) {
    const std::string path = (dir_ / name).string();
    std::ofstream(path, std::ios::binary) << text;
    ::chmod(path.c_str(), mode);
    return path;
  }
  static std::string Error(const std::string& path) {
    try {
      LoadKeyFile(path);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  }
  fs::path dir_;
};

TEST_F(KeyFileTest, HexAndRawSecretsLoad) {
  const std::string hex(64, 'a');
  const AuthKey k = LoadKeyFile(Write("hex", hex + "\n"));
  ASSERT_EQ(k.size, 32u);
  EXPECT_EQ(k.bytes[0], 0xAA);
  const AuthKey raw = LoadKeyFile(Write("raw", std::string(40, '\x01') + "zz"));
  EXPECT_EQ(raw.size, 42u);
  // The same secret as hex and raw gives the same tags.
  const AuthKey same = LoadKeyFile(Write("same", std::string(32, '\xAA')));
  EXPECT_EQ(HelloBytes(1, &k), HelloBytes(1, &same));
}

TEST_F(KeyFileTest, BadKeyFilesAreRefusedNamingTheFileAndTheProblem) {
  const std::string open = Write("open", std::string(64, 'a'), 0644);
  std::string e = Error(open);
  EXPECT_NE(e.find(open), std::string::npos) << e;
  EXPECT_NE(e.find("mode 0644"), std::string::npos) << e;
  EXPECT_NE(e.find("chmod 600"), std::string::npos) << e;
  EXPECT_NE(Error(Write("group", std::string(64, 'a'), 0640)).find("mode 0640"), std::string::npos);
  EXPECT_NE(Error(Write("short_hex", std::string(62, 'a'))).find("62 digits"), std::string::npos);
  EXPECT_NE(Error(Write("short_raw", "secret")).find("6 bytes of raw secret"), std::string::npos);
  EXPECT_NE(Error(Write("big", std::string(4096, 'x'))).find("at most"), std::string::npos);
  EXPECT_NE(Error((dir_ / "missing").string()).find("cannot open"), std::string::npos);
  EXPECT_NE(Error(dir_.string()).find("not a regular file"), std::string::npos);
}

// The session with a key: unauthenticated datagrams are dropped, counted and
// never answered; a replayed HELLO cannot restart the live run.
TEST(SessionAuth, UnauthenticatedDatagramsAreDroppedCountedAndNeverAnswered) {
  const AuthKey key = Key(), other = Key(42);
  SessionSettings st;
  st.n_act = 2;
  st.key = &key;
  ProtocolSession session(st);
  const PeerAddress driver{kLoopbackIp, 40000}, stranger{kLoopbackIp, 40001};
  std::int64_t now = 0;
  for (const Bytes& b : {HelloBytes(1, nullptr), HelloBytes(1, &other), StateBytes(1, nullptr)}) {
    const SessionAction a = session.Handle(b.data(), b.size(), stranger, now += 1000);
    EXPECT_EQ(a.drop, DropReason::kUnauthenticated);
    EXPECT_FALSE(a.send_fault);
    EXPECT_EQ(a.reply, SessionReply::kNone);
  }
  // Junk is not answered either under a key (its source is unknown).
  const std::uint8_t junk[3] = {1, 2, 3};
  EXPECT_FALSE(session.Handle(junk, sizeof junk, stranger, now += 1000).send_fault);
  EXPECT_EQ(session.counters().unauthenticated, 3u);
  EXPECT_FALSE(session.in_run());
  Bytes b = HelloBytes(10, &key);
  EXPECT_TRUE(session.Handle(b.data(), b.size(), driver, now += 1000).new_run);
  b = StateBytes(1, &key);
  EXPECT_EQ(session.Handle(b.data(), b.size(), driver, now += 1000).reply, SessionReply::kCommand);
  b = StateBytes(2, nullptr);  // the peer's own address, no tag
  EXPECT_EQ(session.Handle(b.data(), b.size(), driver, now += 1000).drop, DropReason::kUnauthenticated);
  EXPECT_EQ(session.latest_state().header.seq, 1u);
}

TEST(SessionAuth, AReplayedHelloCannotRestartTheLiveRun) {
  const AuthKey key = Key();
  SessionSettings st;
  st.n_act = 2;
  st.key = &key;
  ProtocolSession session(st);
  const PeerAddress driver{kLoopbackIp, 40000};
  const Bytes hello = HelloBytes(5000, &key);
  std::int64_t now = 0;
  ASSERT_TRUE(session.Handle(hello.data(), hello.size(), driver, now += 1000).new_run);
  Bytes s = StateBytes(1, &key);
  session.Handle(s.data(), s.size(), driver, now += 1000);
  // The same HELLO again (captured and replayed), or an older one: dropped.
  SessionAction a = session.Handle(hello.data(), hello.size(), driver, now += 1000);
  EXPECT_FALSE(a.new_run);
  EXPECT_EQ(a.drop, DropReason::kReplayedHello);
  EXPECT_EQ(a.reply, SessionReply::kNone);
  const Bytes older = HelloBytes(4000, &key);
  EXPECT_FALSE(session.Handle(older.data(), older.size(), driver, now += 1000).new_run);
  EXPECT_EQ(session.counters().replayed_hellos, 2u);
  EXPECT_TRUE(session.has_state());
  // A newer HELLO of the peer's restarts it, as without a key.
  const Bytes newer = HelloBytes(6000, &key);
  EXPECT_TRUE(session.Handle(newer.data(), newer.size(), driver, now += 1000).new_run);
}

}  // namespace
}  // namespace pneuma
