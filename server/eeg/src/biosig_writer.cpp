// GDF 2.20, EDF+ and BDF+ written byte by byte to their specifications (see biosig_writer.hpp):
// what the formats can hold, checked before anything is written, and the entry points.
#include "reach/eeg/biosig_writer.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "biosig_writing.hpp"
#include "reach/core/errors.hpp"

namespace fs = std::filesystem;

namespace reach::eeg {
namespace {

using writing::quoted;
using writing::unit_of;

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
  return writing::layout_of(recording, format).pub;
}

void write_eeg_file(const Recording& recording, const fs::path& path, EegFileFormat format, const EegFileOptions& options) {
  check_options(options);
  check_recording(recording, format);
  const writing::Layout l = writing::layout_of(recording, format);
  if (format == EegFileFormat::gdf)
    writing::write_gdf_file(recording, path, options, l);
  else
    writing::write_edf_file(recording, path, options, l, format == EegFileFormat::bdf);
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
