#pragma once
// Where tests find the shared real-EEG data set. Tests that need it carry the
// CTest label `needs_data`; when it is missing they fail and say how to get it
// (run `ctest -LE needs_data` to leave them out on purpose).
#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

namespace reach::testing {

inline std::filesystem::path data_root() {
  if (const char* env = std::getenv("REACH_DATA_DIR"); env && *env) return env;
  return std::filesystem::path(REACH_SOURCE_DIR) / ".." / "shared" / "data";
}

inline std::filesystem::path exo_dataset_dir() { return data_root() / "ssvep-exo-kalunga2016"; }

inline std::string missing_data_message(const std::filesystem::path& p) {
  return "real-EEG data set not found at " + p.string() +
         ". Set REACH_DATA_DIR to the folder that holds ssvep-exo-kalunga2016/ (the project's "
         "shared/data; the data are CC0, upstream github.com/sylvchev/dataset-ssvep-exoskeleton), "
         "or leave these tests out with `ctest -LE needs_data`.";
}

}  // namespace reach::testing

// Fails (never silently passes) when the data set is absent.
#define REACH_REQUIRE_EXO_DATASET()                                                        \
  do {                                                                                     \
    const auto reach_dir__ = ::reach::testing::exo_dataset_dir();                          \
    if (!std::filesystem::exists(reach_dir__ / "sessions.csv"))                            \
      GTEST_FAIL() << ::reach::testing::missing_data_message(reach_dir__);                 \
  } while (0)
