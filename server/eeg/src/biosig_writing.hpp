#pragma once
// The writer's internals shared by its files: numbers as the headers hold them, the record
// layout, the output file and the per-format writers. Private to reach_eeg.
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "reach/eeg/biosig_writer.hpp"

namespace reach::eeg::writing {

using u64 = std::uint64_t;
__extension__ using u128 = unsigned __int128;  // GCC and Clang; products of two 64-bit values

// The sampling rate as P / Q with Q = 10^k, k <= 6 (P / Q == srate exactly as a double).
struct Rate {
  u64 p = 0, q = 1;
};
Rate rational_rate(double srate);

// num / den as a decimal with at most max_decimals digits after the point (trailing zeros
// dropped). exact says whether it terminates there; otherwise the last digit is rounded up.
struct Decimal {
  std::string text;
  bool exact = true;
};
Decimal decimal(u128 num, u128 den, int max_decimals);

inline void put_text(std::vector<unsigned char>& b, std::size_t at, const std::string& s, std::size_t width,
                     char pad = ' ') {
  for (std::size_t k = 0; k < width; ++k)
    b[at + k] = static_cast<unsigned char>(k < s.size() ? s[k] : pad);
}

inline void put_le(std::vector<unsigned char>& b, std::size_t at, u64 v, std::size_t n) {
  for (std::size_t k = 0; k < n; ++k) b[at + k] = static_cast<unsigned char>((v >> (8 * k)) & 0xFF);
}

inline void put_f64(std::vector<unsigned char>& b, std::size_t at, double v) {
  u64 bits = 0;
  std::memcpy(&bits, &v, 8);
  put_le(b, at, bits, 8);
}

inline void put_f32(std::vector<unsigned char>& b, std::size_t at, float v) {
  std::uint32_t bits = 0;
  std::memcpy(&bits, &v, 4);
  put_le(b, at, bits, 4);
}

inline std::string quoted(const std::string& s) { return "'" + s + "'"; }

struct Unit {
  std::string text;    // EDF physical dimension, GDF's obsolete text field
  std::uint16_t code;  // GDF PhysDimCode (ISO/IEEE 11073: volt 4256, prefix in the low 5 bits)
};
Unit unit_of(const std::string& unit);  // InvalidArgument naming EegFileOptions::physical_unit

// An EDF+ subfield: spaces become '_', empty becomes "X" (unknown).
std::string subfield(const std::string& s);

// The data records of a recording in a format.
struct Layout {
  EegRecordLayout pub;
  u64 dur_num = 1, dur_den = 1;  // GDF: record duration num / den seconds
};
Layout layout_of(const Recording& rec, EegFileFormat format);

// The events in sample order (stable: equal samples keep their order).
std::vector<Event> sorted_events(const Recording& rec);

// The file as path.part, renamed to path by commit(); removed when destroyed before that.
class Output {
public:
  explicit Output(const std::filesystem::path& final_path);
  ~Output();
  Output(const Output&) = delete;
  Output& operator=(const Output&) = delete;

  void write(const std::vector<unsigned char>& b);
  void commit();

private:
  [[noreturn]] void fail(const std::string& what, int err) const;
  std::filesystem::path final_, part_;
  std::FILE* f_ = nullptr;
  bool done_ = false;
};

// The formats, for a recording and options already checked.
void write_gdf_file(const Recording& rec, const std::filesystem::path& path, const EegFileOptions& opt,
                    const Layout& l);
void write_edf_file(const Recording& rec, const std::filesystem::path& path, const EegFileOptions& opt,
                    const Layout& l, bool bdf);

}  // namespace reach::eeg::writing
