#pragma once
// Strict reading of the study and sweep files' YAML: every error names the
// file and the key (yaml-cpp's own "bad conversion" names neither).
#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <stdexcept>
#include <string>

namespace pneuma::yaml_fields {

[[noreturn]] inline void Fail(const std::string& file, const std::string& key, const std::string& what) {
  throw std::invalid_argument(fmt::format("{}: {}: {}", file, key, what));
}

/// A scalar as T, or an error naming the file, the key and what was expected.
template <class T>
T As(const YAML::Node& n, const std::string& file, const std::string& key, const char* what) {
  if (!n.IsScalar())
    Fail(file, key, fmt::format("expected {}, got a {}", what, n.IsSequence() ? "sequence" : n.IsMap() ? "mapping" : "null"));
  try {
    return n.as<T>();
  } catch (const YAML::Exception&) {
    Fail(file, key, fmt::format("expected {}, got '{}'", what, n.Scalar()));
  }
}

}  // namespace pneuma::yaml_fields
