#include "reach/study/tables.hpp"

#include <cmath>
#include <cstdio>
#include <istream>
#include <map>
#include <ostream>
#include <sstream>

#include "reach/core/errors.hpp"

namespace reach::study {

std::string number(double v) {
  if (std::isnan(v)) return "nan";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

namespace {
std::string opt(const std::optional<double>& v) { return v ? number(*v) : ""; }
std::string opt(const std::optional<bool>& v) { return v ? (*v ? "1" : "0") : ""; }
}  // namespace

TrialRow trial_row(const std::string& subject, int order, const task::TrialInfo& info, const task::TrialMetrics& m) {
  TrialRow r;
  static_cast<task::TrialMetrics&>(r) = m;
  r.subject = subject;
  r.method = task::to_string(info.method);
  r.task = task::to_string(info.kind);
  r.order = order;
  r.trial_index = info.trial_index;
  r.attempt = info.attempt;
  return r;
}

StepRow step_row(const std::string& subject, const std::string& method, const std::string& task, const core::Step& s) {
  StepRow r;
  static_cast<core::Step&>(r) = s;
  r.decode_latency_s = 0.0;  // wall time: the tables are reproducible
  r.subject = subject;
  r.method = method;
  r.task = task;
  return r;
}

static const char* kTrialHeader =
    "subject,method,task,order,trial_index,attempt,status,reaching_time_s,final_distance_px,last4_distance_px,"
    "deceleration_success,failures,targets_hit,n_steps,tracking_error_mean_mm,tracking_error_final_mm,"
    "tracking_error_mean_norm,tracking_error_final_norm";

void write_trials_csv(std::ostream& out, const std::vector<TrialRow>& rows) {
  out << kTrialHeader << "\n";
  for (const auto& r : rows)
    out << r.subject << ',' << r.method << ',' << r.task << ',' << r.order << ',' << r.trial_index << ',' << r.attempt
        << ',' << r.status << ',' << opt(r.reaching_time_s) << ',' << number(r.final_distance_px) << ','
        << number(r.last4_distance_px) << ',' << opt(r.deceleration_success) << ',' << r.failures << ','
        << r.targets_hit << ',' << r.n_steps << ',' << number(r.tracking_error_mean_mm) << ','
        << number(r.tracking_error_final_mm) << ',' << number(r.tracking_error_mean_norm) << ','
        << number(r.tracking_error_final_norm) << "\n";
}

void write_step_csv_header(std::ostream& out, const std::vector<std::string>& context) {
  for (const auto& c : context) out << c << ',';
  out << 'k';
  for (const auto& f : core::step_fields()) {
    if (!f.values) out << ',' << f.name;
    for (int i = 0; i < f.n_values; ++i) out << ',' << f.name << '_' << i;
  }
  out << "\n";
}

void write_step_csv_row(std::ostream& out, const std::vector<std::string>& context, const core::Step& s) {
  for (const auto& c : context) out << c << ',';
  out << s.k;
  for (const auto& f : core::step_fields()) {
    if (f.integer) out << ',' << s.*f.integer;
    if (f.real) out << ',' << number(s.*f.real);
    for (int i = 0; i < f.n_values; ++i) {  // a skipped step has no rho: empty cells
      const auto& v = s.*f.values;
      out << ',' << (static_cast<std::size_t>(i) < v.size() ? number(v[static_cast<std::size_t>(i)]) : std::string());
    }
  }
  out << "\n";
}

void write_steps_csv(std::ostream& out, const std::vector<StepRow>& rows) {
  write_step_csv_header(out, {"subject", "method", "task", "trial_index", "attempt"});
  for (const auto& r : rows)
    write_step_csv_row(out, {r.subject, r.method, r.task, std::to_string(r.trial_index), std::to_string(r.attempt)}, r);
}

void write_subjects_csv(std::ostream& out, const std::vector<SubjectRow>& rows) {
  out << "subject,subject_seed,method_order,cca_accuracy,brightness_accuracy,K,sigma,d_m,v_cons_px_s,n_high,n_low\n";
  for (const auto& r : rows)
    out << r.subject << ',' << r.subject_seed << ",\"" << r.method_order << "\"," << number(r.cca_accuracy) << ','
        << number(r.brightness_accuracy) << ',' << r.n_components << ',' << number(r.sigma) << ',' << number(r.d_m)
        << ',' << number(r.v_cons_px_s) << ',' << r.n_high << ',' << r.n_low << "\n";
}

namespace {
std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> cells;
  std::string cur;
  bool quoted = false;
  for (char c : line) {
    if (c == '"') quoted = !quoted;
    else if (c == ',' && !quoted) cells.push_back(std::move(cur)), cur.clear();
    else if (c != '\r') cur += c;
  }
  cells.push_back(cur);
  return cells;
}
}  // namespace

std::vector<TrialRow> read_trials_csv(std::istream& in) {
  std::string line;
  if (!std::getline(in, line)) throw DataError("trials_csv", "empty input: no header");
  const auto header = split_csv(line);
  std::map<std::string, std::size_t> col;
  for (std::size_t i = 0; i < header.size(); ++i) col[header[i]] = i;
  for (const char* need : {"subject", "method", "task", "trial_index", "attempt", "status", "reaching_time_s",
                           "final_distance_px", "last4_distance_px"})
    if (!col.count(need)) throw DataError("trials_csv", std::string("missing column '") + need + "'");
  std::vector<TrialRow> rows;
  int line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line == "\r") continue;
    const auto cells = split_csv(line);
    auto cell = [&](const char* name) -> std::string {
      const auto it = col.find(name);
      if (it == col.end() || it->second >= cells.size()) return "";
      return cells[it->second];
    };
    auto num = [&](const char* name, double fallback) -> double {
      const std::string s = cell(name);
      if (s.empty()) return fallback;
      try {
        std::size_t used = 0;
        const double v = std::stod(s, &used);
        if (used != s.size()) throw std::invalid_argument(s);
        return v;
      } catch (const std::exception&) {
        throw DataError("trials_csv", "line " + std::to_string(line_no) + ": column '" + name + "' is '" + s +
                                          "', not a number");
      }
    };
    TrialRow r;
    r.subject = cell("subject");
    r.method = cell("method");
    r.task = cell("task");
    if (r.method != "proposed" && r.method != "dav" && r.method != "dv")
      throw DataError("trials_csv", "line " + std::to_string(line_no) + ": method '" + r.method + "'");
    if (r.task != "single" && r.task != "multi")
      throw DataError("trials_csv", "line " + std::to_string(line_no) + ": task '" + r.task + "'");
    r.order = static_cast<int>(num("order", 0));
    r.trial_index = static_cast<int>(num("trial_index", 0));
    r.attempt = static_cast<int>(num("attempt", 0));
    r.status = cell("status");
    if (!cell("reaching_time_s").empty()) r.reaching_time_s = num("reaching_time_s", 0);
    r.final_distance_px = num("final_distance_px", 0);
    r.last4_distance_px = num("last4_distance_px", 0);
    if (!cell("deceleration_success").empty()) r.deceleration_success = num("deceleration_success", 0) != 0.0;
    r.failures = static_cast<int>(num("failures", 0));
    r.targets_hit = static_cast<int>(num("targets_hit", 0));
    r.n_steps = static_cast<int>(num("n_steps", 0));
    r.tracking_error_mean_mm = num("tracking_error_mean_mm", 0);
    r.tracking_error_final_mm = num("tracking_error_final_mm", 0);
    r.tracking_error_mean_norm = num("tracking_error_mean_norm", 0);
    r.tracking_error_final_norm = num("tracking_error_final_norm", 0);
    rows.push_back(std::move(r));
  }
  return rows;
}

}  // namespace reach::study
