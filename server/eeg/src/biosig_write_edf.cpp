// EDF+ and BDF+ written byte by byte to their specifications: 16- or 24-bit samples scaled from
// the physical range the header's text gives, and an annotations channel of TALs.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "biosig_writing.hpp"
#include "reach/core/errors.hpp"

namespace fs = std::filesystem;

namespace reach::eeg::writing {
namespace {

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

// Physical ranges, and the scaling every reader derives from the header's text.
struct Scaling {
  long long dig_max = 0;
  std::vector<std::string> pmax_text;
  std::vector<double> gain, offset;
};

Scaling scaling_of(const Recording& rec, bool bdf) {
  const std::size_t ns = static_cast<std::size_t>(rec.n_channels());
  Scaling sc;
  sc.dig_max = bdf ? 8388607 : 32767;
  sc.pmax_text.resize(ns);
  sc.gain.resize(ns);
  sc.offset.resize(ns);
  for (std::size_t k = 0; k < ns; ++k) {
    double b = rec.data.row(static_cast<Eigen::Index>(k)).cwiseAbs().maxCoeff();
    if (!(b > 0.0)) b = 1.0;
    sc.pmax_text[k] = range_text(b, static_cast<int>(k));
    const double pmax = std::strtod(sc.pmax_text[k].c_str(), nullptr), pmin = -pmax;
    sc.gain[k] = (pmax - pmin) / static_cast<double>(2 * sc.dig_max);
    sc.offset[k] = pmin - sc.gain[k] * static_cast<double>(-sc.dig_max);
  }
  return sc;
}

// Annotations: each record's time-keeping TAL, then the TALs of the events in it.
std::vector<std::string> annotation_tals(const Recording& rec, const Rate& rate, u64 spr, u64 n_rec) {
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
  return tals;
}

// The fixed header and the signal headers: the data channels, then the annotations channel of
// ann_spr samples.
std::vector<unsigned char> edf_header(const Recording& rec, const EegFileOptions& opt, const Layout& l, bool bdf,
                                      const Scaling& sc, std::size_t ann_spr) {
  const Unit unit = unit_of(opt.physical_unit);
  const std::size_t ns = static_cast<std::size_t>(rec.n_channels());
  const long long dig_max = sc.dig_max;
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
  put_text(h, 236, std::to_string(static_cast<u64>(l.pub.n_records)), 8);
  put_text(h, 244, l.pub.record_duration, 8);
  put_text(h, 252, std::to_string(nsig), 4);
  const std::size_t o_label = 256, o_transducer = o_label + 16 * nsig, o_dim = o_transducer + 80 * nsig,
                    o_pmin = o_dim + 8 * nsig, o_pmax = o_pmin + 8 * nsig, o_dmin = o_pmax + 8 * nsig,
                    o_dmax = o_dmin + 8 * nsig, o_filter = o_dmax + 8 * nsig, o_spr = o_filter + 80 * nsig;
  const auto spr = static_cast<u64>(l.pub.samples_per_record);
  for (std::size_t k = 0; k < nsig; ++k) {
    const bool ann = k == ns;
    put_text(h, o_label + 16 * k, ann ? (bdf ? "BDF Annotations" : "EDF Annotations") : rec.channel_names[k], 16);
    put_text(h, o_dim + 8 * k, ann ? "" : unit.text, 8);
    put_text(h, o_pmin + 8 * k, ann ? "-1" : "-" + sc.pmax_text[k], 8);
    put_text(h, o_pmax + 8 * k, ann ? "1" : sc.pmax_text[k], 8);
    put_text(h, o_dmin + 8 * k, std::to_string(ann ? -dig_max - 1 : -dig_max), 8);
    put_text(h, o_dmax + 8 * k, std::to_string(dig_max), 8);
    put_text(h, o_spr + 8 * k, std::to_string(ann ? ann_spr : spr), 8);
  }
  return h;
}

void write_edf_records(const Recording& rec, const Layout& l, const Scaling& sc, const std::vector<std::string>& tals,
                       std::size_t bytes, std::size_t ann_spr, Output& out) {
  const std::size_t ns = static_cast<std::size_t>(rec.n_channels());
  const auto spr = static_cast<u64>(l.pub.samples_per_record);
  const auto n_rec = static_cast<u64>(l.pub.n_records);
  const auto n = static_cast<u64>(rec.n_samples());
  const long long dig_max = sc.dig_max;
  std::vector<unsigned char> record(bytes * (ns * spr + ann_spr));
  for (u64 r = 0; r < n_rec; ++r) {
    std::size_t at = 0;
    for (std::size_t k = 0; k < ns; ++k) {
      for (u64 s = 0; s < spr; ++s, at += bytes) {
        const u64 t = r * spr + s;
        long long d = 0;  // padding after the end: 0 (physical 0, offset is 0)
        if (t < n) {
          const double x = rec.data(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(t));
          d = std::llround((x - sc.offset[k]) / sc.gain[k]);
          d = std::clamp(d, -dig_max, dig_max);
        }
        put_le(record, at, static_cast<u64>(d), bytes);  // two's complement, little-endian
      }
    }
    std::fill(record.begin() + static_cast<std::ptrdiff_t>(at), record.end(), 0);
    std::memcpy(record.data() + at, tals[r].data(), tals[r].size());
    out.write(record);
  }
}

}  // namespace

void write_edf_file(const Recording& rec, const fs::path& path, const EegFileOptions& opt, const Layout& l, bool bdf) {
  const Rate rate = rational_rate(rec.srate_hz);
  const std::size_t bytes = bdf ? 3 : 2;
  const Scaling sc = scaling_of(rec, bdf);
  const std::vector<std::string> tals =
      annotation_tals(rec, rate, static_cast<u64>(l.pub.samples_per_record), static_cast<u64>(l.pub.n_records));
  std::size_t ann_bytes = 0;
  for (const auto& t : tals) ann_bytes = std::max(ann_bytes, t.size());
  const std::size_t ann_spr = (ann_bytes + bytes - 1) / bytes;
  const std::vector<unsigned char> h = edf_header(rec, opt, l, bdf, sc, ann_spr);
  Output out(path);
  out.write(h);
  write_edf_records(rec, l, sc, tals, bytes, ann_spr, out);
  out.commit();
}

}  // namespace reach::eeg::writing
