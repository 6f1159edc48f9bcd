#pragma once
// The --key-file of every end of an authenticated control link
// (docs/wire-protocol.md, "Authentication (optional)"; docs/link-security.md).
#include <string>

#include "pneuma/hardware/protocol/wire_protocol.h"

namespace pneuma {

/// Largest key file read [bytes]: room for a 512-byte key as hex text with
/// a line break; anything bigger is not a key file.
inline constexpr long kMaxKeyFileSize = 2 * kMaxAuthKeySize + 2;

/// Reads the shared secret from path: a regular file, not readable or
/// writable by group or others, at most kMaxKeyFileSize bytes, holding
/// either hex text of 64+ digits (an even count; surrounding whitespace is
/// ignored) or 32+ raw bytes. Throws std::invalid_argument naming the file
/// and what is wrong (for the permissions: its mode and the chmod to run).
AuthKey LoadKeyFile(const std::string& path);

}  // namespace pneuma
