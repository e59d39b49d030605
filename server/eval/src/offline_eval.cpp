#include "reach/eval/offline_eval.hpp"

#include <algorithm>
#include <atomic>
#include <charconv>
#include <cmath>
#include <iomanip>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "reach/core/decoder.hpp"
#include "reach/core/errors.hpp"
#include "reach/core/itr.hpp"
#include "reach/eeg/exo_dataset.hpp"
#include "reach/eeg/mat_reader.hpp"

namespace reach::eval {
namespace {

template <class E>
E parse_enum(const char* option, const std::string& s, std::initializer_list<std::pair<const char*, E>> names) {
  std::string allowed;
  for (const auto& [name, value] : names) {
    if (s == name) return value;
    allowed += (allowed.empty() ? "" : " | ") + std::string(name);
  }
  throw InvalidArgument(option, "'" + s + "'", allowed);
}

double to_double(const std::string& option, const std::string& text, const std::string& part) {
  double v = 0;
  const char* end = part.data() + part.size();
  auto [ptr, ec] = std::from_chars(part.data(), end, v);
  if (ec != std::errc() || ptr != end || part.empty() || !std::isfinite(v))
    throw InvalidArgument(option, "'" + text + "'", "numbers in the documented form");
  return v;
}

int to_int(const std::string& option, const std::string& text, const std::string& part) {
  int v = 0;
  const char* end = part.data() + part.size();
  auto [ptr, ec] = std::from_chars(part.data(), end, v);
  if (ec != std::errc() || ptr != end || part.empty())
    throw InvalidArgument(option, "'" + text + "'", "an integer order in the documented form");
  return v;
}

std::pair<std::string, std::string> split_once(const std::string& s, char sep) {
  const auto pos = s.find(sep);
  if (pos == std::string::npos) return {s, ""};
  return {s.substr(0, pos), s.substr(pos + 1)};
}

}  // namespace

Method parse_method(const std::string& s) {
  return parse_enum<Method>("--method", s,
                            {{"cca", Method::cca}, {"fbcca", Method::fbcca}, {"trca", Method::trca}, {"etrca", Method::etrca}});
}
OffsetFrom parse_offset_from(const std::string& s) {
  return parse_enum<OffsetFrom>("--offset-from", s, {{"cue", OffsetFrom::cue}, {"label", OffsetFrom::label}});
}
Filtering parse_filtering(const std::string& s) {
  return parse_enum<Filtering>("--filtering", s, {{"zero-phase", Filtering::zero_phase}, {"causal", Filtering::causal}});
}
FrequencySet parse_frequency_set(const std::string& s) {
  return parse_enum<FrequencySet>("--frequencies", s,
                                  {{"nominal", FrequencySet::nominal}, {"measured", FrequencySet::measured}});
}
FilterScope parse_filter_scope(const std::string& s) {
  return parse_enum<FilterScope>("--filter-scope", s, {{"session", FilterScope::session}, {"epoch", FilterScope::epoch}});
}
std::string to_string(FilterScope f) { return f == FilterScope::session ? "session" : "epoch"; }
std::string to_string(Method m) {
  switch (m) {
    case Method::cca: return "cca";
    case Method::fbcca: return "fbcca";
    case Method::trca: return "trca";
    case Method::etrca: return "etrca";
  }
  return "?";
}
std::string to_string(OffsetFrom o) { return o == OffsetFrom::cue ? "cue" : "label"; }
std::string to_string(Filtering f) { return f == Filtering::zero_phase ? "zero-phase" : "causal"; }
std::string to_string(FrequencySet f) { return f == FrequencySet::nominal ? "nominal" : "measured"; }

std::optional<BandSpec> parse_band(const std::string& option, const std::string& text) {
  if (text == "off") return std::nullopt;
  const auto [band, order] = split_once(text, ':');
  const auto [lo, hi] = split_once(band, '-');
  BandSpec b{to_double(option, text, lo), to_double(option, text, hi), order.empty() ? 4 : to_int(option, text, order)};
  if (!(b.low_hz > 0 && b.high_hz > b.low_hz)) throw InvalidArgument(option, "'" + text + "'", "0 < LO < HI");
  require_within(option + std::string(" order"), b.order, 1, 16);
  return b;
}

std::optional<CutoffSpec> parse_cutoff(const std::string& option, const std::string& text) {
  if (text == "off") return std::nullopt;
  const auto [hz, order] = split_once(text, ':');
  CutoffSpec c{to_double(option, text, hz), order.empty() ? 4 : to_int(option, text, order)};
  if (!(c.hz > 0)) throw InvalidArgument(option, "'" + text + "'", "HZ > 0");
  require_within(option + std::string(" order"), c.order, 1, 16);
  return c;
}

std::optional<NotchSpec> parse_notch(const std::string& option, const std::string& text) {
  if (text == "off") return std::nullopt;
  const auto [hz, q] = split_once(text, ':');
  NotchSpec n{to_double(option, text, hz), q.empty() ? 35.0 : to_double(option, text, q)};
  if (!(n.hz > 0 && n.q > 0)) throw InvalidArgument(option, "'" + text + "'", "HZ > 0 and Q > 0");
  return n;
}

EvalOptions lin2007_protocol(std::filesystem::path dataset) {
  EvalOptions o;
  o.dataset = std::move(dataset);
  o.method = Method::cca;
  o.window_s = 4.0;
  o.offset_s = 2.0;
  o.offset_from = OffsetFrom::label;
  o.n_harmonics = 7;  // `harmonics = 6`, loop 1:harmonics+1 in cca_Lin2007.m
  o.allow_aliased_harmonics = true;
  o.frequencies = FrequencySet::measured;
  o.bandpass.reset();
  o.highpass = CutoffSpec{12.0, 10};
  o.notch = NotchSpec{50.0, 35.0};
  o.filter_scope = FilterScope::epoch;
  return o;
}

EvalOptions plain_protocol(std::filesystem::path dataset) {
  EvalOptions o;
  o.dataset = std::move(dataset);
  return o;
}

core::Sos preprocessing_sos(const EvalOptions& o, double srate_hz) {
  core::Sos sos;
  if (o.bandpass) sos = core::butter_bandpass(o.bandpass->order, o.bandpass->low_hz, o.bandpass->high_hz, srate_hz);
  if (o.highpass) sos = core::cascade(std::move(sos), core::butter_highpass(o.highpass->order, o.highpass->hz, srate_hz));
  if (o.notch) sos = core::cascade(std::move(sos), core::iir_notch(o.notch->hz, o.notch->q, srate_hz));
  return sos;
}

namespace {

struct SessionEpochs {
  std::vector<Eigen::MatrixXd> trials;
  std::vector<int> labels;
};

std::unique_ptr<core::Decoder> make_decoder(const EvalOptions& o, const std::vector<double>& freqs, double srate) {
  core::CcaParams cca{freqs, o.n_harmonics, srate, o.allow_aliased_harmonics};
  switch (o.method) {
    case Method::cca: return std::make_unique<core::CcaDecoder>(cca);
    case Method::fbcca: return core::make_fbcca(cca, o.filter_bank);
    case Method::trca:
    case Method::etrca: {
      core::FilterBankParams bank = o.filter_bank;
      bank.square_scores = false;  // Nakanishi et al. combine w_k · r_k
      return core::make_fb_trca(static_cast<int>(freqs.size()), o.method == Method::etrca, srate, bank);
    }
  }
  throw InvalidArgument("method", "?", "cca | fbcca | trca | etrca");
}

// Per class: the frequency to build references at.
std::vector<double> class_frequencies(const eeg::ExoDataset& ds, const EvalOptions& o) {
  std::vector<double> freqs;
  for (const std::string& cls : o.classes) {
    double sum = 0;
    int n = 0;
    for (const auto& s : ds.sessions())
      for (const auto& t : s.trials)
        if (t.label == cls) sum += o.frequencies == FrequencySet::measured ? t.freq_led_measured_hz : t.freq_hz, ++n;
    if (n == 0) throw InvalidArgument("--classes", "'" + cls + "'", "a trial label of the data set (13Hz, 17Hz, 21Hz)");
    if (!(sum > 0)) throw InvalidArgument("--classes", "'" + cls + "'", "a class with a stimulus frequency (not rest)");
    freqs.push_back(sum / n);
  }
  return freqs;
}

Eigen::MatrixXd apply_filter(const core::Sos& sos, Filtering mode, const Eigen::MatrixXd& x) {
  if (sos.empty()) return x;
  if (mode == Filtering::zero_phase) return core::sosfiltfilt(sos, x);
  core::StreamingFilter f(sos, static_cast<int>(x.rows()));
  f.prime(x.col(0));
  return f.process(x);
}

SessionEpochs cut_session(const eeg::ExoDataset& ds, const eeg::ExoSession& s, const EvalOptions& o,
                          const core::Sos& sos, int& skipped) {
  const eeg::Recording rec = ds.load(s);
  const bool whole = o.filter_scope == FilterScope::session;
  const Eigen::MatrixXd x = whole ? apply_filter(sos, o.filtering, rec.data) : rec.data;
  const double fs = rec.srate_hz;
  const long n_win = std::lround(o.window_s * fs);
  const double marker_shift_s = o.offset_from == OffsetFrom::label ? -s.label_to_cue_s : 0.0;
  SessionEpochs e;
  for (const auto& t : s.trials) {
    const auto it = std::find(o.classes.begin(), o.classes.end(), t.label);
    if (it == o.classes.end()) continue;
    const long start = static_cast<long>(t.cue_index) + std::lround((marker_shift_s + o.offset_s) * fs);
    if (start < 0 || start + n_win > x.cols()) {
      ++skipped;
      continue;
    }
    e.trials.push_back(whole ? Eigen::MatrixXd(x.middleCols(start, n_win))
                             : apply_filter(sos, o.filtering, x.middleCols(start, n_win)));
    e.labels.push_back(static_cast<int>(it - o.classes.begin()));
  }
  return e;
}

// Scores `sessions` (or blocks): every trial for training-free methods, leave-one-out folds
// over the groups for trained ones.
SubjectResult score_groups(const std::string& subject, const std::vector<SessionEpochs>& sessions,
                           const EvalOptions& o, const std::vector<double>& freqs, double fs) {
  const int nc = static_cast<int>(freqs.size());
  SubjectResult r;
  r.subject = subject;
  r.confusion.assign(static_cast<std::size_t>(nc), std::vector<int>(static_cast<std::size_t>(nc), 0));
  auto score = [&](const core::Decoder& d, const SessionEpochs& test) {
    for (std::size_t i = 0; i < test.trials.size(); ++i) {
      const int pred = d.predict(test.trials[i]);
      ++r.confusion[static_cast<std::size_t>(test.labels[i])][static_cast<std::size_t>(pred)];
      r.correct += pred == test.labels[i];
      ++r.n;
    }
  };
  auto decoder = make_decoder(o, freqs, fs);
  if (!decoder->needs_training()) {
    for (const auto& s : sessions) score(*decoder, s);
  } else {
    if (sessions.size() < 2)
      throw InvalidArgument("--method", to_string(o.method),
                            "a training-free method for subject " + subject +
                                ", who has fewer than 2 sessions or blocks (leave-one-out needs 2)");
    for (std::size_t test = 0; test < sessions.size(); ++test) {
      std::vector<Eigen::MatrixXd> train;
      std::vector<int> labels;
      for (std::size_t k = 0; k < sessions.size(); ++k) {
        if (k == test) continue;
        train.insert(train.end(), sessions[k].trials.begin(), sessions[k].trials.end());
        labels.insert(labels.end(), sessions[k].labels.begin(), sessions[k].labels.end());
      }
      auto fold = make_decoder(o, freqs, fs);
      fold->fit(train, labels);
      score(*fold, sessions[test]);
    }
  }
  r.accuracy = r.n ? static_cast<double>(r.correct) / r.n : 0.0;
  r.itr_bits_per_min = r.n ? core::itr_bits_per_min(nc, r.accuracy, o.window_s) : 0.0;
  return r;
}

SubjectResult evaluate_subject(const eeg::ExoDataset& ds, const std::string& subject, const EvalOptions& o,
                               const std::vector<double>& freqs, int& skipped) {
  const double fs = eeg::ExoDataset::kSrateHz;
  const core::Sos sos = preprocessing_sos(o, fs);
  std::vector<SessionEpochs> sessions;
  for (const eeg::ExoSession* s : ds.sessions_of(subject)) {
    if (o.drop_duplicates && s->duplicate) continue;
    sessions.push_back(cut_session(ds, *s, o, sos, skipped));
  }
  return score_groups(subject, sessions, o, freqs, fs);
}

// One .mat file = one subject; its blocks are the folds.
EvalResult evaluate_mat(const EvalOptions& o) {
  const MatInput& m = o.mat;
  eeg::MatTensorOptions mo;
  mo.variable = m.variable;
  mo.axes = m.axes;
  mo.frequencies_hz = m.frequencies_hz;
  mo.srate_hz = m.srate_hz;
  mo.onset_sample = m.onset_sample;
  eeg::Epochs ep;
  try {
    ep = eeg::read_mat_tensor(o.dataset, mo);
  } catch (const InvalidArgument& e) {
    // The reader names its options; here they came from these flags.
    static const std::map<std::string, std::string> kFlags = {{"MatTensorOptions::variable", "--mat-variable"},
                                                              {"MatTensorOptions::axes", "--mat-axes"},
                                                              {"MatTensorOptions::frequencies_hz", "--mat-frequencies"},
                                                              {"MatTensorOptions::srate_hz", "--srate"},
                                                              {"MatTensorOptions::onset_sample", "--onset-sample"}};
    const auto it = kFlags.find(e.param());
    if (it == kFlags.end()) throw;
    throw e.renamed(it->second);
  }
  const double fs = ep.srate_hz;
  const long n_win = std::lround(o.window_s * fs), start = std::lround(o.offset_s * fs);
  const long n_kept = ep.trials.empty() ? 0 : static_cast<long>(ep.trials.front().cols());
  if (start < 0 || start + n_win > n_kept)
    throw InvalidArgument("--offset/--window", detail::to_text(o.offset_s) + " s + " + detail::to_text(o.window_s) + " s",
                          "a window inside the " + detail::to_text(n_kept / fs) + " s of each epoch after the onset");
  std::vector<Eigen::Index> rows;
  for (int c : m.channels) {
    if (c < 1 || c > static_cast<int>(ep.trials.front().rows()))
      throw InvalidArgument("--mat-channels", std::to_string(c),
                            "channel numbers in [1, " + std::to_string(ep.trials.front().rows()) + "]");
    rows.push_back(c - 1);
  }
  const core::Sos sos = preprocessing_sos(o, fs);
  int n_blocks = 0;
  for (int b : ep.blocks) n_blocks = std::max(n_blocks, b + 1);
  std::vector<SessionEpochs> blocks(static_cast<std::size_t>(n_blocks));
  for (std::size_t i = 0; i < ep.trials.size(); ++i) {
    Eigen::MatrixXd x = ep.trials[i];
    if (!rows.empty()) x = Eigen::MatrixXd(x(rows, Eigen::all));
    const Eigen::MatrixXd w = apply_filter(sos, o.filtering, x).middleCols(start, n_win);
    blocks[static_cast<std::size_t>(ep.blocks[i])].trials.push_back(w);
    blocks[static_cast<std::size_t>(ep.blocks[i])].labels.push_back(ep.labels[i]);
  }
  EvalResult result;
  result.options = o;
  result.options.progress = nullptr;
  // What was done, as it was done: each epoch filtered alone, classes named by the file's
  // stimulus frequencies, the subject by the file.
  result.options.filter_scope = FilterScope::epoch;
  result.options.classes.clear();
  for (double f : ep.frequencies_hz) result.options.classes.push_back(detail::to_text(f) + "Hz");
  result.frequencies_hz = ep.frequencies_hz;
  result.subject_is_file = true;
  result.subjects.push_back(score_groups(o.dataset.stem().string(), blocks, o, ep.frequencies_hz, fs));
  result.mean_accuracy = result.subjects[0].accuracy;
  result.mean_itr_bits_per_min = result.subjects[0].itr_bits_per_min;
  if (o.progress) o.progress(1, 1, result.subjects[0].subject);
  return result;
}

}  // namespace

EvalResult evaluate(const EvalOptions& o) {
  require_within("--window", o.window_s, 0.1, 30.0);
  require_within("--offset", o.offset_s, -10.0, 30.0);
  require_within("--harmonics", o.n_harmonics, 1, 16);
  if (o.dataset.extension() == ".mat") return evaluate_mat(o);
  if (o.classes.size() < 2) throw InvalidArgument("--classes", std::to_string(o.classes.size()) + " classes", ">= 2");
  const eeg::ExoDataset ds = eeg::ExoDataset::open(o.dataset);

  std::vector<std::string> subjects = o.subjects.empty() ? ds.subjects() : o.subjects;
  const auto all = ds.subjects();
  for (const auto& s : subjects)
    if (std::find(all.begin(), all.end(), s) == all.end())
      throw InvalidArgument("--subjects", "'" + s + "'", "subjects of the data set (01..09 here)");

  EvalResult result;
  result.options = o;
  result.options.progress = nullptr;
  result.frequencies_hz = class_frequencies(ds, o);
  // Validate the whole configuration once before spawning workers.
  (void)make_decoder(o, result.frequencies_hz, eeg::ExoDataset::kSrateHz);
  (void)preprocessing_sos(o, eeg::ExoDataset::kSrateHz);

  result.subjects.resize(subjects.size());
  std::vector<int> skipped(subjects.size(), 0);
  std::vector<std::exception_ptr> errors(subjects.size());
  std::atomic<std::size_t> next{0};
  std::atomic<int> done{0};
  std::mutex progress_mutex;
  auto worker = [&] {
    for (std::size_t i; (i = next.fetch_add(1)) < subjects.size();) {
      try {
        result.subjects[i] = evaluate_subject(ds, subjects[i], o, result.frequencies_hz, skipped[i]);
      } catch (...) {
        errors[i] = std::current_exception();
      }
      const int d = ++done;
      if (o.progress) {
        std::lock_guard lock(progress_mutex);
        o.progress(d, static_cast<int>(subjects.size()), subjects[i]);
      }
    }
  };
  const unsigned n_threads = std::clamp<unsigned>(o.threads > 0 ? static_cast<unsigned>(o.threads)
                                                                : std::max(1u, std::thread::hardware_concurrency()),
                                                  1u, static_cast<unsigned>(subjects.size()));
  {
    std::vector<std::jthread> pool;
    for (unsigned t = 1; t < n_threads; ++t) pool.emplace_back(worker);
    worker();
  }
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);

  for (std::size_t i = 0; i < subjects.size(); ++i) {
    result.mean_accuracy += result.subjects[i].accuracy;
    result.mean_itr_bits_per_min += result.subjects[i].itr_bits_per_min;
    result.skipped_trials += skipped[i];
  }
  if (!subjects.empty()) {
    result.mean_accuracy /= static_cast<double>(subjects.size());
    result.mean_itr_bits_per_min /= static_cast<double>(subjects.size());
  }
  return result;
}

std::string to_json(const EvalResult& r, int indent) {
  using nlohmann::json;
  const EvalOptions& o = r.options;
  json subjects = json::array();
  for (const auto& s : r.subjects)
    subjects.push_back({{"subject", s.subject},
                        {"n", s.n},
                        {"correct", s.correct},
                        {"accuracy", s.accuracy},
                        {"itr_bits_per_min", s.itr_bits_per_min},
                        {"confusion", s.confusion}});
  json pre = json::object();
  if (o.bandpass) pre["bandpass"] = {{"low_hz", o.bandpass->low_hz}, {"high_hz", o.bandpass->high_hz}, {"order", o.bandpass->order}};
  if (o.highpass) pre["highpass"] = {{"hz", o.highpass->hz}, {"order", o.highpass->order}};
  if (o.notch) pre["notch"] = {{"hz", o.notch->hz}, {"q", o.notch->q}};
  pre["filtering"] = to_string(o.filtering);
  pre["scope"] = to_string(o.filter_scope);
  json j = {{"method", to_string(o.method)},
            {"window_s", o.window_s},
            {"offset_s", o.offset_s},
            {"offset_from", to_string(o.offset_from)},
            {"n_harmonics", o.n_harmonics},
            {"frequencies", to_string(o.frequencies)},
            {"classes", o.classes},
            {"frequencies_hz", r.frequencies_hz},
            {"preprocessing", pre},
            {"drop_duplicates", o.drop_duplicates},
            {"subjects", subjects},
            {"mean_accuracy", r.mean_accuracy},
            {"mean_itr_bits_per_min", r.mean_itr_bits_per_min},
            {"skipped_trials", r.skipped_trials}};
  return j.dump(indent);
}

std::string to_table(const EvalResult& r) {
  std::ostringstream os;
  const EvalOptions& o = r.options;
  os << "method " << to_string(o.method) << ", window " << o.window_s << " s from " << to_string(o.offset_from)
     << " + " << o.offset_s << " s, " << o.n_harmonics << " harmonics, " << to_string(o.frequencies)
     << " frequencies, " << to_string(o.filtering) << " filtering per " << to_string(o.filter_scope) << "\n";
  os << "subject      n  correct  accuracy  ITR (bits/min)\n";
  os << std::fixed;
  for (const auto& s : r.subjects)
    os << std::left << std::setw(7) << (r.subject_is_file ? s.subject : "S" + s.subject) << std::right << std::setw(6) << s.n << std::setw(9)
       << s.correct << std::setw(9) << std::setprecision(2) << 100.0 * s.accuracy << " %" << std::setw(14)
       << std::setprecision(2) << s.itr_bits_per_min << "\n";
  os << "mean   " << std::setw(24) << std::setprecision(2) << 100.0 * r.mean_accuracy << " %" << std::setw(14)
     << r.mean_itr_bits_per_min << "\n";
  if (r.skipped_trials) os << r.skipped_trials << " trial windows fell outside their recording and were skipped\n";
  return os.str();
}

}  // namespace reach::eval
