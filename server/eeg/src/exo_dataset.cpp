#include "reach/eeg/exo_dataset.hpp"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <system_error>
#include <unordered_map>

#include "reach/core/errors.hpp"

namespace fs = std::filesystem;

namespace reach::eeg {
namespace {

// ---------------------------------------------------------------------------------------------
// A small RFC 4180 reader: comma separated, fields may be quoted ("" is an escaped quote, quoted
// fields may hold commas and line breaks), LF or CRLF line ends, an optional UTF-8 BOM, blank
// lines skipped. Every error names the file and the line.
// ---------------------------------------------------------------------------------------------
struct CsvRow {
  std::size_t line = 0;  // 1-based line where the record starts
  std::vector<std::string> fields;
};

struct CsvTable {
  fs::path file;
  std::vector<std::string> header;
  std::vector<CsvRow> rows;

  std::size_t column(const std::string& name) const {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return i;
    std::string found;
    for (const auto& h : header) found += (found.empty() ? "" : ",") + h;
    throw DataError("parse", file.string() + ": expected a column '" + name +
                                 "' in the header, found columns: " + found);
  }
};

std::string read_whole_file(const fs::path& file, const std::string& what) {
  std::error_code ec;
  const auto st = fs::status(file, ec);
  if (ec || !fs::exists(st))
    throw DataError("not_found", file.string() + ": " + what + " not found");
  if (!fs::is_regular_file(st))
    throw DataError("not_found", file.string() + ": expected a regular file (" + what +
                                     "), found something else (a directory?)");
  std::ifstream in(file, std::ios::binary);
  if (!in) throw DataError("not_found", file.string() + ": " + what + " cannot be opened");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw DataError("parse", file.string() + ": read error in " + what);
  return text;
}

// A quoted field from text[i] (its opening quote) up to the closing quote, "" read as one
// quote; i is left after the closing quote and line counts the line ends inside.
void read_quoted_field(const std::string& text, std::size_t& i, std::size_t& line, std::string& field,
                       const fs::path& file) {
  const std::size_t start_line = line;
  ++i;
  for (;;) {
    if (i >= text.size())
      throw DataError("parse", file.string() + " line " + std::to_string(start_line) +
                                   ": expected a closing quote, found the end of the file");
    if (text[i] == '"') {
      if (i + 1 < text.size() && text[i + 1] == '"') {
        field += '"';
        i += 2;
        continue;
      }
      ++i;
      break;
    }
    if (text[i] == '\n') ++line;
    field += text[i++];
  }
  if (i < text.size() && text[i] != ',' && text[i] != '\n' && text[i] != '\r')
    throw DataError("parse", file.string() + " line " + std::to_string(line) +
                                 ": expected a comma or a line end after a closing quote, "
                                 "found '" + std::string(1, text[i]) + "'");
}

// The records of a CSV text (after a UTF-8 BOM), blank lines left out.
std::vector<CsvRow> parse_csv_records(const std::string& text, const fs::path& file) {
  std::size_t i = 0;
  if (text.size() >= 3 && static_cast<unsigned char>(text[0]) == 0xEF &&
      static_cast<unsigned char>(text[1]) == 0xBB && static_cast<unsigned char>(text[2]) == 0xBF)
    i = 3;

  std::size_t line = 1;
  std::vector<CsvRow> records;
  while (i < text.size()) {
    CsvRow row;
    row.line = line;
    std::string field;
    bool quoted_field = false;  // the current field is quoted
    bool end_of_record = false;
    while (!end_of_record) {
      if (i >= text.size()) {
        row.fields.push_back(std::move(field));
        break;
      }
      const char ch = text[i];
      if (ch == '"' && field.empty() && !quoted_field) {
        quoted_field = true;
        read_quoted_field(text, i, line, field, file);
        continue;
      }
      if (ch == ',') {
        row.fields.push_back(std::move(field));
        field.clear();
        quoted_field = false;
        ++i;
        continue;
      }
      if (ch == '\r' || ch == '\n') {
        if (ch == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
        ++i;
        ++line;
        row.fields.push_back(std::move(field));
        end_of_record = true;
        continue;
      }
      if (ch == '"')
        throw DataError("parse", file.string() + " line " + std::to_string(line) +
                                     ": expected a quote only at the start of a field, found one "
                                     "inside an unquoted field");
      field += ch;
      ++i;
    }
    const bool blank = row.fields.size() == 1 && row.fields[0].empty() && !quoted_field;
    if (!blank) records.push_back(std::move(row));
  }
  return records;
}

CsvTable read_csv(const fs::path& file, const std::string& what) {
  const std::string text = read_whole_file(file, what);
  CsvTable table;
  table.file = file;
  std::vector<CsvRow> records = parse_csv_records(text, file);

  if (records.empty())
    throw DataError("parse", file.string() + ": " + what + " is empty, expected a header line");
  table.header = std::move(records.front().fields);
  for (auto& h : table.header) {
    while (!h.empty() && (h.back() == ' ' || h.back() == '\t')) h.pop_back();
    while (!h.empty() && (h.front() == ' ' || h.front() == '\t')) h.erase(h.begin());
  }
  for (std::size_t a = 0; a < table.header.size(); ++a)
    for (std::size_t b = a + 1; b < table.header.size(); ++b)
      if (table.header[a] == table.header[b])
        throw DataError("parse", file.string() + ": expected unique column names, found '" +
                                     table.header[a] + "' twice in the header");
  for (std::size_t r = 1; r < records.size(); ++r) {
    if (records[r].fields.size() != table.header.size())
      throw DataError("parse", file.string() + " line " + std::to_string(records[r].line) +
                                   ": expected " + std::to_string(table.header.size()) +
                                   " fields (as in the header), found " +
                                   std::to_string(records[r].fields.size()));
    table.rows.push_back(std::move(records[r]));
  }
  return table;
}

std::string_view trimmed(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

// Typed access to the fields of one row, with messages naming file, line and column.
class RowReader {
public:
  RowReader(const CsvTable& t, const CsvRow& r) : table_(t), row_(r) {}

  std::string text(std::size_t col) const { return row_.fields[col]; }

  std::string required_text(std::size_t col) const {
    const auto v = trimmed(row_.fields[col]);
    if (v.empty()) fail(col, "a non-empty value", "an empty field");
    return std::string(v);
  }

  std::int64_t integer(std::size_t col) const {
    const auto v = trimmed(row_.fields[col]);
    std::int64_t out = 0;
    const auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), out);
    if (v.empty() || ec != std::errc() || p != v.data() + v.size())
      fail(col, "an integer", "'" + row_.fields[col] + "'");
    return out;
  }

  int small_integer(std::size_t col) const {
    const auto v = integer(col);
    if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max())
      fail(col, "an integer in the int range", std::to_string(v));
    return static_cast<int>(v);
  }

  // empty_value: what an empty field means (NaN: an empty field is an error).
  double real(std::size_t col, double empty_value = std::numeric_limits<double>::quiet_NaN()) const {
    const auto v = trimmed(row_.fields[col]);
    if (v.empty()) {
      if (std::isnan(empty_value)) fail(col, "a number", "an empty field");
      return empty_value;
    }
    double out = 0.0;
    const auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), out);
    if (ec != std::errc() || p != v.data() + v.size() || !std::isfinite(out))
      fail(col, "a finite number", "'" + row_.fields[col] + "'");
    return out;
  }

  [[noreturn]] void fail(std::size_t col, const std::string& expected,
                         const std::string& found) const {
    throw DataError("parse", table_.file.string() + " line " + std::to_string(row_.line) +
                                 ", column '" + table_.header[col] + "': expected " + expected +
                                 ", found " + found);
  }

  std::string where() const {
    return table_.file.string() + " line " + std::to_string(row_.line);
  }

private:
  const CsvTable& table_;
  const CsvRow& row_;
};

}  // namespace

const std::vector<std::string>& ExoDataset::channel_names() {
  static const std::vector<std::string> names = {"Oz", "O1", "O2", "PO3", "POz", "PO7", "PO8", "PO4"};
  return names;
}

namespace {

// sessions.csv: the sessions in file order, their index by id, and the trial count each declares.
struct SessionsTable {
  std::vector<ExoSession> sessions;
  std::unordered_map<std::string, std::size_t> index;
  std::vector<std::int64_t> declared_trials;
};

SessionsTable read_sessions(const fs::path& dir) {
  const CsvTable sessions = read_csv(dir / "sessions.csv", "sessions table");
  const std::size_t c_id = sessions.column("session_id"), c_subject = sessions.column("subject"),
                    c_file = sessions.column("file"), c_ns = sessions.column("n_samples"),
                    c_nch = sessions.column("n_channels"), c_dur = sessions.column("duration_s"),
                    c_ntr = sessions.column("n_trials"), c_l2c = sessions.column("label_to_cue_s"),
                    c_spacing = sessions.column("trial_spacing_s"), c_note = sessions.column("note");

  SessionsTable t;
  for (const auto& row : sessions.rows) {
    const RowReader r(sessions, row);
    ExoSession s;
    s.session_id = r.required_text(c_id);
    s.subject = r.required_text(c_subject);
    s.file = (dir / fs::path(r.required_text(c_file))).lexically_normal();
    s.n_samples = r.integer(c_ns);
    if (s.n_samples <= 0) r.fail(c_ns, "a positive number of samples", std::to_string(s.n_samples));
    s.n_channels = r.small_integer(c_nch);
    if (s.n_channels != static_cast<int>(ExoDataset::channel_names().size()))
      throw DataError("bad_shape", r.where() + ", session " + s.session_id + ": expected " +
                                       std::to_string(ExoDataset::channel_names().size()) +
                                       " channels (the layout of this data set), found " +
                                       std::to_string(s.n_channels));
    (void)r.real(c_dur);  // validated, not stored (it is n_samples / 256)
    const std::int64_t n_trials = r.integer(c_ntr);
    if (n_trials < 0) r.fail(c_ntr, "a non-negative trial count", std::to_string(n_trials));
    s.label_to_cue_s = r.real(c_l2c);
    s.trial_spacing_s = r.real(c_spacing);
    s.note = r.text(c_note);
    s.duplicate = trimmed(s.note).substr(0, 9) == "DUPLICATE";
    if (!t.index.emplace(s.session_id, t.sessions.size()).second)
      throw DataError("parse", r.where() + ": expected unique session ids, found '" +
                                   s.session_id + "' a second time");
    t.sessions.push_back(std::move(s));
    t.declared_trials.push_back(n_trials);
  }
  return t;
}

// trials.csv: each trial into its session, checked against sessions.csv.
void read_trials(const fs::path& dir, SessionsTable& t) {
  const CsvTable trials = read_csv(dir / "trials.csv", "trials table");
  const std::size_t t_id = trials.column("session_id"), t_subject = trials.column("subject"),
                    t_trial = trials.column("trial"), t_cue = trials.column("cue_index"),
                    t_code = trials.column("code"), t_label = trials.column("label"),
                    t_freq = trials.column("freq_hz"),
                    t_led = trials.column("freq_led_measured_hz");
  for (const auto& row : trials.rows) {
    const RowReader r(trials, row);
    const std::string id = r.required_text(t_id);
    const auto it = t.index.find(id);
    if (it == t.index.end())
      throw DataError("inconsistent", r.where() + ": expected a session listed in " +
                                          (dir / "sessions.csv").string() +
                                          ", found unknown session '" + id + "'");
    ExoSession& s = t.sessions[it->second];
    const std::string subject = r.required_text(t_subject);
    if (subject != s.subject)
      throw DataError("inconsistent", r.where() + ": expected subject '" + s.subject +
                                          "' (as sessions.csv says for " + id + "), found '" +
                                          subject + "'");
    ExoTrial trial;
    trial.trial = r.small_integer(t_trial);
    if (trial.trial < 0) r.fail(t_trial, "a non-negative trial index", std::to_string(trial.trial));
    trial.cue_index = r.integer(t_cue);
    if (trial.cue_index < 0 || trial.cue_index >= s.n_samples)
      r.fail(t_cue, "a sample index in [0, " + std::to_string(s.n_samples) + ") of session " + id,
             std::to_string(trial.cue_index));
    trial.code = r.small_integer(t_code);
    trial.label = r.required_text(t_label);
    trial.freq_hz = r.real(t_freq, 0.0);
    trial.freq_led_measured_hz = r.real(t_led, 0.0);
    s.trials.push_back(std::move(trial));
  }
}

void check_trial_counts(const fs::path& dir, const SessionsTable& t) {
  for (std::size_t k = 0; k < t.sessions.size(); ++k) {
    const auto& s = t.sessions[k];
    if (static_cast<std::int64_t>(s.trials.size()) != t.declared_trials[k])
      throw DataError("inconsistent", (dir / "trials.csv").string() + ": expected " +
                                          std::to_string(t.declared_trials[k]) +
                                          " trials for session " + s.session_id +
                                          " (its n_trials in sessions.csv), found " +
                                          std::to_string(s.trials.size()));
  }
}

}  // namespace

ExoDataset ExoDataset::open(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw DataError("not_found", dir.string() +
                                     ": expected the data set folder (with sessions.csv, "
                                     "trials.csv and eeg/), found no such directory");
  ExoDataset ds;
  ds.dir_ = fs::absolute(dir, ec).lexically_normal();
  if (ec) ds.dir_ = dir;
  SessionsTable t = read_sessions(ds.dir_);
  read_trials(ds.dir_, t);
  check_trial_counts(ds.dir_, t);
  ds.sessions_ = std::move(t.sessions);
  return ds;
}

std::vector<std::string> ExoDataset::subjects() const {
  std::vector<std::string> out;
  for (const auto& s : sessions_) out.push_back(s.subject);
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

std::vector<const ExoSession*> ExoDataset::sessions_of(const std::string& subject) const {
  std::vector<const ExoSession*> out;
  for (const auto& s : sessions_)
    if (s.subject == subject) out.push_back(&s);
  return out;
}

Recording ExoDataset::load(const ExoSession& session) const {
  const fs::path& file = session.file;
  const std::string who = file.string() + " (session " + session.session_id + ")";
  if (session.n_samples <= 0 || session.n_channels <= 0)
    throw DataError("bad_shape", who + ": expected positive n_samples and n_channels, found " +
                                     std::to_string(session.n_samples) + " and " +
                                     std::to_string(session.n_channels));
  if (session.n_samples > std::numeric_limits<std::int64_t>::max() / 4 / session.n_channels)
    throw DataError("bad_shape", who + ": n_samples " + std::to_string(session.n_samples) +
                                     " is too large");
  const std::uintmax_t expected = static_cast<std::uintmax_t>(session.n_samples) *
                                  static_cast<std::uintmax_t>(session.n_channels) * 4u;

  std::error_code ec;
  const auto st = fs::status(file, ec);
  if (ec || !fs::exists(st))
    throw DataError("not_found", who + ": EEG file not found, expected " +
                                     std::to_string(expected) + " bytes of float32 samples");
  if (!fs::is_regular_file(st))
    throw DataError("not_found", who + ": expected a regular file, found something else");
  const std::uintmax_t found = fs::file_size(file, ec);
  if (ec) throw DataError("not_found", who + ": cannot read the file size: " + ec.message());
  const std::string sizes = "expected " + std::to_string(expected) + " bytes (" +
                            std::to_string(session.n_samples) + " samples x " +
                            std::to_string(session.n_channels) + " channels x 4), found " +
                            std::to_string(found) + " bytes";
  if (found < expected) throw DataError("truncated", who + ": file is truncated: " + sizes);
  if (found > expected) throw DataError("bad_shape", who + ": file is too long: " + sizes);

  // Sample-major interleaved = column-major (channels, samples): read straight into the matrix.
  Eigen::MatrixXf raw(session.n_channels, session.n_samples);
  std::ifstream in(file, std::ios::binary);
  if (!in) throw DataError("not_found", who + ": cannot be opened");
  in.read(reinterpret_cast<char*>(raw.data()), static_cast<std::streamsize>(expected));
  if (static_cast<std::uintmax_t>(in.gcount()) != expected)
    throw DataError("truncated", who + ": expected to read " + std::to_string(expected) +
                                     " bytes, read " + std::to_string(in.gcount()));
  if constexpr (std::endian::native == std::endian::big) {
    float* p = raw.data();
    for (Eigen::Index k = 0; k < raw.size(); ++k) {
      std::uint32_t u;
      std::memcpy(&u, p + k, 4);
      u = __builtin_bswap32(u);
      std::memcpy(p + k, &u, 4);
    }
  }

  Recording rec;
  rec.srate_hz = kSrateHz;
  rec.source = file;
  rec.channel_names = channel_names();
  rec.channel_names.resize(static_cast<std::size_t>(session.n_channels));
  rec.data = raw.cast<double>();
  require_finite(rec);
  for (const auto& t : session.trials) {
    if (t.cue_index < 0 || t.cue_index >= session.n_samples)
      throw DataError("inconsistent", who + ": expected trial cues in [0, " +
                                          std::to_string(session.n_samples) + "), found " +
                                          std::to_string(t.cue_index) + " for trial " +
                                          std::to_string(t.trial));
    Event e;
    e.sample = t.cue_index;
    e.code = t.code;
    e.label = t.label;
    rec.events.push_back(std::move(e));
  }
  sort_events(rec);
  return rec;
}

}  // namespace reach::eeg
