#pragma once
// Checks for the CLI's numeric options in seconds and hertz. CLI11's own
// PositiveNumber and Range let NaN through (every comparison with NaN is
// false) and accept times that overflow when converted to nanoseconds
// (`rig --hello-timeout 9.3e9` waited 0.02 s); these refuse both.
#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <cmath>
#include <string>

namespace pneuma::cli {

/// Times beyond this (11.6 days) are typos; 1e6 s is 1e15 ns, far inside int64.
inline constexpr double kMaxSeconds = 1e6;
/// The fastest tick rate any loop runs at.
inline constexpr double kMaxHz = 1e5;

namespace detail {
inline CLI::Validator FiniteIn(double lo, bool lo_open, double hi, const std::string& unit) {
  const std::string expect = fmt::format("{} {} {} and at most {} {}", lo_open ? ">" : ">=", lo, unit, hi, unit);
  return CLI::Validator(
      [=](std::string& text) -> std::string {
        double v = 0;
        if (!CLI::detail::lexical_cast(text, v) || !std::isfinite(v) || (lo_open ? !(v > lo) : !(v >= lo)) || v > hi)
          return "expected a finite number " + expect + ", got " + text;
        return {};
      },
      fmt::format("{}{}, {}]", lo_open ? "(" : "[", lo, hi));
}
}  // namespace detail

/// A duration or timeout [s] > 0.
inline CLI::Validator PositiveSeconds() { return detail::FiniteIn(0, true, kMaxSeconds, "s"); }
/// A duration [s] >= 0 (0 usually means "no limit" or "off").
inline CLI::Validator NonNegativeSeconds() { return detail::FiniteIn(0, false, kMaxSeconds, "s"); }
/// A rate or frequency [Hz] in (0, max_hz].
inline CLI::Validator PositiveHz(double max_hz = kMaxHz) { return detail::FiniteIn(0, true, max_hz, "Hz"); }
/// A rate [Hz] in [lo, hi].
inline CLI::Validator HzIn(double lo, double hi) { return detail::FiniteIn(lo, false, hi, "Hz"); }

}  // namespace pneuma::cli
