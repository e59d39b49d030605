#include "reach/study/analysis.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <tuple>

#include "reach/core/errors.hpp"

namespace reach::study {
namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();

int method_index(const std::string& m) {
  const auto& ms = methods();
  const auto it = std::find(ms.begin(), ms.end(), m);
  if (it == ms.end()) throw InvalidArgument("method", "'" + m + "'", "proposed, dav, dv");
  return static_cast<int>(it - ms.begin());
}

// The rows of one subject × method cell.
struct Cell {
  std::vector<const TrialRow*> single, multi;
  // The final attempt of each single-target trial index.
  std::vector<const TrialRow*> single_final() const {
    std::map<int, const TrialRow*> last;
    for (const TrialRow* r : single) {
      auto& slot = last[r->trial_index];
      if (!slot || r->attempt > slot->attempt) slot = r;
    }
    std::vector<const TrialRow*> out;
    for (const auto& [i, r] : last) out.push_back(r);
    return out;
  }
};

double mean_of(const std::vector<double>& v) {
  if (v.empty()) return kNaN;
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

struct Def {
  const char* key;
  const char* label;
  const char* unit;
  std::function<double(const Cell&)> value;
};

std::vector<Def> definitions(const AnalysisParams& params) {
  auto collect = [](const std::vector<const TrialRow*>& rows, auto f) {
    std::vector<double> v;
    for (const TrialRow* r : rows)
      if (auto x = f(*r)) v.push_back(*x);
    return mean_of(v);
  };
  using O = std::optional<double>;
  return {
      {"single_reaching_time_s", "Single target: reaching time", "s",
       [=](const Cell& c) { return collect(c.single, [](const TrialRow& r) -> O { return r.status == "hit" ? r.reaching_time_s : O{}; }); }},
      {"single_final_distance_px", "Single target: final distance", "px",
       [=](const Cell& c) { return collect(c.single_final(), [](const TrialRow& r) -> O { return r.final_distance_px; }); }},
      {"single_last4_distance_px", "Single target: distance of the last 4 positions", "px",
       [=](const Cell& c) { return collect(c.single_final(), [](const TrialRow& r) -> O { return r.last4_distance_px; }); }},
      {"multi_reaching_time_s", "Multi target: reaching time (a failed trial counts as the limit)", "s",
       [=](const Cell& c) {
         return collect(c.multi, [&](const TrialRow& r) -> O {
           if (r.status == "failed") return params.multi_time_limit_s;
           return r.status == "hit" ? r.reaching_time_s : O{};
         });
       }},
      {"multi_last4_distance_px", "Multi target: distance of the last 4 positions", "px",
       [=](const Cell& c) { return collect(c.multi, [](const TrialRow& r) -> O { return r.last4_distance_px; }); }},
      {"deceleration_success", "Successful deceleration (single-target hits)", "fraction",
       [=](const Cell& c) {
         return collect(c.single, [](const TrialRow& r) -> O {
           if (r.status != "hit" || !r.deceleration_success) return {};
           return *r.deceleration_success ? 1.0 : 0.0;
         });
       }},
      {"failures", "Single target: failed attempts", "count",
       [](const Cell& c) {
         if (c.single.empty()) return kNaN;
         return static_cast<double>(std::count_if(c.single.begin(), c.single.end(), [](const TrialRow* r) { return r->status == "failed"; }));
       }},
      {"tracking_error_mm", "Single target: arm tracking error (trial mean)", "mm",
       [=](const Cell& c) { return collect(c.single, [](const TrialRow& r) -> O { return r.tracking_error_mean_mm; }); }},
      {"tracking_error_norm", "Single target: tracking error / board diagonal", "1",
       [=](const Cell& c) { return collect(c.single, [](const TrialRow& r) -> O { return r.tracking_error_mean_norm; }); }},
      {"multi_tracking_error_mm", "Multi target: arm tracking error (trial mean)", "mm",
       [=](const Cell& c) { return collect(c.multi, [](const TrialRow& r) -> O { return r.tracking_error_mean_mm; }); }},
      {"multi_tracking_error_norm", "Multi target: tracking error / board diagonal", "1",
       [=](const Cell& c) { return collect(c.multi, [](const TrialRow& r) -> O { return r.tracking_error_mean_norm; }); }},
  };
}

}  // namespace

const MetricResult& Analysis::metric(const std::string& key) const {
  for (const auto& m : metrics)
    if (m.key == key) return m;
  throw InvalidArgument("metric", "'" + key + "'", "a key of Analysis::metrics");
}

Analysis analyse(const std::vector<TrialRow>& trials, const AnalysisParams& params) {
  if (trials.empty()) throw InvalidArgument("trials", "an empty table", "at least one trial");
  Analysis a;
  a.n_trials = static_cast<int>(trials.size());
  std::map<std::string, int> subject_index;
  std::vector<std::vector<Cell>> cells;  // [subject][method]
  for (const TrialRow& r : trials) {
    const int m = method_index(r.method);
    auto [it, fresh] = subject_index.emplace(r.subject, static_cast<int>(a.subjects.size()));
    if (fresh) {
      a.subjects.push_back(r.subject);
      cells.emplace_back(methods().size());
    }
    if (r.status == "aborted") {
      ++a.n_aborted;
      continue;
    }
    Cell& c = cells[static_cast<std::size_t>(it->second)][static_cast<std::size_t>(m)];
    (r.task == "single" ? c.single : c.multi).push_back(&r);
  }
  const int n = static_cast<int>(a.subjects.size()), k = static_cast<int>(methods().size());
  for (const Def& def : definitions(params)) {
    MetricResult mr;
    mr.key = def.key;
    mr.label = def.label;
    mr.unit = def.unit;
    mr.values = Eigen::MatrixXd::Constant(n, k, kNaN);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < k; ++j) mr.values(i, j) = def.value(cells[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)]);
    for (int j = 0; j < k; ++j) {
      std::vector<double> v;
      for (int i = 0; i < n; ++i)
        if (!std::isnan(mr.values(i, j))) v.push_back(mr.values(i, j));
      const double mu = mean_of(v);
      double ss = 0;
      for (double x : v) ss += (x - mu) * (x - mu);
      mr.mean.push_back(mu);
      mr.sem.push_back(v.size() >= 2 ? std::sqrt(ss / static_cast<double>(v.size() - 1) / static_cast<double>(v.size())) : kNaN);
    }
    std::vector<int> complete;
    for (int i = 0; i < n; ++i)
      if (mr.values.row(i).allFinite()) complete.push_back(i);
    mr.n_complete = static_cast<int>(complete.size());
    if (mr.n_complete >= 2) {
      Eigen::MatrixXd y(mr.n_complete, k);
      for (int r = 0; r < mr.n_complete; ++r) y.row(r) = mr.values.row(complete[static_cast<std::size_t>(r)]);
      mr.anova = rm_anova(y);
      mr.pairwise = pairwise_paired_t(y);
    }
    a.metrics.push_back(std::move(mr));
  }
  return a;
}

}  // namespace reach::study
