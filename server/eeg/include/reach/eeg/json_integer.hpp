#pragma once
// A JSON integer that fits T, for the files this system reads back (recordings, models). get<int>()
// of a float outside int's range is undefined behaviour, and of 2.7 silently 2 (found by the
// fuzz targets); these files only ever hold integers there.
#include <cstdint>
#include <string>
#include <utility>

#include <nlohmann/json.hpp>

#include "reach/core/errors.hpp"

namespace reach::eeg {

// Throws DataError "data.<reason>": "<what>: <name> must be an integer in range, got <value>".
template <class T>
T json_integer(const nlohmann::json& v, const char* name, const std::string& what, const char* reason = "parse") {
  if (v.is_number_unsigned()) {
    if (const auto u = v.get<std::uint64_t>(); std::in_range<T>(u)) return static_cast<T>(u);
  } else if (v.is_number_integer()) {
    if (const auto s = v.get<std::int64_t>(); std::in_range<T>(s)) return static_cast<T>(s);
  }
  throw DataError(reason, what + ": " + name + " must be an integer in range, got " + v.dump());
}

}  // namespace reach::eeg
