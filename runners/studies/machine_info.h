#pragma once
// Provenance recorded with every study result line.
#include <nlohmann/json.hpp>
#include <string>

namespace pneuma {

/// {cpu: model name, cores: hardware threads}.
nlohmann::json MachineInfo();
/// Short git revision of the source tree (with "-dirty" when modified), or "unknown".
std::string GitRevision();
/// Current UTC time, ISO 8601.
std::string UtcNow();

}  // namespace pneuma
