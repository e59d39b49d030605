// GDF 2.20, EDF+ and BDF+ written byte by byte to their specifications (see biosig_writer.hpp).
#include "reach/eeg/biosig_writer.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <numeric>
#include <string>
#include <system_error>
#include <vector>

#include "reach/core/errors.hpp"

namespace fs = std::filesystem;

namespace reach::eeg {
namespace {

using u64 = std::uint64_t;
__extension__ using u128 = unsigned __int128;  // GCC and Clang; products of two 64-bit values

// ---------------------------------------------------------------------------------------------
// Numbers as the headers hold them.

// The sampling rate as P / Q with Q = 10^k, k <= 6 (P / Q == srate exactly as a double).
struct Rate {
  u64 p = 0, q = 1;
};

Rate rational_rate(double srate) {
  if (!(std::isfinite(srate) && srate > 0.0))
    throw InvalidArgument("recording srate_hz", detail::to_text(srate), "> 0 and finite");
  u64 q = 1;
  for (int k = 0; k <= 6; ++k, q *= 10) {
    const double scaled = srate * static_cast<double>(q);
    if (scaled > 1e15) break;
    const double r = std::round(scaled);
    if (r >= 1.0 && r / static_cast<double>(q) == srate) {
      const u64 p = static_cast<u64>(r);
      const u64 g = std::gcd(p, q);
      return {p / g, q / g};
    }
  }
  throw InvalidArgument("recording srate_hz", detail::to_text(srate),
                        "a rate in Hz with at most 6 decimals, below 10^9 (the record duration must be exact)");
}

// num / den as a decimal with at most max_decimals digits after the point (trailing zeros
// dropped). exact says whether it terminates there; otherwise the last digit is rounded up.
struct Decimal {
  std::string text;
  bool exact = true;
};

Decimal decimal(u128 num, u128 den, int max_decimals) {
  u128 ip = num / den, rem = num % den;
  std::string frac;
  while (rem != 0 && static_cast<int>(frac.size()) < max_decimals) {
    rem *= 10;
    frac.push_back(static_cast<char>('0' + static_cast<int>(rem / den)));
    rem %= den;
  }
  const bool exact = rem == 0;
  if (!exact) {  // round up: the decimal is >= num / den
    int k = static_cast<int>(frac.size()) - 1;
    for (; k >= 0; --k) {
      if (frac[static_cast<std::size_t>(k)] == '9') {
        frac[static_cast<std::size_t>(k)] = '0';
      } else {
        ++frac[static_cast<std::size_t>(k)];
        break;
      }
    }
    if (k < 0) ++ip;
  }
  while (!frac.empty() && frac.back() == '0') frac.pop_back();
  std::string ints;
  do {
    ints.insert(ints.begin(), static_cast<char>('0' + static_cast<int>(ip % 10)));
    ip /= 10;
  } while (ip != 0);
  return {frac.empty() ? ints : ints + "." + frac, exact};
}

// Seconds of `samples` samples at rate r, as TAL text (without the sign).
std::string seconds_text(u64 samples, const Rate& r) {
  return decimal(static_cast<u128>(samples) * r.q, r.p, 10).text;
}

// The smallest decimal of at most 7 characters >= b (b > 0), so that "-" + it fits EDF's
// 8-character physical minimum. Throws when b is too large for that.
std::string range_text(double b, int channel) {
  for (int dec = 6; dec >= 0; --dec) {
    const double scale = std::pow(10.0, dec);
    if (b * scale >= 9.0e15) continue;
    auto v = static_cast<long long>(std::ceil(b * scale));
    for (int guard = 0; guard < 4; ++guard) {
      std::string digits = std::to_string(v);
      if (static_cast<int>(digits.size()) <= dec) digits.insert(0, static_cast<std::size_t>(dec + 1) - digits.size(), '0');
      std::string text = dec == 0 ? digits
                                  : digits.substr(0, digits.size() - static_cast<std::size_t>(dec)) + "." +
                                        digits.substr(digits.size() - static_cast<std::size_t>(dec));
      if (dec > 0) {
        while (text.back() == '0') text.pop_back();
        if (text.back() == '.') text.pop_back();
      }
      if (text.size() > 7) break;  // try fewer decimals
      if (std::strtod(text.c_str(), nullptr) >= b) return text;
      ++v;  // ceil() of a rounded product fell short of b
    }
  }
  throw InvalidArgument("recording data", "a sample of magnitude " + detail::to_text(b) + " in channel " +
                                              std::to_string(channel + 1),
                        "|sample| < 9999999.5 (EDF/BDF store the physical range in 8 characters)");
}

void put_text(std::vector<unsigned char>& b, std::size_t at, const std::string& s, std::size_t width,
              char pad = ' ') {
  for (std::size_t k = 0; k < width; ++k)
    b[at + k] = static_cast<unsigned char>(k < s.size() ? s[k] : pad);
}

void put_le(std::vector<unsigned char>& b, std::size_t at, u64 v, std::size_t n) {
  for (std::size_t k = 0; k < n; ++k) b[at + k] = static_cast<unsigned char>((v >> (8 * k)) & 0xFF);
}

void put_f64(std::vector<unsigned char>& b, std::size_t at, double v) {
  u64 bits = 0;
  std::memcpy(&bits, &v, 8);
  put_le(b, at, bits, 8);
}

void put_f32(std::vector<unsigned char>& b, std::size_t at, float v) {
  std::uint32_t bits = 0;
  std::memcpy(&bits, &v, 4);
  put_le(b, at, bits, 4);
}

// ---------------------------------------------------------------------------------------------
// Checks of what the formats can hold.

bool printable_ascii(const std::string& s) {
  return std::all_of(s.begin(), s.end(), [](char c) { return c >= 32 && c <= 126; });
}

bool valid_utf8(const std::string& s) {
  std::size_t i = 0;
  while (i < s.size()) {
    const auto c = static_cast<unsigned char>(s[i]);
    std::size_t n = 0;
    std::uint32_t cp = 0;
    if (c < 0x80) {
      ++i;
      continue;
    } else if ((c & 0xE0) == 0xC0) {
      n = 1, cp = c & 0x1F;
    } else if ((c & 0xF0) == 0xE0) {
      n = 2, cp = c & 0x0F;
    } else if ((c & 0xF8) == 0xF0) {
      n = 3, cp = c & 0x07;
    } else {
      return false;
    }
    for (std::size_t k = 1; k <= n; ++k) {
      if (i + k >= s.size()) return false;
      const auto d = static_cast<unsigned char>(s[i + k]);
      if ((d & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (d & 0x3F);
    }
    if ((n == 1 && cp < 0x80) || (n == 2 && cp < 0x800) || (n == 3 && (cp < 0x10000 || cp > 0x10FFFF)) ||
        (cp >= 0xD800 && cp <= 0xDFFF))
      return false;
    i += n + 1;
  }
  return true;
}

std::string quoted(const std::string& s) { return "'" + s + "'"; }

struct Unit {
  std::string text;   // EDF physical dimension, GDF's obsolete text field
  std::uint16_t code;  // GDF PhysDimCode (ISO/IEEE 11073: volt 4256, prefix in the low 5 bits)
};

Unit unit_of(const std::string& unit) {
  if (unit == "uV") return {"uV", 4256 + 19};
  if (unit == "mV") return {"mV", 4256 + 18};
  if (unit == "V") return {"V", 4256};
  throw InvalidArgument("EegFileOptions::physical_unit", quoted(unit), "uV | mV | V");
}

void check_recording(const Recording& rec, EegFileFormat format) {
  const int ns = rec.n_channels();
  const int max_ns = format == EegFileFormat::gdf ? 65534 : 9998;  // GDF: 1 + NS header blocks in 16 bits; EDF: 4 characters, + annotations
  if (ns < 1 || ns > max_ns)
    throw InvalidArgument("recording channels", std::to_string(ns), "1.." + std::to_string(max_ns));
  if (static_cast<int>(rec.channel_names.size()) != ns)
    throw InvalidArgument("recording channel_names", std::to_string(rec.channel_names.size()) + " names",
                          "one per channel (" + std::to_string(ns) + ")");
  for (int k = 0; k < ns; ++k) {
    const std::string& name = rec.channel_names[static_cast<std::size_t>(k)];
    if (name.empty() || name.size() > 16 || !printable_ascii(name) || name.front() == ' ' || name.back() == ' ' ||
        (format != EegFileFormat::gdf && (name == "EDF Annotations" || name == "BDF Annotations")))
      throw InvalidArgument("recording channel_names", quoted(name) + " (channel " + std::to_string(k + 1) + ")",
                            "1-16 printable ASCII characters without leading or trailing space, not an annotations label");
  }
  if (rec.n_samples() < 1) throw InvalidArgument("recording samples", "0", "at least 1");
  if (!rec.data.allFinite()) {
    for (Eigen::Index s = 0; s < rec.data.cols(); ++s)
      for (Eigen::Index c = 0; c < rec.data.rows(); ++c)
        if (!std::isfinite(rec.data(c, s)))
          throw InvalidArgument("recording data", detail::to_text(rec.data(c, s)) + " at channel " +
                                                      std::to_string(c + 1) + " sample " + std::to_string(s),
                                "finite samples");
  }
  for (const Event& e : rec.events) {
    if (e.sample < 0 || e.duration_samples < 0)
      throw InvalidArgument("recording event", "code " + std::to_string(e.code) + " at sample " +
                                                   std::to_string(e.sample) + " lasting " +
                                                   std::to_string(e.duration_samples) + " samples",
                            "samples and durations >= 0");
    if (format == EegFileFormat::gdf) {
      if (e.code < 0 || e.code > 0xFFFF || e.sample >= 0xFFFFFFFFLL || e.duration_samples > 0xFFFFFFFFLL)
        throw InvalidArgument("recording event", "code " + std::to_string(e.code) + " at sample " + std::to_string(e.sample),
                              "codes 0..65535 at samples 0..2^32-2 lasting at most 2^32-1 samples (GDF event table)");
    } else {
      const bool control = std::any_of(e.label.begin(), e.label.end(), [](char c) { return static_cast<unsigned char>(c) < 32; });
      if (control || !valid_utf8(e.label))
        throw InvalidArgument("recording event label", "label of code " + std::to_string(e.code) + " at sample " +
                                                           std::to_string(e.sample),
                              "UTF-8 text without control characters (EDF+ TALs)");
    }
  }
  if (format == EegFileFormat::gdf && rec.events.size() > 0xFFFFFF)
    throw InvalidArgument("recording events", std::to_string(rec.events.size()), "at most 2^24-1 (GDF event table)");
}

void check_options(const EegFileOptions& o) {
  if (o.subject_code.size() > 66 || !printable_ascii(o.subject_code))
    throw InvalidArgument("EegFileOptions::subject_code", quoted(o.subject_code), "at most 66 printable ASCII characters");
  if (o.recording_id.size() > 64 || !printable_ascii(o.recording_id))
    throw InvalidArgument("EegFileOptions::recording_id", quoted(o.recording_id), "at most 64 printable ASCII characters");
  (void)unit_of(o.physical_unit);
}

// An EDF+ subfield: spaces become '_', empty becomes "X" (unknown).
std::string subfield(const std::string& s) {
  if (s.empty()) return "X";
  std::string out = s;
  std::replace(out.begin(), out.end(), ' ', '_');
  return out;
}

// ---------------------------------------------------------------------------------------------
// Data records.

struct Layout {
  EegRecordLayout pub;
  u64 dur_num = 1, dur_den = 1;  // GDF: record duration num / den seconds
};

std::vector<u64> divisors_descending(u64 n) {
  std::vector<u64> small, large;
  for (u64 i = 1; i * i <= n; ++i)
    if (n % i == 0) {
      small.push_back(i);
      if (i != n / i) large.push_back(n / i);
    }
  std::vector<u64> out(large.begin(), large.end());  // large is descending already
  out.insert(out.end(), small.rbegin(), small.rend());
  return out;
}

// How well a record of d samples lasting num / den seconds gives the rate back to a reader that
// divides the samples per record by the duration (libbiosig, MNE: 205 samples in 0.82 s at
// 250 Hz give 250.00000000000003). 2: the duration is a binary fraction (exact as a double, so
// any such formula is exact); 1: it is not, but both d / (num / den) and d x den / num come out
// as the rate; 0: neither.
int rate_exactness(u64 d, u128 num, u128 den, double srate) {  // num, den < 2^64 here
  const u64 g = std::gcd(static_cast<u64>(num), static_cast<u64>(den));
  const u64 n = static_cast<u64>(num) / g, q = static_cast<u64>(den) / g;
  if ((q & (q - 1)) == 0) return 2;
  const double dd = static_cast<double>(d), dn = static_cast<double>(n), dq = static_cast<double>(q);
  return dd / (dn / dq) == srate && dd * dq / dn == srate ? 1 : 0;
}

Layout layout_of(const Recording& rec, EegFileFormat format) {
  const Rate r = rational_rate(rec.srate_hz);
  if (rec.n_samples() < 1) throw InvalidArgument("recording samples", "0", "at least 1");
  const auto n = static_cast<u64>(rec.n_samples());
  const std::vector<u64> divisors = divisors_descending(n);
  Layout l;
  const auto use = [&](u64 spr, u64 n_rec, const std::string& text) {
    l.pub.samples_per_record = static_cast<std::int64_t>(spr);
    l.pub.n_records = static_cast<std::int64_t>(n_rec);
    l.pub.padded_samples = static_cast<std::int64_t>(spr * n_rec - n);
    l.pub.record_duration = text;
  };
  if (format == EegFileFormat::gdf) {
    // The longest record of at most 1 s that divides the data and lasts a binary fraction of a
    // second; else one that still gives the rate back exactly; else the longest (SPR = 1 at worst).
    for (const int need : {2, 1, 0})
      for (u64 d : divisors) {
        const u128 num = static_cast<u128>(d) * r.q;
        if (d > 1 && num > r.p) continue;  // longer than 1 s
        if (rate_exactness(d, num, r.p, rec.srate_hz) < need) continue;
        const u128 g = std::gcd(static_cast<u64>(num), r.p);
        l.dur_num = static_cast<u64>(num / g);
        l.dur_den = r.p / static_cast<u64>(g);
        if (l.dur_num > 0xFFFFFFFFULL || l.dur_den > 0xFFFFFFFFULL)
          throw InvalidArgument("recording srate_hz", detail::to_text(rec.srate_hz),
                                "a rate whose record duration fits GDF's two 32-bit integers");
        use(d, n / d, std::to_string(l.dur_num) + "/" + std::to_string(l.dur_den));
        return l;
      }
  }
  // EDF/BDF: a divisor of at least 0.1 s and at most 1 s whose duration is written exactly in 8
  // characters, a binary fraction of a second if one is, else one that gives the rate back.
  for (const int need : {2, 1})
    for (u64 d : divisors) {
      const u128 num = static_cast<u128>(d) * r.q;
      if (num > r.p) continue;    // > 1 s
      if (num * 10 < r.p) break;  // < 0.1 s: the rest are shorter
      const Decimal dur = decimal(num, r.p, 7);
      if (dur.exact && dur.text.size() <= 8 && rate_exactness(d, num, r.p, rec.srate_hz) >= need &&
          n / d <= 99999999) {
        use(d, n / d, dur.text);
        return l;
      }
    }
  // Else whole seconds (k s hold k x P / Q samples), the last record padded.
  const u64 k = r.q / std::gcd(r.p, r.q);
  const u64 spr = k * r.p / r.q;
  const u64 n_rec = (n + spr - 1) / spr;
  if (n_rec > 99999999 || k > 99999999)
    throw InvalidArgument("recording samples", std::to_string(n), "at most 99999999 data records (EDF/BDF)");
  use(spr, n_rec, std::to_string(k));
  return l;
}

// ---------------------------------------------------------------------------------------------
// Output: path.part, renamed at the end.

class Output {
public:
  Output(const fs::path& final_path) : final_(final_path), part_(final_path.string() + ".part") {
    f_ = std::fopen(part_.c_str(), "wb");
    if (f_ == nullptr) fail("cannot create " + part_.string(), errno);
  }
  ~Output() {
    if (f_ != nullptr) std::fclose(f_);
    if (!done_) {
      std::error_code ec;
      fs::remove(part_, ec);
    }
  }
  Output(const Output&) = delete;
  Output& operator=(const Output&) = delete;

  void write(const std::vector<unsigned char>& b) {
    if (b.empty()) return;
    if (std::fwrite(b.data(), 1, b.size(), f_) != b.size()) fail("cannot write " + part_.string(), errno);
  }
  void commit() {
    const int closed = std::fclose(f_);
    f_ = nullptr;
    if (closed != 0) fail("cannot write " + part_.string(), errno);
    std::error_code ec;
    fs::rename(part_, final_, ec);
    if (ec) throw DataError("write_failed", final_.string() + ": cannot rename " + part_.string() + " to it: " + ec.message());
    done_ = true;
  }

private:
  [[noreturn]] void fail(const std::string& what, int err) const {
    throw DataError("write_failed", final_.string() + ": " + what + ": " + std::strerror(err != 0 ? err : EIO));
  }
  fs::path final_, part_;
  std::FILE* f_ = nullptr;
  bool done_ = false;
};

std::vector<Event> sorted_events(const Recording& rec) {
  std::vector<Event> ev = rec.events;
  std::stable_sort(ev.begin(), ev.end(), [](const Event& a, const Event& b) { return a.sample < b.sample; });
  return ev;
}

// ---------------------------------------------------------------------------------------------
// GDF 2.20

void write_gdf_file(const Recording& rec, const fs::path& path, const EegFileOptions& opt, const Layout& l) {
  const Unit unit = unit_of(opt.physical_unit);
  const std::size_t ns = static_cast<std::size_t>(rec.n_channels());
  for (Eigen::Index c = 0; c < rec.data.rows(); ++c)
    for (Eigen::Index s = 0; s < rec.data.cols(); ++s)
      if (std::abs(rec.data(c, s)) > static_cast<double>(std::numeric_limits<float>::max()))
        throw InvalidArgument("recording data", detail::to_text(rec.data(c, s)) + " at channel " + std::to_string(c + 1) +
                                                    " sample " + std::to_string(s),
                              "values within float32 (GDF float32 samples)");
  const std::size_t head_len = 256 * (ns + 1);
  std::vector<unsigned char> h(head_len, 0);
  put_text(h, 0, "GDF 2.20", 8);
  put_text(h, 8, opt.subject_code.empty() ? "X" : subfield(opt.subject_code), 66);  // patient: the code only
  // 74-83 reserved; 84 smoking..., 85 weight, 86 height, 87 sex/handedness: 0 = unknown
  put_text(h, 88, opt.recording_id, 64);
  // 152-167 location, 168 start date, 176 birth date: 0 = unknown
  put_le(h, 184, ns + 1, 2);  // header length in 256-byte blocks: no header 3
  // 186-191 patient classification, 192 equipment provider, 200 IP address, 206 head size,
  // 212 reference and 224 ground electrode positions: 0 = unknown
  put_le(h, 236, static_cast<u64>(l.pub.n_records), 8);
  put_le(h, 244, l.dur_num, 4);
  put_le(h, 248, l.dur_den, 4);
  put_le(h, 252, ns, 2);
  // Channel headers: each field for every channel in turn.
  const std::size_t o_label = 256, o_transducer = o_label + 16 * ns, o_dim = o_transducer + 80 * ns,
                    o_dimcode = o_dim + 6 * ns, o_pmin = o_dimcode + 2 * ns, o_pmax = o_pmin + 8 * ns,
                    o_dmin = o_pmax + 8 * ns, o_dmax = o_dmin + 8 * ns, o_lp = o_dmax + 8 * ns + 68 * ns,
                    o_hp = o_lp + 4 * ns, o_notch = o_hp + 4 * ns, o_spr = o_notch + 4 * ns, o_type = o_spr + 4 * ns,
                    o_xyz = o_type + 4 * ns, o_imp = o_xyz + 12 * ns;
  for (std::size_t k = 0; k < ns; ++k) {
    const auto row = rec.data.row(static_cast<Eigen::Index>(k)).cast<float>();
    double b = static_cast<double>(row.cwiseAbs().maxCoeff());
    if (!(b > 0.0)) b = 1.0;
    put_text(h, o_label + 16 * k, rec.channel_names[k], 16, '\0');
    put_text(h, o_dim + 6 * k, unit.text, 6, '\0');
    put_le(h, o_dimcode + 2 * k, unit.code, 2);
    put_f64(h, o_pmin + 8 * k, -b);
    put_f64(h, o_pmax + 8 * k, b);
    put_f64(h, o_dmin + 8 * k, -b);
    put_f64(h, o_dmax + 8 * k, b);
    const float unknown = std::numeric_limits<float>::quiet_NaN();
    put_f32(h, o_lp + 4 * k, unknown);
    put_f32(h, o_hp + 4 * k, unknown);
    put_f32(h, o_notch + 4 * k, unknown);
    put_le(h, o_spr + 4 * k, static_cast<u64>(l.pub.samples_per_record), 4);
    put_le(h, o_type + 4 * k, 16, 4);  // float32
    put_f32(h, o_imp + 4 * k, unknown);  // impedance (GDF >= 2.19), then 16 reserved bytes
  }
  Output out(path);
  out.write(h);
  const auto spr = static_cast<Eigen::Index>(l.pub.samples_per_record);
  std::vector<unsigned char> record(4 * ns * static_cast<std::size_t>(spr));
  for (std::int64_t r = 0; r < l.pub.n_records; ++r) {
    std::size_t at = 0;
    const Eigen::Index first = static_cast<Eigen::Index>(r) * spr;
    for (std::size_t k = 0; k < ns; ++k)
      for (Eigen::Index s = 0; s < spr; ++s, at += 4)
        put_f32(record, at, static_cast<float>(rec.data(static_cast<Eigen::Index>(k), first + s)));
    out.write(record);
  }
  // Event table, mode 3: POS (1-based), TYP, CHN, DUR.
  const std::vector<Event> ev = sorted_events(rec);
  if (!ev.empty()) {
    const std::size_t n = ev.size();
    std::vector<unsigned char> t(8 + 12 * n, 0);
    t[0] = 3;
    put_le(t, 1, n, 3);
    put_f32(t, 4, static_cast<float>(rec.srate_hz));
    for (std::size_t i = 0; i < n; ++i) {
      put_le(t, 8 + 4 * i, static_cast<u64>(ev[i].sample) + 1, 4);
      put_le(t, 8 + 4 * n + 2 * i, static_cast<u64>(ev[i].code), 2);
      put_le(t, 8 + 6 * n + 2 * i, 0, 2);
      put_le(t, 8 + 8 * n + 4 * i, static_cast<u64>(ev[i].duration_samples), 4);
    }
    out.write(t);
  }
  out.commit();
}

// ---------------------------------------------------------------------------------------------
// EDF+ / BDF+

void write_edf_file(const Recording& rec, const fs::path& path, const EegFileOptions& opt, const Layout& l, bool bdf) {
  const Unit unit = unit_of(opt.physical_unit);
  const Rate rate = rational_rate(rec.srate_hz);
  const std::size_t ns = static_cast<std::size_t>(rec.n_channels());
  const std::size_t bytes = bdf ? 3 : 2;
  const long long dig_max = bdf ? 8388607 : 32767;
  const auto spr = static_cast<u64>(l.pub.samples_per_record);
  const auto n_rec = static_cast<u64>(l.pub.n_records);
  const auto n = static_cast<u64>(rec.n_samples());

  // Physical ranges, and the scaling every reader derives from the header's text.
  std::vector<std::string> pmax_text(ns);
  std::vector<double> gain(ns), offset(ns);
  for (std::size_t k = 0; k < ns; ++k) {
    double b = rec.data.row(static_cast<Eigen::Index>(k)).cwiseAbs().maxCoeff();
    if (!(b > 0.0)) b = 1.0;
    pmax_text[k] = range_text(b, static_cast<int>(k));
    const double pmax = std::strtod(pmax_text[k].c_str(), nullptr), pmin = -pmax;
    gain[k] = (pmax - pmin) / static_cast<double>(2 * dig_max);
    offset[k] = pmin - gain[k] * static_cast<double>(-dig_max);
  }

  // Annotations: each record's time-keeping TAL, then the TALs of the events in it.
  const std::vector<Event> ev = sorted_events(rec);
  std::vector<std::string> tals(n_rec);
  // (Appended piece by piece: GCC 12 warns, wrongly, on "+" + std::string here.)
  for (u64 r = 0; r < n_rec; ++r) {
    std::string& t = tals[r];
    t.push_back('+');
    t.append(seconds_text(r * spr, rate));
    t.append("\x14\x14");
    t.push_back('\0');
  }
  for (const Event& e : ev) {
    std::string& t = tals[std::min(static_cast<u64>(e.sample) / spr, n_rec - 1)];
    t.push_back('+');
    t.append(seconds_text(static_cast<u64>(e.sample), rate));
    if (e.duration_samples > 0) {
      t.push_back('\x15');
      t.append(seconds_text(static_cast<u64>(e.duration_samples), rate));
    }
    t.push_back('\x14');
    t.append(e.label.empty() ? std::to_string(e.code) : e.label);
    t.push_back('\x14');
    t.push_back('\0');
  }
  std::size_t ann_bytes = 0;
  for (const auto& t : tals) ann_bytes = std::max(ann_bytes, t.size());
  const std::size_t ann_spr = (ann_bytes + bytes - 1) / bytes;

  const std::size_t nsig = ns + 1;
  std::vector<unsigned char> h(256 * (nsig + 1), ' ');
  if (bdf) {
    h[0] = 0xFF;
    put_text(h, 1, "BIOSEMI", 7);
  } else {
    put_text(h, 0, "0", 8);
  }
  put_text(h, 8, subfield(opt.subject_code) + " X X X", 80);
  put_text(h, 88, "Startdate X " + subfield(opt.recording_id) + " X X", 80);
  put_text(h, 168, "01.01.85", 8);  // EDF+: the start date is unknown (recording field "Startdate X")
  put_text(h, 176, "00.00.00", 8);
  put_text(h, 184, std::to_string(h.size()), 8);
  put_text(h, 192, bdf ? "BDF+C" : "EDF+C", 44);
  put_text(h, 236, std::to_string(n_rec), 8);
  put_text(h, 244, l.pub.record_duration, 8);
  put_text(h, 252, std::to_string(nsig), 4);
  const std::size_t o_label = 256, o_transducer = o_label + 16 * nsig, o_dim = o_transducer + 80 * nsig,
                    o_pmin = o_dim + 8 * nsig, o_pmax = o_pmin + 8 * nsig, o_dmin = o_pmax + 8 * nsig,
                    o_dmax = o_dmin + 8 * nsig, o_filter = o_dmax + 8 * nsig, o_spr = o_filter + 80 * nsig;
  for (std::size_t k = 0; k < nsig; ++k) {
    const bool ann = k == ns;
    put_text(h, o_label + 16 * k, ann ? (bdf ? "BDF Annotations" : "EDF Annotations") : rec.channel_names[k], 16);
    put_text(h, o_dim + 8 * k, ann ? "" : unit.text, 8);
    put_text(h, o_pmin + 8 * k, ann ? "-1" : "-" + pmax_text[k], 8);
    put_text(h, o_pmax + 8 * k, ann ? "1" : pmax_text[k], 8);
    put_text(h, o_dmin + 8 * k, std::to_string(ann ? -dig_max - 1 : -dig_max), 8);
    put_text(h, o_dmax + 8 * k, std::to_string(dig_max), 8);
    put_text(h, o_spr + 8 * k, std::to_string(ann ? ann_spr : spr), 8);
  }

  Output out(path);
  out.write(h);
  std::vector<unsigned char> record(bytes * (ns * spr + ann_spr));
  for (u64 r = 0; r < n_rec; ++r) {
    std::size_t at = 0;
    for (std::size_t k = 0; k < ns; ++k) {
      for (u64 s = 0; s < spr; ++s, at += bytes) {
        const u64 t = r * spr + s;
        long long d = 0;  // padding after the end: 0 (physical 0, offset is 0)
        if (t < n) {
          const double x = rec.data(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(t));
          d = std::llround((x - offset[k]) / gain[k]);
          d = std::clamp(d, -dig_max, dig_max);
        }
        put_le(record, at, static_cast<u64>(d), bytes);  // two's complement, little-endian
      }
    }
    std::fill(record.begin() + static_cast<std::ptrdiff_t>(at), record.end(), 0);
    std::memcpy(record.data() + at, tals[r].data(), tals[r].size());
    out.write(record);
  }
  out.commit();
}

}  // namespace

const char* to_string(EegFileFormat format) {
  switch (format) {
    case EegFileFormat::gdf: return "gdf";
    case EegFileFormat::edf: return "edf";
    case EegFileFormat::bdf: return "bdf";
  }
  return "?";
}

EegFileFormat eeg_file_format_from(const std::string& name) {
  if (name == "gdf") return EegFileFormat::gdf;
  if (name == "edf") return EegFileFormat::edf;
  if (name == "bdf") return EegFileFormat::bdf;
  throw InvalidArgument("format", quoted(name), "gdf | edf | bdf");
}

EegRecordLayout eeg_record_layout(const Recording& recording, EegFileFormat format) {
  return layout_of(recording, format).pub;
}

void write_eeg_file(const Recording& recording, const fs::path& path, EegFileFormat format, const EegFileOptions& options) {
  check_options(options);
  check_recording(recording, format);
  const Layout l = layout_of(recording, format);
  if (format == EegFileFormat::gdf)
    write_gdf_file(recording, path, options, l);
  else
    write_edf_file(recording, path, options, l, format == EegFileFormat::bdf);
}

void write_gdf(const Recording& recording, const fs::path& path, const GdfWriteOptions& options) {
  try {
    write_eeg_file(recording, path, EegFileFormat::gdf, {options.subject_code, options.recording_id, options.physical_unit});
  } catch (const InvalidArgument& e) {
    if (e.param().rfind("EegFileOptions::", 0) == 0) throw e.renamed("GdfWriteOptions::" + e.param().substr(16));
    throw;
  }
}

}  // namespace reach::eeg
