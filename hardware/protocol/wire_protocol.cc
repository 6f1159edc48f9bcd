#include "pneuma/hardware/protocol/wire_protocol.h"

#include <sodium.h>
#include <zlib.h>

#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

namespace pneuma {
namespace {

// Field offsets of the header (spec table).
constexpr std::size_t kOffMagic = 0;
constexpr std::size_t kOffVersion = 4;
constexpr std::size_t kOffType = 6;
constexpr std::size_t kOffSeq = 8;
constexpr std::size_t kOffNAct = 12;
constexpr std::size_t kOffFlags = 14;
constexpr std::size_t kOffTns = 16;
constexpr std::size_t kOffPayloadLen = 24;
constexpr std::size_t kOffCrc = 28;

// Little-endian by shifts, so the byte order is explicit and host-independent;
// compilers fold these into single loads/stores on little-endian targets.
void Put16(std::uint8_t* p, std::uint16_t x) {
  p[0] = static_cast<std::uint8_t>(x);
  p[1] = static_cast<std::uint8_t>(x >> 8);
}
void Put32(std::uint8_t* p, std::uint32_t x) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(x >> (8 * i));
}
void Put64(std::uint8_t* p, std::uint64_t x) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>(x >> (8 * i));
}
void PutF64(std::uint8_t* p, double x) {
  std::uint64_t bits;
  std::memcpy(&bits, &x, sizeof bits);  // bit copy: NaN payloads survive round trips
  Put64(p, bits);
}
std::uint16_t Get16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
std::uint32_t Get32(const std::uint8_t* p) {
  std::uint32_t x = 0;
  for (int i = 3; i >= 0; --i) x = (x << 8) | p[i];
  return x;
}
std::uint64_t Get64(const std::uint8_t* p) {
  std::uint64_t x = 0;
  for (int i = 7; i >= 0; --i) x = (x << 8) | p[i];
  return x;
}
double GetF64(const std::uint8_t* p) {
  const std::uint64_t bits = Get64(p);
  double x;
  std::memcpy(&x, &bits, sizeof x);
  return x;
}

// The highest type each endpoint's framing takes (driver link: 1..4).
constexpr std::uint16_t kDriverLinkMaxType = 4;
constexpr std::uint16_t kReferenceMaxType = 6;

bool NActOk(int n_act) { return n_act >= 1 && n_act <= kMaxActuators; }

bool HeaderEncodable(const Header& h) {
  return NActOk(h.n_act) && (h.flags & kReservedFlagsMask) == 0;  // bit 2 is the encoder's to set
}

// The first kAuthTagSize bytes of HMAC-SHA-256(key, data[0..size)).
void AuthTag(const AuthKey& key, const std::uint8_t* data, std::size_t size, std::uint8_t* tag) {
  crypto_auth_hmacsha256_state state;
  std::uint8_t mac[crypto_auth_hmacsha256_BYTES];
  crypto_auth_hmacsha256_init(&state, key.bytes.data(), key.size);
  crypto_auth_hmacsha256_update(&state, data, size);
  crypto_auth_hmacsha256_final(&state, mac);
  std::memcpy(tag, mac, kAuthTagSize);
  sodium_memzero(&state, sizeof state);
}

// Writes the header with crc 0; the CRC is sealed after the payload.
void PutHeader(const Header& h, MessageType type, std::size_t payload_len, std::uint8_t* out,
               const AuthKey* key) {
  Put32(out + kOffMagic, kWireMagic);
  Put16(out + kOffVersion, kWireVersion);
  Put16(out + kOffType, static_cast<std::uint16_t>(type));
  Put32(out + kOffSeq, h.seq);
  Put16(out + kOffNAct, h.n_act);
  Put16(out + kOffFlags, static_cast<std::uint16_t>(h.flags | (key ? kFlagAuthenticated : 0)));
  Put64(out + kOffTns, h.t_ns);
  Put32(out + kOffPayloadLen, static_cast<std::uint32_t>(payload_len));
  Put32(out + kOffCrc, 0);
}

// size: header + payload; capacity was checked to hold the tag too.
std::size_t Seal(std::uint8_t* out, std::size_t size, const AuthKey* key) {
  WriteDatagramCrc(out, size);
  if (!key) return size;
  AuthTag(*key, out, size, out + size);
  return size + kAuthTagSize;
}

std::size_t TagSize(const AuthKey* key) { return key ? kAuthTagSize : 0; }

// Decodes and validates everything but the payload body; expect is the type
// a typed decoder wants, or 0 for "any"; max_type is 4 on the driver link
// and 6 on the reference endpoint.
// With a key: the CRC first, then flag bit 2 and the tag (constant-time
// compare). A datagram the size of an untagged one passes to the CRC and is
// then unauthenticated, so "no tag" and "wrong tag" count alike.
DecodeResult DecodeFraming(const std::uint8_t* data, std::size_t size, std::uint16_t expect,
                           std::uint16_t max_type, Header* h, const AuthKey* key) {
  if (size < kHeaderSize) return DecodeResult::kTooShort;
  if (Get32(data + kOffMagic) != kWireMagic) return DecodeResult::kBadMagic;
  if (Get16(data + kOffVersion) != kWireVersion) return DecodeResult::kBadVersion;
  const std::uint32_t payload_len = Get32(data + kOffPayloadLen);
  // Compare in 64 bits: payload_len near 2^32 must not wrap the sum.
  const std::uint64_t body = kHeaderSize + static_cast<std::uint64_t>(payload_len);
  const bool tagged = key && static_cast<std::uint64_t>(size) == body + kAuthTagSize;
  if (static_cast<std::uint64_t>(size) != body && !tagged) return DecodeResult::kBadPayloadLength;
  const auto body_size = static_cast<std::size_t>(body);
  // Integrity before meaning: once the CRC holds, any later failure is a
  // sender bug rather than corruption, which is what the reasons should say.
  if (Get32(data + kOffCrc) != DatagramCrc(data, body_size)) return DecodeResult::kBadCrc;
  const std::uint16_t flags = Get16(data + kOffFlags);
  if (key) {
    if (!tagged || (flags & kFlagAuthenticated) == 0) return DecodeResult::kUnauthenticated;
    std::uint8_t expected[kAuthTagSize];
    AuthTag(*key, data, body_size, expected);
    if (sodium_memcmp(expected, data + body_size, kAuthTagSize) != 0)
      return DecodeResult::kUnauthenticated;
  }

  const std::uint16_t type = Get16(data + kOffType);
  if (type < 1 || type > max_type) return DecodeResult::kBadType;
  if (expect != 0 && type != expect) return DecodeResult::kBadType;
  const std::uint16_t n_act = Get16(data + kOffNAct);
  if (!NActOk(n_act)) return DecodeResult::kBadNAct;
  if ((flags & (key ? kReservedFlagsMaskWithKey : kReservedFlagsMask)) != 0)
    return DecodeResult::kReservedFlags;

  const auto message_type = static_cast<MessageType>(type);
  switch (message_type) {
    case MessageType::kState:
      if (payload_len != StatePayloadLength(n_act)) return DecodeResult::kBadPayloadLength;
      break;
    case MessageType::kCommand:
      if (payload_len != CommandPayloadLength(n_act)) return DecodeResult::kBadPayloadLength;
      break;
    case MessageType::kHello:
      if (payload_len != kHelloPayloadLength) return DecodeResult::kBadPayloadLength;
      break;
    case MessageType::kFault: {
      if (payload_len < FaultPayloadLength(0)) return DecodeResult::kBadPayloadLength;
      const std::uint16_t reason_len = Get16(data + kHeaderSize + 4);
      if (reason_len > kMaxReasonLength) return DecodeResult::kBadReasonLength;
      if (payload_len != FaultPayloadLength(reason_len)) return DecodeResult::kBadReasonLength;
      break;
    }
    case MessageType::kReference: {
      if (payload_len < kReferenceFixedLength || payload_len > kMaxReferencePayload)
        return DecodeResult::kBadPayloadLength;
      const std::uint16_t n_points = Get16(data + kHeaderSize + 2);
      if (payload_len != ReferencePayloadLength(n_points, n_act)) return DecodeResult::kBadPayloadLength;
      break;
    }
    case MessageType::kReferenceAck:
      if (payload_len != kReferenceAckPayloadLength) return DecodeResult::kBadPayloadLength;
      break;
  }
  h->type = message_type;
  h->seq = Get32(data + kOffSeq);
  h->n_act = n_act;
  h->flags = static_cast<std::uint16_t>(flags & ~kFlagAuthenticated);  // checked above; the encoder re-adds it
  h->t_ns = Get64(data + kOffTns);
  return DecodeResult::kOk;
}

// Steps back from a cut at n so it does not land inside a UTF-8 sequence.
std::size_t Utf8Boundary(std::string_view text, std::size_t n) {
  if (n >= text.size()) return text.size();
  while (n > 0 && (static_cast<unsigned char>(text[n]) & 0xC0u) == 0x80u) --n;
  return n;
}

}  // namespace

const char* DecodeResultName(DecodeResult result) {
  switch (result) {
    case DecodeResult::kOk: return "ok";
    case DecodeResult::kTooShort: return "too_short";
    case DecodeResult::kBadMagic: return "bad_magic";
    case DecodeResult::kBadVersion: return "bad_version";
    case DecodeResult::kBadPayloadLength: return "bad_payload_length";
    case DecodeResult::kBadCrc: return "bad_crc";
    case DecodeResult::kBadType: return "bad_type";
    case DecodeResult::kBadNAct: return "bad_n_act";
    case DecodeResult::kReservedFlags: return "reserved_flags";
    case DecodeResult::kBadReasonLength: return "bad_reason_length";
    case DecodeResult::kBadValid: return "bad_valid";
    case DecodeResult::kNonFiniteCommand: return "non_finite_command";
    case DecodeResult::kUnauthenticated: return "unauthenticated";
  }
  return "unknown";
}

void FaultMessage::SetReason(std::string_view text) {
  const std::size_t n = Utf8Boundary(text, kMaxReasonLength);
  if (n > 0) std::memcpy(reason.data(), text.data(), n);  // an empty view may hold nullptr
  reason_len = static_cast<std::uint16_t>(n);
}

std::uint32_t Crc32(const std::uint8_t* data, std::size_t size) {
  // zlib takes uInt lengths; feed in chunks so any size_t is safe.
  uLong crc = crc32(0L, Z_NULL, 0);
  while (size > 0) {
    const uInt chunk = size > 0x40000000u ? 0x40000000u : static_cast<uInt>(size);
    crc = crc32(crc, data, chunk);
    data += chunk;
    size -= chunk;
  }
  return static_cast<std::uint32_t>(crc);
}

std::uint32_t DatagramCrc(const std::uint8_t* data, std::size_t size) {
  static constexpr std::uint8_t kZeros[4] = {0, 0, 0, 0};
  uLong crc = crc32(0L, Z_NULL, 0);
  crc = crc32(crc, data, kOffCrc);
  crc = crc32(crc, kZeros, sizeof kZeros);
  // Datagrams are < 64 KiB, so the uInt length cannot truncate.
  crc = crc32(crc, data + kHeaderSize, static_cast<uInt>(size - kHeaderSize));
  return static_cast<std::uint32_t>(crc);
}

void WriteDatagramCrc(std::uint8_t* data, std::size_t size) {
  Put32(data + kOffCrc, DatagramCrc(data, size));
}

std::size_t EncodeState(const StateMessage& msg, std::uint8_t* out, std::size_t capacity,
                        const AuthKey* key) {
  const Header& h = msg.header;
  if (!HeaderEncodable(h)) return 0;
  const std::size_t payload_len = StatePayloadLength(h.n_act);
  const std::size_t size = kHeaderSize + payload_len;
  if (capacity < size + TagSize(key)) return 0;
  PutHeader(h, MessageType::kState, payload_len, out, key);
  std::uint8_t* p = out + kHeaderSize;
  PutF64(p, msg.p_c);
  PutF64(p + 8, msg.p_r);
  p += 16;
  for (int i = 0; i < h.n_act; ++i, p += 25) {
    PutF64(p, msg.p[i]);
    PutF64(p + 8, msg.v[i]);
    PutF64(p + 16, msg.v_dot[i]);
    p[24] = msg.valid[i] ? 1 : 0;
  }
  return Seal(out, size, key);
}

std::size_t EncodeCommand(const CommandMessage& msg, std::uint8_t* out, std::size_t capacity,
                          const AuthKey* key) {
  const Header& h = msg.header;
  if (!HeaderEncodable(h)) return 0;
  for (int i = 0; i < h.n_act; ++i)
    if (!std::isfinite(msg.u[i])) return 0;
  const std::size_t payload_len = CommandPayloadLength(h.n_act);
  const std::size_t size = kHeaderSize + payload_len;
  if (capacity < size + TagSize(key)) return 0;
  PutHeader(h, MessageType::kCommand, payload_len, out, key);
  std::uint8_t* p = out + kHeaderSize;
  Put64(p, msg.policy_age_ns);
  p += 8;
  for (int i = 0; i < h.n_act; ++i, p += 8) PutF64(p, msg.u[i]);
  return Seal(out, size, key);
}

std::size_t EncodeHello(const HelloMessage& msg, std::uint8_t* out, std::size_t capacity,
                        const AuthKey* key) {
  if (!HeaderEncodable(msg.header)) return 0;
  const std::size_t size = kHeaderSize + kHelloPayloadLength;
  if (capacity < size + TagSize(key)) return 0;
  PutHeader(msg.header, MessageType::kHello, kHelloPayloadLength, out, key);
  PutF64(out + kHeaderSize, msg.rate_hz);
  return Seal(out, size, key);
}

std::size_t EncodeFault(const FaultMessage& msg, std::uint8_t* out, std::size_t capacity,
                        const AuthKey* key) {
  if (!HeaderEncodable(msg.header) || msg.reason_len > kMaxReasonLength) return 0;
  const std::size_t payload_len = FaultPayloadLength(msg.reason_len);
  const std::size_t size = kHeaderSize + payload_len;
  if (capacity < size + TagSize(key)) return 0;
  PutHeader(msg.header, MessageType::kFault, payload_len, out, key);
  std::uint8_t* p = out + kHeaderSize;
  Put32(p, msg.code);
  Put16(p + 4, msg.reason_len);
  std::memcpy(p + 6, msg.reason.data(), msg.reason_len);
  return Seal(out, size, key);
}

std::size_t SealDatagram(std::uint8_t* data, std::size_t size, std::size_t capacity,
                         const AuthKey* key) {
  if (size < kHeaderSize || capacity < size + TagSize(key)) return 0;
  return Seal(data, size, key);
}

AuthKey MakeAuthKey(const std::uint8_t* secret, std::size_t size) {
  if (size < kMinAuthKeySize || size > kMaxAuthKeySize)
    throw std::invalid_argument("authentication key: expected " + std::to_string(kMinAuthKeySize) + ".." +
                                std::to_string(kMaxAuthKeySize) + " bytes of secret, got " +
                                std::to_string(size));
  if (sodium_init() < 0) throw std::runtime_error("libsodium failed to initialize");
  AuthKey key;
  std::memcpy(key.bytes.data(), secret, size);
  key.size = size;
  return key;
}

DecodeResult DecodeHeader(const std::uint8_t* data, std::size_t size, Header* header,
                          const AuthKey* key) {
  return DecodeFraming(data, size, 0, kDriverLinkMaxType, header, key);
}

DecodeResult DecodeReferenceHeader(const std::uint8_t* data, std::size_t size, Header* header,
                                   const AuthKey* key) {
  return DecodeFraming(data, size, 0, kReferenceMaxType, header, key);
}

DecodeResult DecodeState(const std::uint8_t* data, std::size_t size, StateMessage* out,
                         const AuthKey* key) {
  const DecodeResult r =
      DecodeFraming(data, size, static_cast<std::uint16_t>(MessageType::kState), kDriverLinkMaxType, &out->header, key);
  if (r != DecodeResult::kOk) return r;
  const std::uint8_t* p = data + kHeaderSize;
  out->p_c = GetF64(p);
  out->p_r = GetF64(p + 8);
  p += 16;
  for (int i = 0; i < out->header.n_act; ++i, p += 25) {
    if (p[24] > 1) return DecodeResult::kBadValid;
    out->p[i] = GetF64(p);
    out->v[i] = GetF64(p + 8);
    out->v_dot[i] = GetF64(p + 16);
    out->valid[i] = p[24] == 1;
  }
  return DecodeResult::kOk;
}

DecodeResult DecodeCommand(const std::uint8_t* data, std::size_t size, CommandMessage* out,
                           const AuthKey* key) {
  const DecodeResult r =
      DecodeFraming(data, size, static_cast<std::uint16_t>(MessageType::kCommand), kDriverLinkMaxType, &out->header,
                    key);
  if (r != DecodeResult::kOk) return r;
  const std::uint8_t* p = data + kHeaderSize;
  out->policy_age_ns = Get64(p);
  p += 8;
  for (int i = 0; i < out->header.n_act; ++i, p += 8) {
    out->u[i] = GetF64(p);
    if (!std::isfinite(out->u[i])) return DecodeResult::kNonFiniteCommand;
  }
  return DecodeResult::kOk;
}

DecodeResult DecodeHello(const std::uint8_t* data, std::size_t size, HelloMessage* out,
                         const AuthKey* key) {
  const DecodeResult r =
      DecodeFraming(data, size, static_cast<std::uint16_t>(MessageType::kHello), kDriverLinkMaxType, &out->header, key);
  if (r != DecodeResult::kOk) return r;
  out->rate_hz = GetF64(data + kHeaderSize);
  return DecodeResult::kOk;
}

DecodeResult DecodeFault(const std::uint8_t* data, std::size_t size, FaultMessage* out,
                         const AuthKey* key) {
  const DecodeResult r =
      DecodeFraming(data, size, static_cast<std::uint16_t>(MessageType::kFault), kDriverLinkMaxType, &out->header, key);
  if (r != DecodeResult::kOk) return r;
  const std::uint8_t* p = data + kHeaderSize;
  out->code = Get32(p);
  out->reason_len = Get16(p + 4);  // <= 200: checked by DecodeFraming
  std::memcpy(out->reason.data(), p + 6, out->reason_len);
  return DecodeResult::kOk;
}

std::size_t EncodeReference(const ReferenceMessage& msg, std::uint8_t* out, std::size_t capacity,
                            const AuthKey* key) {
  const Header& h = msg.header;
  if (!HeaderEncodable(h)) return 0;
  const std::size_t payload_len = ReferencePayloadLength(msg.n_points, h.n_act);
  if (payload_len > kMaxReferencePayload) return 0;
  const std::size_t size = kHeaderSize + payload_len;
  if (capacity < size + TagSize(key)) return 0;
  PutHeader(h, MessageType::kReference, payload_len, out, key);
  std::uint8_t* p = out + kHeaderSize;
  Put16(p, msg.mode);
  Put16(p + 2, msg.n_points);
  PutF64(p + 4, msg.t_start);
  PutF64(p + 12, msg.dt);
  p += kReferenceFixedLength;
  const std::size_t n = static_cast<std::size_t>(msg.n_points) * h.n_act;
  for (std::size_t i = 0; i < n; ++i, p += 8) PutF64(p, msg.values[i]);
  return Seal(out, size, key);
}

std::size_t EncodeReferenceAck(const ReferenceAckMessage& msg, std::uint8_t* out, std::size_t capacity,
                               const AuthKey* key) {
  if (!HeaderEncodable(msg.header)) return 0;
  const std::size_t size = kHeaderSize + kReferenceAckPayloadLength;
  if (capacity < size + TagSize(key)) return 0;
  PutHeader(msg.header, MessageType::kReferenceAck, kReferenceAckPayloadLength, out, key);
  PutF64(out + kHeaderSize, msg.t_plant);
  PutF64(out + kHeaderSize + 8, msg.t_start);
  return Seal(out, size, key);
}

DecodeResult DecodeReference(const std::uint8_t* data, std::size_t size, ReferenceMessage* out,
                             const AuthKey* key) {
  const DecodeResult r = DecodeFraming(data, size, static_cast<std::uint16_t>(MessageType::kReference),
                                       kReferenceMaxType, &out->header, key);
  if (r != DecodeResult::kOk) return r;
  const std::uint8_t* p = data + kHeaderSize;
  out->mode = Get16(p);
  out->n_points = Get16(p + 2);
  out->t_start = GetF64(p + 4);
  out->dt = GetF64(p + 12);
  p += kReferenceFixedLength;
  // The framing checked 20 + 8 * n <= 65000, so n fits values.
  const std::size_t n = static_cast<std::size_t>(out->n_points) * out->header.n_act;
  for (std::size_t i = 0; i < n; ++i, p += 8) out->values[i] = GetF64(p);
  return DecodeResult::kOk;
}

DecodeResult DecodeReferenceAck(const std::uint8_t* data, std::size_t size, ReferenceAckMessage* out,
                                const AuthKey* key) {
  const DecodeResult r = DecodeFraming(data, size, static_cast<std::uint16_t>(MessageType::kReferenceAck),
                                       kReferenceMaxType, &out->header, key);
  if (r != DecodeResult::kOk) return r;
  out->t_plant = GetF64(data + kHeaderSize);
  out->t_start = GetF64(data + kHeaderSize + 8);
  return DecodeResult::kOk;
}

bool AcceptedByController(MessageType type) {
  return type == MessageType::kHello || type == MessageType::kState ||
         type == MessageType::kFault;
}

bool AcceptedByDriver(MessageType type) {
  return type == MessageType::kHello || type == MessageType::kCommand ||
         type == MessageType::kFault;
}

FaultMessage MakeFault(std::uint32_t code, std::uint32_t seq, std::uint16_t n_act,
                       std::uint64_t t_ns, std::string_view reason) {
  FaultMessage f;
  f.header.seq = seq;
  f.header.n_act = n_act;
  f.header.t_ns = t_ns;
  f.code = code;
  f.SetReason(reason);
  return f;
}

}  // namespace pneuma
