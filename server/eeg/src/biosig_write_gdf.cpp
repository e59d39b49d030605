// GDF 2.20 written byte by byte to its specification: float32 samples, event table mode 3.
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "biosig_writing.hpp"
#include "reach/core/errors.hpp"

namespace fs = std::filesystem;

namespace reach::eeg::writing {
namespace {

void check_float32_range(const Recording& rec) {
  for (Eigen::Index c = 0; c < rec.data.rows(); ++c)
    for (Eigen::Index s = 0; s < rec.data.cols(); ++s)
      if (std::abs(rec.data(c, s)) > static_cast<double>(std::numeric_limits<float>::max()))
        throw InvalidArgument("recording data", detail::to_text(rec.data(c, s)) + " at channel " + std::to_string(c + 1) +
                                                    " sample " + std::to_string(s),
                              "values within float32 (GDF float32 samples)");
}

// The fixed header and the channel headers (each field for every channel in turn), no header 3.
std::vector<unsigned char> gdf_header(const Recording& rec, const EegFileOptions& opt, const Layout& l) {
  const Unit unit = unit_of(opt.physical_unit);
  const std::size_t ns = static_cast<std::size_t>(rec.n_channels());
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
  return h;
}

void write_gdf_records(const Recording& rec, const Layout& l, Output& out) {
  const std::size_t ns = static_cast<std::size_t>(rec.n_channels());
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
}

// Event table, mode 3: POS (1-based), TYP, CHN, DUR; nothing without events.
std::vector<unsigned char> gdf_event_table(const Recording& rec) {
  const std::vector<Event> ev = sorted_events(rec);
  if (ev.empty()) return {};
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
  return t;
}

}  // namespace

void write_gdf_file(const Recording& rec, const fs::path& path, const EegFileOptions& opt, const Layout& l) {
  check_float32_range(rec);
  const std::vector<unsigned char> h = gdf_header(rec, opt, l);
  Output out(path);
  out.write(h);
  write_gdf_records(rec, l, out);
  out.write(gdf_event_table(rec));  // Output::write skips an empty table
  out.commit();
}

}  // namespace reach::eeg::writing
