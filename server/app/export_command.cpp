// `reach export`: recordings as files other EEG tools open (eeg::write_eeg_file: GDF 2.20, EDF+,
// BDF+), one kept recording or a BIDS-EEG folder of everything a store holds.
//
//   reach export --recording PATH.json --format gdf|edf|bdf --out FILE [--subject CODE]
//   reach export --bids DIR --db PATH|URL [--var DIR] [--subject CODE] [--format edf|bdf]
//
// BIDS (1.8.0, EEG): sub-<label>/eeg/sub-<label>_task-<task>_run-<n>_eeg.edf (or .bdf) with its
// _events.tsv (onset and duration in s, trial_type = the marker's label or n/a, value = its
// code, sample = its 0-based sample), _channels.tsv and _eeg.json; participants.tsv
// (participant_id only: no personal data) and dataset_description.json at the top.
// - Subject labels: BIDS labels are letters and digits only, so a code keeps its letters and
//   digits and drops the rest ("S-01" -> "S01"); a code with none left, or whose label an
//   earlier subject (by store id) already has, gets "id<store id>" appended ("id7", "S01id7").
//   The files' patient field holds the label too.
// - Tasks: "calibration" for the server's calibration recordings and for uploads a calibration
//   was trained from; "reaching" for the others (sessions' recordings, other uploads). Runs are
//   numbered 1, 2, ... per subject and task in recording id order.
// - Recording files are under the service's var directory: --var, or as `reach serve` has it
//   by default, the SQLite file's directory or ./var for a PostgreSQL URL. The
//   server's own (reach-f32) through eeg::load_raw, gdf/edf/bdf uploads through eeg::read_biosig (their samples are taken as
//   µV, as the service does). Skipped with a line on stderr: .mat uploads (epochs, not a
//   continuous recording) and recordings still being written (meta.status "recording").
// - RecordingDuration is the length of the data file: with the EDF/BDF padding of a length that
//   no short record divides (biosig_writer.hpp), up to 1 s more than the recording.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "reach/core/errors.hpp"
#include "reach/db/store.hpp"
#include "reach/eeg/biosig_reader.hpp"
#include "reach/eeg/biosig_writer.hpp"
#include "reach/eeg/raw_recording.hpp"
#include "reach/service/config.hpp"

#ifndef REACH_VERSION
#define REACH_VERSION "0.0.0"
#endif

namespace reach::app {
namespace {

namespace fs = std::filesystem;

struct ExportArgs {
  std::string recording, bids, db, var, out, subject;
  std::string format;
};

// Seconds as TSV/JSON text: up to 10 decimals, no trailing zeros.
std::string seconds(double s) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(10) << s;
  std::string t = o.str();
  while (!t.empty() && t.back() == '0') t.pop_back();
  if (!t.empty() && t.back() == '.') t.pop_back();
  return t.empty() ? "0" : t;
}

// A recording in the server's own layout (PATH.json + PATH.f32): a calibration's or a session's.
eeg::Recording load_kept(const fs::path& path) { return eeg::load_raw(path); }

void write_text(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
  out.close();
  if (!out) throw DataError("write_failed", p.string() + ": cannot write the file");
}

int export_recording(const ExportArgs& a) {
  if (a.format.empty()) throw UsageError("--format", "missing", "gdf | edf | bdf with --recording");
  if (a.out.empty()) throw UsageError("--out", "missing", "the file to write, with --recording");
  const eeg::EegFileFormat format = eeg::eeg_file_format_from(a.format);
  const eeg::Recording rec = load_kept(a.recording);
  std::string id = fs::path(a.recording).stem().string();
  if (id.size() > 64) id.resize(64);
  try {
    eeg::write_eeg_file(rec, a.out, format, {a.subject, id, "uV"});
  } catch (const InvalidArgument& e) {
    if (e.param() == "EegFileOptions::subject_code") throw e.renamed("--subject");
    throw;
  }
  const eeg::EegRecordLayout l = eeg::eeg_record_layout(rec, format);
  std::cout << "reach export: " << a.out << ": " << eeg::to_string(format) << ", " << rec.n_channels() << " channels, "
            << rec.n_samples() << " samples at " << rec.srate_hz << " Hz, " << rec.events.size() << " events, "
            << l.n_records << " records of " << l.samples_per_record << " samples";
  if (l.padded_samples > 0) std::cout << " (the last padded with " << l.padded_samples << " zeros)";
  std::cout << "\n";
  return 0;
}

std::string bids_label(const std::string& code, std::int64_t id, const std::set<std::string>& taken) {
  std::string label;
  for (const char c : code)
    if (std::isalnum(static_cast<unsigned char>(c)) != 0 && static_cast<unsigned char>(c) < 128) label.push_back(c);
  if (label.empty() || taken.count(label) != 0) label += "id" + std::to_string(id);
  return label;
}

template <class T, class F>
std::vector<T> all_pages(F page_of) {
  std::vector<T> out;
  db::PageRequest req;
  req.limit = 500;
  for (;;) {
    db::Page<T> p = page_of(req);
    out.insert(out.end(), p.items.begin(), p.items.end());
    if (!p.next) break;
    req.after_id = *p.next;
  }
  return out;
}

int export_bids(const ExportArgs& a) {
  if (a.db.empty()) throw UsageError("--db", "missing", "the store to export, with --bids");
  const std::string fmt_name = a.format.empty() ? "edf" : a.format;
  if (fmt_name == "gdf") throw UsageError("--format", "'gdf' with --bids", "edf | bdf (BIDS-EEG holds no GDF)");
  const eeg::EegFileFormat format = eeg::eeg_file_format_from(fmt_name);
  const auto store = db::Store::open_read_only(a.db);
  const fs::path var = service::ServeConfig::var_dir_for(a.db, a.var);
  const fs::path root = a.bids;

  const auto subjects = all_pages<db::Subject>([&](const db::PageRequest& r) { return store->subjects(r); });
  if (!a.subject.empty() &&
      std::none_of(subjects.begin(), subjects.end(), [&](const db::Subject& s) { return s.code == a.subject; }))
    throw InvalidArgument("--subject", "'" + a.subject + "'", "the code of a subject in " + a.db);
  fs::create_directories(root);

  std::set<std::string> taken;
  std::vector<std::string> participants;
  int n_written = 0, n_skipped = 0;
  for (const db::Subject& subject : subjects) {
    const std::string label = bids_label(subject.code, subject.id, taken);
    taken.insert(label);
    if (!a.subject.empty() && subject.code != a.subject) continue;
    const auto recordings = all_pages<db::Recording>([&](const db::PageRequest& r) { return store->recordings(subject.id, r); });
    const auto calibrations =
        all_pages<db::Calibration>([&](const db::PageRequest& r) { return store->calibrations(subject.id, r); });
    std::set<std::int64_t> trained_from;
    for (const auto& c : calibrations)
      if (c.recording_id) trained_from.insert(*c.recording_id);
    std::map<std::string, int> runs;
    bool any = false;
    for (const db::Recording& r : recordings) {
      const std::string who = "recording " + std::to_string(r.id) + " of subject " + subject.code;
      if (r.format == "mat") {
        std::cerr << "reach export: skipped " << who << " (" << r.path
                  << "): a .mat upload holds epochs, not a continuous recording\n";
        ++n_skipped;
        continue;
      }
      if (r.meta.is_object() && r.meta.value("status", "") == "recording") {
        std::cerr << "reach export: skipped " << who << " (" << r.path << "): still being recorded\n";
        ++n_skipped;
        continue;
      }
      const fs::path stored = var / r.path;
      eeg::Recording data;
      if (r.format == "reach-f32")
        data = load_kept(stored);
      else if (r.format == "gdf" || r.format == "edf" || r.format == "bdf")
        data = eeg::read_biosig(stored);
      else
        throw DataError("parse", who + ": unknown format '" + r.format + "' in " + a.db);
      const std::string task = r.origin == "calibration" || trained_from.count(r.id) != 0 ? "calibration" : "reaching";
      const int run = ++runs[task];
      const fs::path dir = root / ("sub-" + label) / "eeg";
      fs::create_directories(dir);
      const std::string base = "sub-" + label + "_task-" + task + "_run-" + std::to_string(run);
      const fs::path file = dir / (base + "_eeg." + eeg::to_string(format));
      eeg::write_eeg_file(data, file, format, {label, r.origin + " recording " + std::to_string(r.id), "uV"});
      const eeg::EegRecordLayout l = eeg::eeg_record_layout(data, format);
      const double fs_hz = data.srate_hz;

      std::ostringstream ev;
      ev << "onset\tduration\ttrial_type\tvalue\tsample\n";
      eeg::sort_events(data);
      for (const eeg::Event& e : data.events)
        ev << seconds(static_cast<double>(e.sample) / fs_hz) << "\t"
           << seconds(static_cast<double>(e.duration_samples) / fs_hz) << "\t" << (e.label.empty() ? "n/a" : e.label)
           << "\t" << e.code << "\t" << e.sample << "\n";
      write_text(dir / (base + "_events.tsv"), ev.str());

      std::ostringstream ch;
      ch << "name\ttype\tunits\tsampling_frequency\n";
      for (const auto& name : data.channel_names) ch << name << "\tEEG\t\u00b5V\t" << seconds(fs_hz) << "\n";
      write_text(dir / (base + "_channels.tsv"), ch.str());

      const nlohmann::json sidecar = {
          {"TaskName", task},
          {"SamplingFrequency", fs_hz},
          {"EEGReference", "n/a"},
          {"PowerLineFrequency", 50},
          {"SoftwareFilters", "n/a"},
          {"RecordingDuration", static_cast<double>(l.samples_per_record * l.n_records) / fs_hz},
          {"EEGChannelCount", data.n_channels()}};
      write_text(dir / (base + "_eeg.json"), sidecar.dump(2) + "\n");
      std::cout << "reach export: " << file.string() << " (" << who << ", " << data.n_samples() << " samples at "
                << fs_hz << " Hz, " << data.events.size() << " events)\n";
      ++n_written;
      any = true;
    }
    if (any) participants.push_back("sub-" + label);
  }
  std::string tsv = "participant_id\n";
  for (const auto& p : participants) tsv += p + "\n";
  write_text(root / "participants.tsv", tsv);
  const nlohmann::json description = {
      {"Name", "SSVEP Reach recordings"},
      {"BIDSVersion", "1.8.0"},
      {"DatasetType", "raw"},
      {"GeneratedBy", nlohmann::json::array({{{"Name", "reach"}, {"Version", REACH_VERSION},
                                               {"Description", "reach export --bids"}}})}};
  write_text(root / "dataset_description.json", description.dump(2) + "\n");
  std::cout << "reach export: BIDS dataset " << root.string() << ": " << n_written << " recordings of "
            << participants.size() << " subjects" << (n_skipped > 0 ? ", " + std::to_string(n_skipped) + " skipped" : "")
            << "\n";
  return 0;
}

int run(const ExportArgs& a) {
  if (a.recording.empty() == a.bids.empty())
    throw UsageError("--recording / --bids", a.recording.empty() ? "neither" : "both", "exactly one of them");
  return a.recording.empty() ? export_bids(a) : export_recording(a);
}

}  // namespace

Runner add_export_command(CLI::App& app) {
  auto args = std::make_shared<ExportArgs>();
  CLI::App* cmd = app.add_subcommand(
      "export", "Write recordings as GDF, EDF+ or BDF+ files, or a store's recordings as a BIDS-EEG folder");
  auto* rec = cmd->add_option("--recording", args->recording, "A kept recording (PATH.json, as reach calibrate --recording-out writes)");
  auto* out = cmd->add_option("--out", args->out, "The file to write (with --recording)");
  auto* bids = cmd->add_option("--bids", args->bids, "Write a BIDS-EEG folder here of every recording of --db");
  auto* db = cmd->add_option("--db", args->db, "The store to export (with --bids): a SQLite file or a postgresql:// URL");
  auto* var = cmd->add_option("--var", args->var,
                              "The server's var directory, where the recording files are (default: the SQLite "
                              "file's directory; ./var for a PostgreSQL URL)");
  cmd->add_option("--format", args->format, "gdf | edf | bdf (--recording); edf (default) | bdf (--bids)")
      ->check(CLI::IsMember({"gdf", "edf", "bdf"}));
  cmd->add_option("--subject", args->subject,
                  "The subject code for the file's header (--recording); only this subject's recordings (--bids)");
  rec->excludes(bids);
  out->excludes(bids);
  db->excludes(rec);
  var->excludes(rec);
  return [args] { return run(*args); };
}

}  // namespace reach::app
