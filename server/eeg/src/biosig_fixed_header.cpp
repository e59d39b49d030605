// The fixed 256-byte header of a GDF/EDF/BDF file, checked before libbiosig sees the file.
#include <algorithm>
#include <cctype>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "biosig_precheck.hpp"
#include "reach/core/errors.hpp"

namespace fs = std::filesystem;

namespace reach::eeg::detail {
namespace {

// Only the formats the readers promise reach libbiosig: its sniffing of anything else has
// crashed on 2 KiB of crafted bytes (a NULL FILE* fread in sopen), found by fuzz_biosig.
FixedHeader sniff_format(const fs::path& path, const unsigned char* h, std::size_t got) {
  FixedHeader f;
  f.edf = got >= 8 && std::memcmp(h, "0       ", 8) == 0;
  f.bdf = got >= 8 && std::memcmp(h, "\xff" "BIOSEMI", 8) == 0;
  f.gdf = got >= 5 && std::memcmp(h, "GDF ", 4) == 0 && (h[4] == '1' || h[4] == '2' || h[4] == '3');
  if (got >= 2 && h[0] == 0x1f && h[1] == 0x8b)
    throw DataError("parse", path.string() + ": gzip-compressed file: decompress it first (the header "
                                             "must be checked before libbiosig reads it, and libbiosig 2.5 "
                                             "as packaged reads no gzip files anyway)");
  if (!f.edf && !f.bdf && !f.gdf) {
    std::string magic;
    for (std::size_t k = 0; k < std::min<std::size_t>(got, 8); ++k)
      magic += (h[k] >= 32 && h[k] < 127) ? static_cast<char>(h[k]) : '.';
    throw DataError("parse", path.string() + ": not a GDF, EDF or BDF file (it starts with '" + magic +
                                 "'; GDF starts with 'GDF 1.', 'GDF 2.' or 'GDF 3.', EDF with '0' and 7 spaces, BDF with 0xFF 'BIOSEMI')");
  }
  f.fmt = f.edf ? "EDF" : f.bdf ? "BDF" : "GDF";
  f.who = path.string() + " (" + f.fmt + ")";
  return f;
}

// libbiosig's format sniffing searches its first ~4 KiB read (up to a NUL) for the Alpha-Trace
// magic before it looks at the GDF/EDF/BDF one, then freads a sibling file it could not open
// (a NULL FILE*): found by fuzz_biosig at offsets 96-1104 of EDF and GDF headers.
void check_no_alpha_trace(const fs::path& path, const std::string& who) {
  static constexpr char kAlpha[] = "ALPHA-TRACE-MEDICAL";
  std::vector<char> head(8192);
  std::ifstream hin(path, std::ios::binary);
  hin.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(hin.gcount()));
  const auto it = std::search(head.begin(), head.end(), kAlpha, kAlpha + sizeof kAlpha - 1);
  if (it != head.end())
    throw DataError("parse", who + ": expected no Alpha-Trace magic '" + kAlpha + "' in the first " +
                                 u64(head.size()) + " bytes, found it at byte " +
                                 u64(static_cast<std::uint64_t>(it - head.begin())) +
                                 " (libbiosig would read the file as Alpha-Trace)");
}

std::vector<std::string> subfields(const unsigned char* p, std::size_t n) {
  std::vector<std::string> out;
  std::string cur;
  for (std::size_t k = 0; k <= n; ++k) {
    if (k == n || p[k] == ' ') {
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
    } else {
      cur += static_cast<char>(p[k]);
    }
  }
  return out;
}

// EDF+ / BDF+ subfields libbiosig parses with strtok() and then strlen()s unchecked (NULL when
// missing; found by fuzz_biosig): a patient field of exactly 2 subfields, and a recording
// field whose 'Startdate' subfield is not followed by a date 'dd-MMM-yyyy' or 'X'.
void check_edf_plus_subfields(const unsigned char* h, const FixedHeader& f) {
  if (std::memcmp(h + 192, "EDF+", 4) != 0 && std::memcmp(h + 192, "BDF+", 4) != 0) return;
  const std::string& who = f.who;
  const auto patient = subfields(h + 8, 80);
  if (patient.size() == 2)
    throw DataError("parse", who + ": expected the " + f.fmt.substr(0, 3) + "+ patient field (offset 8) to hold "
                                 "'code sex birthdate name', found 2 subfields: '" + patient[0] + " " +
                                 patient[1] + "'");
  const auto recording = subfields(h + 88, 80);
  if (!recording.empty() && recording[0] == "Startdate") {
    const std::string d = recording.size() > 1 ? recording[1] : std::string();
    const auto dig = [&](std::size_t k) { return d[k] >= '0' && d[k] <= '9'; };
    const auto alpha = [&](std::size_t k) { return std::isalpha(static_cast<unsigned char>(d[k])) != 0; };
    const bool date = d.size() == 11 && dig(0) && dig(1) && d[2] == '-' && alpha(3) && alpha(4) && alpha(5) &&
                      d[6] == '-' && dig(7) && dig(8) && dig(9) && dig(10);
    if (!date && d != "X")
      throw DataError("parse", who + ": expected the " + f.fmt.substr(0, 3) + "+ recording field (offset 88) to "
                                   "give 'Startdate dd-MMM-yyyy' (or 'Startdate X'), found 'Startdate" +
                                   (d.empty() ? std::string() : " " + d) + "'");
  }
}

// EDF/BDF: printable ASCII numbers, and a header length that is exactly 256 x (1 + NS).
void check_edf_fixed(const unsigned char* h, std::size_t size, FixedHeader& f) {
  const std::string& who = f.who;
  for (std::size_t k = 8; k < size; ++k)
    if (h[k] < 32)
      throw DataError("parse", who + ": expected printable ASCII in the fixed header, found byte " +
                                   std::to_string(h[k]) + " at offset " + std::to_string(k));
  long long v_ns = 0, v_len = 0;
  if (!ascii_int(h + 252, 4, v_ns) || v_ns < 1)
    throw DataError("parse", who + ": expected a channel count >= 1 at offset 252, found '" +
                                 std::string(reinterpret_cast<const char*>(h + 252), 4) + "'");
  if (!ascii_int(h + 184, 8, v_len))
    throw DataError("parse", who + ": expected the header length at offset 184, found '" +
                                 std::string(reinterpret_cast<const char*>(h + 184), 8) + "'");
  if (!ascii_int(h + 236, 8, f.n_rec) || f.n_rec < -1)
    throw DataError("parse", who + ": expected the number of records at offset 236 (-1 or more), found '" +
                                 std::string(reinterpret_cast<const char*>(h + 236), 8) + "'");
  check_edf_plus_subfields(h, f);
  f.ns = static_cast<std::uint64_t>(v_ns);
  f.head_len = v_len < 0 ? 0 : static_cast<std::uint64_t>(v_len);
  if (f.head_len != 256 * (f.ns + 1))
    throw DataError("parse", who + ": expected a header length of 256 x (1 + " +
                                 std::to_string(f.ns) + " channels) = " +
                                 std::to_string(256 * (f.ns + 1)) + " bytes, found " +
                                 std::to_string(v_len));
}

// GDF: a version libbiosig reads unambiguously, and the binary fields of its layout.
void check_gdf_fixed(const unsigned char* h, FixedHeader& f) {
  const std::string& who = f.who;
  const auto digit = [](unsigned char c) { return c >= '0' && c <= '9'; };
  if (h[5] != '.' || !digit(h[6]) || !digit(h[7]))
    throw DataError("parse", who + ": expected the version as 'GDF d.dd' at offset 0, found '" +
                                 std::string(reinterpret_cast<const char*>(h), 8) + "'");
  f.version = (h[4] - '0') * 100 + (h[6] - '0') * 10 + (h[7] - '0');
  // libbiosig reads 1.90 with the GDF 1 layout but 1.93 with the GDF 2 one, and switches the
  // event table layout at 1.94: those drafts are ambiguous.
  if (f.version >= 190 && f.version < 200)
    throw DataError("parse", who + ": expected GDF version 1.00-1.89 or 2.00-3.99, found the draft version " +
                                 std::string(reinterpret_cast<const char*>(h + 4), 4));
  f.n_rec = static_cast<long long>(le_uint(h + 236, 8));
  if (f.n_rec < -1)
    throw DataError("parse", who + ": expected the number of data records (offset 236) to be -1 or more, found " +
                                 std::to_string(f.n_rec));
  if (f.version < 190) {  // GDF 1.x: header length in bytes (int64), NS uint32
    f.head_len = le_uint(h + 184, 8);
    f.ns = le_uint(h + 252, 4);
    const std::uint64_t dur_num = le_uint(h + 244, 4), dur_den = le_uint(h + 248, 4);
    if (dur_num == 0 || dur_den == 0)
      throw DataError("parse", who + ": expected the duration of a data record (offset 244, seconds as "
                                   "numerator/denominator) with both > 0, found " +
                                   u64(dur_num) + "/" + u64(dur_den));
  } else {  // GDF 2.x/3.x: header length in 256-byte blocks (uint16), NS uint16
    f.head_len = 256 * le_uint(h + 184, 2);
    f.ns = le_uint(h + 252, 2);
  }
}

}  // namespace

FixedHeader precheck_fixed_header(const fs::path& path, std::uintmax_t file_size) {
  std::ifstream in(path, std::ios::binary);
  unsigned char h[256] = {};
  in.read(reinterpret_cast<char*>(h), sizeof h);
  const auto got = static_cast<std::size_t>(in.gcount());
  in.close();
  FixedHeader f = sniff_format(path, h, got);
  const std::string& who = f.who;
  check_no_alpha_trace(path, who);
  if (got < sizeof h)
    throw DataError("truncated", who + ": expected a 256-byte fixed header, found a " +
                                     std::to_string(got) + "-byte file");
  if (f.edf || f.bdf)
    check_edf_fixed(h, sizeof h, f);
  else
    check_gdf_fixed(h, f);
  if (f.ns < 1 || f.ns > 65535)
    throw DataError("parse", who + ": expected 1..65535 channels, found " + std::to_string(f.ns));
  if (f.head_len < 256 * (f.ns + 1))
    throw DataError("parse", who + ": expected a header of at least 256 x (1 + " +
                                 std::to_string(f.ns) + " channels) bytes, found a header length of " +
                                 std::to_string(f.head_len));
  if (f.head_len > file_size)
    throw DataError("truncated", who + ": the header announces " + std::to_string(f.head_len) +
                                     " bytes, found a " + std::to_string(file_size) + "-byte file");
  return f;
}

}  // namespace reach::eeg::detail
