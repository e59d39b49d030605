#pragma once
// A recording written as GDF (version 2.51, through libbiosig, the library that reads it back):
// float32 samples in the recording's units (exact for the float32 sources of this system),
// channel labels, the sampling rate, and every event with its code, sample and duration. MNE,
// EEGLAB (biosig plug-in) and libbiosig read it.
#include <filesystem>
#include <string>

#include "reach/eeg/recording.hpp"

namespace reach::eeg {

struct GdfWriteOptions {
  std::string subject_code;      // the subject's code only: no name, no birth date
  std::string recording_id;      // e.g. "calibration 12"
  std::string physical_unit = "uV";  // of every channel: uV | mV | V
};

// Writes path (replaced if it exists). Event codes must fit GDF's 16 bits and positions its
// 32 bits. Throws InvalidArgument for a recording GDF cannot hold (no channels, no rate, an
// event code outside 0..65535), DataError "data.write_failed" naming the file when libbiosig
// cannot write it.
void write_gdf(const Recording& recording, const std::filesystem::path& path, const GdfWriteOptions& options = {});

}  // namespace reach::eeg
