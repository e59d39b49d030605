#pragma once
// The checks a GDF/EDF/BDF file passes before libbiosig reads it, and the byte-level helpers they
// share. Private to reach_eeg (the reader).
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

namespace reach::eeg::detail {

// Strict integer in a fixed-width, space-padded ASCII field (EDF/BDF headers).
inline bool ascii_int(const unsigned char* p, std::size_t n, long long& out) {
  std::size_t b = 0, e = n;
  while (b < e && p[b] == ' ') ++b;
  while (e > b && p[e - 1] == ' ') --e;
  if (b == e) return false;
  bool neg = false;
  if (p[b] == '+' || p[b] == '-') {
    neg = p[b] == '-';
    if (++b == e) return false;
  }
  long long v = 0;
  for (std::size_t k = b; k < e; ++k) {
    if (p[k] < '0' || p[k] > '9' || v > 100000000000LL) return false;
    v = v * 10 + (p[k] - '0');
  }
  out = neg ? -v : v;
  return true;
}

inline std::uint64_t le_uint(const unsigned char* p, std::size_t n) {
  std::uint64_t v = 0;
  for (std::size_t k = n; k-- > 0;) v = (v << 8) | p[k];
  return v;
}

inline std::string u64(std::uint64_t v) { return std::to_string(v); }

// The fixed 256-byte header as checked by precheck_fixed_header.
struct FixedHeader {
  bool edf = false, bdf = false, gdf = false;
  std::string fmt;  // "EDF", "BDF" or "GDF"
  std::string who;  // the path and the format, to name the file in messages
  std::uint64_t ns = 0, head_len = 0;
  long long n_rec = 0;
  int version = 0;  // GDF version x 100
};

// The format's magic, the Alpha-Trace magic libbiosig would prefer, and the fixed header's
// channel count, header length and record count, against the file size.
FixedHeader precheck_fixed_header(const std::filesystem::path& path, std::uintmax_t file_size);

// The GDF event table after the data records (data_end: the byte after the last record), whose
// announced size libbiosig allocates before it reads the table.
void precheck_gdf_event_table(const std::filesystem::path& path, std::uintmax_t file_size, const FixedHeader& f,
                              std::uint64_t data_end);

// Everything sopen() relies on, checked against the file size; throws DataError naming the file.
void precheck_header(const std::filesystem::path& path, std::uintmax_t file_size);

}  // namespace reach::eeg::detail
