#pragma once
// Driver <-> controller wire protocol, version 1 (docs/wire-protocol.md):
// pure encode / decode of datagrams, no I/O. Every message has fixed
// capacity, so decoding never allocates and never sizes anything from a
// packet field.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

namespace pneuma {

inline constexpr std::uint32_t kWireMagic = 0x314D4E50u;  ///< bytes "PNM1" on the wire
inline constexpr std::uint16_t kWireVersion = 1;
inline constexpr std::size_t kHeaderSize = 32;          ///< bytes
inline constexpr int kMaxActuators = 64;                ///< n_act is 1..64
inline constexpr std::size_t kMaxReasonLength = 200;    ///< FAULT reason bytes

/// Header flag bits. Bit 2 means "authenticated" and is set only with a key
/// (without one it is reserved like bits 3..15, which must be 0).
inline constexpr std::uint16_t kStateFlagSafeMode = 1u << 0;       ///< driver watchdog fired
inline constexpr std::uint16_t kStateFlagStale = 1u << 1;          ///< a sensor did not refresh
inline constexpr std::uint16_t kCommandFlagSafeValue = 1u << 0;    ///< some actuator gets u_safe
inline constexpr std::uint16_t kCommandFlagPastHorizon = 1u << 1;  ///< policy ran past its horizon
inline constexpr std::uint16_t kFlagAuthenticated = 1u << 2;       ///< a 16-byte tag follows the payload
inline constexpr std::uint16_t kReservedFlagsMask = 0xFFFCu;        ///< bits 2..15 without a key
inline constexpr std::uint16_t kReservedFlagsMaskWithKey = 0xFFF8u; ///< bits 3..15 with one

/// Authentication (spec "Authentication (optional)"): a tag of the first 16
/// bytes of HMAC-SHA-256(key, header + payload, crc32 set) follows the payload.
inline constexpr std::size_t kAuthTagSize = 16;
inline constexpr std::size_t kMinAuthKeySize = 32;   ///< bytes of secret, at least
inline constexpr std::size_t kMaxAuthKeySize = 512;  ///< bytes of secret, at most

/// The shared secret of an authenticated link, fixed capacity. Make it
/// with MakeAuthKey or LoadKeyFile (hardware/key_file.h).
struct AuthKey {
  std::array<std::uint8_t, kMaxAuthKeySize> bytes{};
  std::size_t size = 0;
};

/// A key from size bytes of secret; throws std::invalid_argument outside
/// kMinAuthKeySize..kMaxAuthKeySize. Initializes libsodium (cold path).
AuthKey MakeAuthKey(const std::uint8_t* secret, std::size_t size);

/// FAULT codes. FaultMessage::code stays a plain integer because unknown
/// codes must be carried (and logged), not rejected.
inline constexpr std::uint32_t kFaultBadSensor = 1;
inline constexpr std::uint32_t kFaultPlannerFailure = 2;
inline constexpr std::uint32_t kFaultWatchdog = 3;
inline constexpr std::uint32_t kFaultProtocolError = 4;
inline constexpr std::uint32_t kFaultBusy = 5;      ///< another peer's run (or commander) is live
inline constexpr std::uint32_t kFaultShutdown = 6;  ///< the controller has stopped

/// Types 5 and 6 travel only on the reference endpoint (docs/reference-channel.md):
/// DecodeHeader, the driver link's, rejects them as kBadType; DecodeReferenceHeader takes them.
enum class MessageType : std::uint16_t {
  kState = 1, kCommand = 2, kHello = 3, kFault = 4, kReference = 5, kReferenceAck = 6
};

/// The header fields a sender chooses. magic, version, payload_len and crc32
/// are derived by the encoder and checked by the decoder.
struct Header {
  MessageType type = MessageType::kState;  ///< set by Decode*; Encode* writes its own type
  std::uint32_t seq = 0;
  std::uint16_t n_act = 1;   ///< number of actuators, 1..64
  std::uint16_t flags = 0;   ///< kStateFlag* / kCommandFlag*
  std::uint64_t t_ns = 0;    ///< driver clock [ns] (see the spec per type)
};

/// STATE (driver -> controller). Entries [0, header.n_act) are meaningful.
struct StateMessage {
  Header header{MessageType::kState};
  double p_c = 0.0;  ///< supply pressure [Pa]
  double p_r = 0.0;  ///< room (exhaust) pressure [Pa]
  std::array<double, kMaxActuators> p{};      ///< chamber pressure [Pa]
  std::array<double, kMaxActuators> v{};      ///< chamber volume [m^3]
  std::array<double, kMaxActuators> v_dot{};  ///< volume rate [m^3/s]
  std::array<bool, kMaxActuators> valid{};    ///< sensor sample valid
};

/// COMMAND (controller -> driver). Entries [0, header.n_act) are meaningful.
struct CommandMessage {
  Header header{MessageType::kCommand};
  std::uint64_t policy_age_ns = 0;        ///< age of the policy used, controller clock [ns]
  std::array<double, kMaxActuators> u{};  ///< valve command [V], finite
};

/// HELLO: opens a run (driver) or answers it (controller).
struct HelloMessage {
  Header header{MessageType::kHello};
  double rate_hz = 0.0;  ///< sender's control rate [Hz]
};

/// FAULT: either direction, never answered.
struct FaultMessage {
  Header header{MessageType::kFault};
  std::uint32_t code = 0;                      ///< kFault*; unknown codes are legal
  std::uint16_t reason_len = 0;                ///< bytes of reason in use, <= 200
  std::array<char, kMaxReasonLength> reason{};  ///< UTF-8, not NUL-terminated

  std::string_view Reason() const { return {reason.data(), reason_len}; }
  /// Copies text, truncated to 200 bytes without splitting a UTF-8 sequence.
  void SetReason(std::string_view text);
};

/// REFERENCE (commander -> controller, docs/reference-channel.md): targets
/// streamed by a high-level controller. The codec checks the framing only
/// (payload_len = 20 + 8 * n_points * n_act, at most 65000); what the values
/// mean (mode, finiteness, ranges, n_points, dt) is ReferenceChannel's to
/// check, because a bad value is answered with a FAULT 4 naming it, not dropped.
inline constexpr std::uint16_t kReferenceModePressure = 1;  ///< one channel per actuator [Pa]
inline constexpr std::uint16_t kReferenceModeTorque = 2;    ///< per joint: tau [N m], p_cc [Pa]
inline constexpr std::size_t kReferenceFixedLength = 20;    ///< mode, n_points, t_start, dt
inline constexpr std::size_t kMaxReferencePayload = 65000;  ///< bytes after the header, at most
/// The most f64 values one REFERENCE can carry: (65000 - 20) / 8.
inline constexpr std::size_t kMaxReferenceValues = (kMaxReferencePayload - kReferenceFixedLength) / 8;
inline constexpr int kMaxReferencePoints = 4096;            ///< n_points is 1..4096

struct ReferenceMessage {
  Header header{MessageType::kReference};
  std::uint16_t mode = kReferenceModePressure;
  std::uint16_t n_points = 1;
  double t_start = -1.0;  ///< plant time of point 0 [s]; negative: "now"
  double dt = 0.0;        ///< spacing of the points [s]
  /// Point-major: values[k * n_act + c] is channel c of point k; channels
  /// = n_act in both modes (torque: [tau_j, p_cc_j] for joint j).
  std::array<double, kMaxReferenceValues> values{};
};

/// REFERENCE_ACK (controller -> commander): seq of the REFERENCE applied.
struct ReferenceAckMessage {
  Header header{MessageType::kReferenceAck};
  double t_plant = -1.0;  ///< the run's plant time when applied [s]; negative before any run
  double t_start = 0.0;   ///< the t_start applied ("now" resolved) [s]
};

/// Why Decode* rejected a datagram. Checks run in this order (framing, then
/// integrity, then meaning), so the first failing check is reported.
enum class DecodeResult : std::uint8_t {
  kOk,
  kTooShort,           ///< fewer than 32 bytes
  kBadMagic,           ///< not "PNM1"
  kBadVersion,         ///< not version 1
  kBadPayloadLength,   ///< datagram length != 32 + payload_len, or payload_len not the type's
  kBadCrc,             ///< CRC-32 mismatch
  kBadType,            ///< type not 1..4 (1..6 on the reference endpoint), or not the type the Decode* function reads
  kBadNAct,            ///< n_act not in 1..64
  kReservedFlags,      ///< a flag bit 2..15 is set
  kBadReasonLength,    ///< FAULT reason_len > 200, or 6 + reason_len != payload_len
  kBadValid,           ///< a STATE valid byte other than 0 or 1
  kNonFiniteCommand,   ///< a non-finite u in a COMMAND
  kUnauthenticated,    ///< with a key: no flag bit 2, no tag, or a wrong tag (never answered)
};
inline constexpr std::size_t kDecodeResultCount = 13;

/// Stable snake_case name of a result ("ok", "too_short", ...), for logs and counters.
const char* DecodeResultName(DecodeResult result);

/// Payload and datagram sizes [bytes] of each type.
constexpr std::size_t StatePayloadLength(int n_act) { return 16 + 25 * static_cast<std::size_t>(n_act); }
constexpr std::size_t CommandPayloadLength(int n_act) { return 8 + 8 * static_cast<std::size_t>(n_act); }
inline constexpr std::size_t kHelloPayloadLength = 8;
constexpr std::size_t FaultPayloadLength(std::size_t reason_len) { return 6 + reason_len; }
/// The largest datagram of the protocol (a STATE with 64 actuators): 1648 bytes.
inline constexpr std::size_t kMaxDatagramSize = kHeaderSize + StatePayloadLength(kMaxActuators);
/// ... with an authentication tag: the receive buffer every end needs.
inline constexpr std::size_t kMaxWireDatagramSize = kMaxDatagramSize + kAuthTagSize;
/// REFERENCE and its ACK (the reference endpoint's datagrams).
constexpr std::size_t ReferencePayloadLength(int n_points, int n_act) {
  return kReferenceFixedLength + 8 * static_cast<std::size_t>(n_points) * static_cast<std::size_t>(n_act);
}
inline constexpr std::size_t kReferenceAckPayloadLength = 16;
/// The reference endpoint's receive buffer: the largest REFERENCE with a tag.
inline constexpr std::size_t kMaxReferenceWireSize = kHeaderSize + kMaxReferencePayload + kAuthTagSize;

/// Encoders write one complete datagram (CRC included) into out and return
/// the bytes written, or 0 when capacity is too small or the message is not
/// one the decoder would accept (n_act outside 1..64, reserved or
/// authenticated flags in msg, non-finite u, reason_len > 200). So every
/// non-zero encoding decodes kOk. With a key the encoder sets flag bit 2 and
/// appends the tag (kAuthTagSize more bytes).
std::size_t EncodeState(const StateMessage& msg, std::uint8_t* out, std::size_t capacity,
                        const AuthKey* key = nullptr);
std::size_t EncodeCommand(const CommandMessage& msg, std::uint8_t* out, std::size_t capacity,
                          const AuthKey* key = nullptr);
std::size_t EncodeHello(const HelloMessage& msg, std::uint8_t* out, std::size_t capacity,
                        const AuthKey* key = nullptr);
std::size_t EncodeFault(const FaultMessage& msg, std::uint8_t* out, std::size_t capacity,
                        const AuthKey* key = nullptr);

/// REFERENCE: 0 also when 20 + 8 * n_points * n_act > 65000. Mode and
/// values are not checked (see ReferenceMessage).
std::size_t EncodeReference(const ReferenceMessage& msg, std::uint8_t* out, std::size_t capacity,
                            const AuthKey* key = nullptr);
std::size_t EncodeReferenceAck(const ReferenceAckMessage& msg, std::uint8_t* out, std::size_t capacity,
                               const AuthKey* key = nullptr);

/// Validates the framing, CRC, (with a key) flag bit 2 and the tag, n_act,
/// flags and the type's payload length (plus a FAULT's reason_len); does
/// not read the rest of the payload. Use it to learn the type before
/// calling the typed decoder. Bit 2 is cleared in the decoded flags (it was
/// checked; an encoder given the same key sets it again).
DecodeResult DecodeHeader(const std::uint8_t* data, std::size_t size, Header* header,
                          const AuthKey* key = nullptr);

/// DecodeHeader for the reference endpoint: types 1..6 (the receiver then
/// refuses all but REFERENCE); a REFERENCE's payload_len must be
/// 20 + 8 * n_points * n_act and at most 65000 (else kBadPayloadLength).
DecodeResult DecodeReferenceHeader(const std::uint8_t* data, std::size_t size, Header* header,
                                   const AuthKey* key = nullptr);

/// Full decoders: DecodeHeader's checks, the type must be the function's
/// (else kBadType), then the payload checks. On failure *out is unspecified.
DecodeResult DecodeState(const std::uint8_t* data, std::size_t size, StateMessage* out,
                         const AuthKey* key = nullptr);
DecodeResult DecodeCommand(const std::uint8_t* data, std::size_t size, CommandMessage* out,
                           const AuthKey* key = nullptr);
DecodeResult DecodeHello(const std::uint8_t* data, std::size_t size, HelloMessage* out,
                         const AuthKey* key = nullptr);
DecodeResult DecodeFault(const std::uint8_t* data, std::size_t size, FaultMessage* out,
                         const AuthKey* key = nullptr);
DecodeResult DecodeReference(const std::uint8_t* data, std::size_t size, ReferenceMessage* out,
                             const AuthKey* key = nullptr);
DecodeResult DecodeReferenceAck(const std::uint8_t* data, std::size_t size, ReferenceAckMessage* out,
                                const AuthKey* key = nullptr);

/// Re-seals a datagram the caller edited in place (tests, the fault relay):
/// the CRC over header + payload, then with a key the tag after them.
/// size counts header + payload (no tag); returns the sealed size (size,
/// or size + kAuthTagSize with a key; 0 when capacity is too small).
std::size_t SealDatagram(std::uint8_t* data, std::size_t size, std::size_t capacity,
                         const AuthKey* key);

/// CRC-32 (IEEE 802.3, as zlib's crc32()) of size bytes.
std::uint32_t Crc32(const std::uint8_t* data, std::size_t size);

/// CRC-32 (zlib) of a whole datagram as if its crc32 field (bytes 28..31)
/// were 0; size must be >= 32. WriteDatagramCrc stores it in place, which
/// lets tests build deliberately malformed but correctly sealed datagrams.
std::uint32_t DatagramCrc(const std::uint8_t* data, std::size_t size);
void WriteDatagramCrc(std::uint8_t* data, std::size_t size);

/// Receiver-side type filters: the controller takes HELLO, STATE and FAULT;
/// the driver takes HELLO (replies), COMMAND and FAULT.
bool AcceptedByController(MessageType type);
bool AcceptedByDriver(MessageType type);

/// Serial-number arithmetic: a is newer than last when (int32)(a - last) > 0,
/// so the 2^32 wraparound is seamless.
constexpr bool SeqNewer(std::uint32_t a, std::uint32_t last) {
  const std::uint32_t d = a - last;  // modular; avoids the implementation-defined cast
  return d != 0 && d < 0x80000000u;
}

/// A FAULT ready to encode.
FaultMessage MakeFault(std::uint32_t code, std::uint32_t seq, std::uint16_t n_act,
                       std::uint64_t t_ns, std::string_view reason);

}  // namespace pneuma
