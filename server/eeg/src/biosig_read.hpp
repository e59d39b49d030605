#pragma once
// The reader's internals shared by its files once libbiosig has opened a file. Private to
// reach_eeg.
#include <cstddef>
#include <string>

#include "biosig_header.hpp"
#include "reach/eeg/recording.hpp"

namespace reach::eeg::detail {

// s[0..max_len) up to its first NUL, without leading and trailing white space.
std::string trim(const char* s, std::size_t max_len);

// libbiosig's event table into rec.events (not yet sorted): codes, positions and durations at the
// recording's rate, and labels. who names the file in messages.
void copy_events(HDRTYPE* hdr, const std::string& who, Recording& rec);

}  // namespace reach::eeg::detail
