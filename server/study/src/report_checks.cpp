// The paper's four checks and what lies behind a disagreement: the chance level of the
// proposed method's deceleration, the diagnostics of the step table (speed far and near, the
// approach and hold of every hit target) and, for each ordering that does not hold, the reason
// the numbers give.
#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "report_common.hpp"
#include "reach/study/report.hpp"

namespace reach::study {

using report_impl::kMethodNames;
using report_impl::kNaN;
using report_impl::num;
using report_impl::pct;
using report_impl::pval;

const std::vector<PaperValue>& paper_values() {
  static const std::vector<PaperValue> v = {
      {"single_reaching_time_s", 23.37, 27.75, 29.72},
      {"multi_reaching_time_s", 85.27, 107.70, 141.47},
      {"single_last4_distance_px", 15.87, 19.57, 18.70},
      {"deceleration_success", 0.875, kNaN, kNaN},
  };
  return v;
}

double deceleration_chance(const ReportInputs& in) {
  if (in.steps.empty() || in.subjects.empty()) return kNaN;
  std::map<std::string, double> v_cons;
  for (const auto& s : in.subjects) v_cons[s.subject] = s.v_cons_px_s;
  std::map<std::string, std::pair<int, int>> below;  // subject → (below, all)
  for (const auto& s : in.steps) {
    if (s.method != "proposed" || s.task != "single" || s.cls < 0) continue;
    const auto it = v_cons.find(s.subject);
    if (it == v_cons.end()) continue;
    auto& b = below[s.subject];
    b.first += s.speed_px_s < it->second ? 1 : 0;
    ++b.second;
  }
  if (below.empty()) return kNaN;
  double sum = 0;
  for (const auto& [subj, b] : below) sum += std::pow(static_cast<double>(b.first) / b.second, 4);
  return sum / static_cast<double>(below.size());
}

Diagnostics diagnose(const ReportInputs& in) {
  Diagnostics dg{};
  dg.mean_v_cons_px_s = dg.proposed_far_speed_px_s = dg.proposed_far_confident_high = kNaN;
  dg.proposed_near_below_v_cons = dg.mean_brightness_accuracy = kNaN;
  std::map<std::string, double> v_cons;
  if (!in.subjects.empty()) {
    double vc = 0, br = 0;
    for (const auto& s : in.subjects) {
      v_cons[s.subject] = s.v_cons_px_s;
      vc += s.v_cons_px_s;
      br += s.brightness_accuracy;
    }
    dg.mean_v_cons_px_s = vc / static_cast<double>(in.subjects.size());
    dg.mean_brightness_accuracy = br / static_cast<double>(in.subjects.size());
  }
  auto method_of = [](const std::string& m) {
    const auto it = std::find(methods().begin(), methods().end(), m);
    return it == methods().end() ? -1 : static_cast<int>(it - methods().begin());
  };
  // The proposed method's speed far from and near the target.
  int n_far = 0, n_far_high = 0, n_near = 0, n_near_below = 0;
  double far_speed = 0;
  for (const auto& s : in.steps) {
    const auto it = v_cons.find(s.subject);
    if (s.method != "proposed" || s.cls < 0 || it == v_cons.end()) continue;
    if (std::hypot(s.cursor_x_px - s.target_x_px, s.cursor_y_px - s.target_y_px) > 120.0) {
      ++n_far;
      far_speed += s.speed_px_s;
      n_far_high += s.d > 0.5 ? 1 : 0;
    } else {
      ++n_near;
      n_near_below += s.speed_px_s < it->second - 1e-9 ? 1 : 0;
    }
  }
  if (n_far) {
    dg.proposed_far_speed_px_s = far_speed / n_far;
    dg.proposed_far_confident_high = static_cast<double>(n_far_high) / n_far;
  }
  if (n_near) dg.proposed_near_below_v_cons = static_cast<double>(n_near_below) / n_near;
  // Approach and hold of every hit target: steps of one attempt, split where the target moves.
  std::map<std::tuple<std::string, std::string, std::string, int, int>, std::string> status;
  for (const auto& t : in.trials) status[{t.subject, t.method, t.task, t.trial_index, t.attempt}] = t.status;
  double sum[3][2][2] = {};
  auto close_segment = [&](int m, int task, double t_start, double t_entry, double t_end) {
    if (m < 0 || std::isnan(t_entry)) return;
    sum[m][task][0] += t_entry - t_start;
    sum[m][task][1] += t_end - t_entry;
    ++dg.phases[m][task].n_targets;
  };
  for (std::size_t i = 0; i < in.steps.size();) {
    const StepRow& first = in.steps[i];
    std::size_t j = i;
    while (j < in.steps.size() && in.steps[j].subject == first.subject && in.steps[j].method == first.method &&
           in.steps[j].task == first.task && in.steps[j].trial_index == first.trial_index &&
           in.steps[j].attempt == first.attempt)
      ++j;
    const int m = method_of(first.method), task = first.task == "multi" ? 1 : 0;
    const auto st = status.find({first.subject, first.method, first.task, first.trial_index, first.attempt});
    const bool trial_hit = st != status.end() && st->second == "hit";
    double t_start = 0, t_entry = kNaN;
    for (std::size_t k = i; k < j; ++k) {
      const StepRow& s = in.steps[k];
      if (std::isnan(t_entry) && std::hypot(s.cursor_x_px - s.target_x_px, s.cursor_y_px - s.target_y_px) < 30.0)
        t_entry = s.t_s;
      const bool last = k + 1 == j;
      const bool target_moves = !last && (in.steps[k + 1].target_x_px != s.target_x_px || in.steps[k + 1].target_y_px != s.target_y_px);
      if (target_moves || (last && trial_hit)) {
        close_segment(m, task, t_start, t_entry, s.t_s);
        t_start = s.t_s;
        t_entry = kNaN;
      }
    }
    i = j;
  }
  for (int m = 0; m < 3; ++m)
    for (int t = 0; t < 2; ++t)
      if (const int n = dg.phases[m][t].n_targets) {
        dg.phases[m][t].approach_s = sum[m][t][0] / n;
        dg.phases[m][t].hold_s = sum[m][t][1] / n;
      }
  return dg;
}

std::vector<PaperCheck> paper_checks(const ReportInputs& in, const Analysis& a) {
  const Diagnostics dg = diagnose(in);
  auto mean3 = [&](const char* key) { return a.metric(key).mean; };
  // Reasons a reaching-time ordering can fail, each stated only when the numbers show it.
  auto time_reasons = [&](int task, const std::vector<double>& m) {
    std::string why;
    const auto& P = dg.phases[0][task];
    const auto& A = dg.phases[1][task];
    const auto& D = dg.phases[2][task];
    if (!(m[0] < m[1] && m[0] < m[2]) && std::isfinite(dg.proposed_far_speed_px_s) &&
        std::isfinite(dg.mean_v_cons_px_s) && !(dg.proposed_far_speed_px_s > dg.mean_v_cons_px_s + 0.5))
      why += "the proposed method is not faster far from the target (its mean speed beyond 120 px is " +
             num(dg.proposed_far_speed_px_s) + " px/s against a mean v_cons of " + num(dg.mean_v_cons_px_s) +
             "; d > 0.5 in " + pct(dg.proposed_far_confident_high) +
             " of those steps, and eq. 9 is flat around σ, so only d near 1 gives speed); ";
    if (A.approach_s < D.approach_s && A.hold_s > D.hold_s)
      why += "the attenuation of eq. 11 brings DAV to the hit radius sooner than DV (" + num(A.approach_s, 1) + " vs " +
             num(D.approach_s, 1) + " s) but makes it slower to stay there for 4 steps (" + num(A.hold_s, 1) + " vs " +
             num(D.hold_s, 1) + " s: carried velocities add up when classes alternate near the target; the proposed "
             "method " + num(P.approach_s, 1) + " and " + num(P.hold_s, 1) + " s); ";
    if (why.empty()) why = "no cause found in the speed or phase diagnostics; ";
    return why.substr(0, why.size() - 2);
  };
  // The pairs of the paper's ordering that ours reverses, each with its paired test: a reversal
  // the subjects cannot tell apart (Holm p ≥ .05) is sampling noise, which is a reason too.
  auto reversed_pairs = [&](const char* key, std::vector<std::pair<int, int>> paper_lt, const char* unit) {
    const MetricResult& mr = a.metric(key);
    std::string why;
    for (const auto& [i, j] : paper_lt) {
      if (mr.mean[static_cast<std::size_t>(i)] < mr.mean[static_cast<std::size_t>(j)]) continue;
      const PairedT* t = nullptr;
      for (const auto& pt : mr.pairwise)
        if ((pt.a == i && pt.b == j) || (pt.a == j && pt.b == i)) t = &pt;
      why += std::string(kMethodNames[i]) + " − " + kMethodNames[j] + " = " +
             num(mr.mean[static_cast<std::size_t>(i)] - mr.mean[static_cast<std::size_t>(j)]) + " " + unit;
      if (t && std::isfinite(t->p_holm) && t->p_holm >= 0.05)
        why += ", which the " + std::to_string(t->n) + " subjects cannot tell from no difference (paired t, Holm p = " +
               pval(t->p_holm) + ")";
      else if (t && std::isfinite(t->p_holm))
        why += " (paired t, Holm p = " + pval(t->p_holm) + ": a real difference)";
      why += "; ";
    }
    return why;
  };
  auto indistinguishable = [](const std::string& why) { return why.find("cannot tell") != std::string::npos; };
  auto trim = [](std::string why) {
    if (why.size() >= 2 && why.compare(why.size() - 2, 2, "; ") == 0) why.resize(why.size() - 2);
    return why;
  };
  // The paper's ordering of a reaching time: every (i, j) of paper_lt has mean i < mean j.
  auto reaching_check = [&](const char* key, int task, const std::vector<std::pair<int, int>>& paper_lt) {
    const auto m = mean3(key);
    PaperCheck c{key, true, ""};
    for (const auto& [i, j] : paper_lt) c.agrees = c.agrees && m[static_cast<std::size_t>(i)] < m[static_cast<std::size_t>(j)];
    if (c.agrees) return c;
    const std::string pairs = reversed_pairs(key, paper_lt, "s");
    std::string reasons = time_reasons(task, m);
    if (indistinguishable(pairs) && reasons.rfind("no cause found", 0) == 0) reasons.clear();
    c.why = trim(pairs + reasons);
    return c;
  };
  std::vector<PaperCheck> out;
  out.push_back(reaching_check("single_reaching_time_s", 0, {{0, 1}, {1, 2}}));
  out.push_back(reaching_check("multi_reaching_time_s", 1, {{0, 1}, {0, 2}}));
  {
    const auto m = mean3("single_last4_distance_px");
    PaperCheck c{"single_last4_distance_px", m[0] < m[1] && m[0] < m[2], ""};
    if (!c.agrees) {
      c.why = reversed_pairs("single_last4_distance_px", {{0, 1}, {0, 2}}, "px");
      if (std::isfinite(dg.proposed_near_below_v_cons))
        c.why += "near the target (within 120 px) " + pct(dg.proposed_near_below_v_cons) +
                 " of the proposed method's steps are slower than v_cons";
      else if (!indistinguishable(c.why))
        c.why = "no cause found: without the subjects' models (v_cons) the steps cannot be compared with v_cons";
      c.why = trim(c.why);
    }
    out.push_back(c);
  }
  {
    const double d = a.metric("deceleration_success").mean[0];
    const double chance = deceleration_chance(in);
    PaperCheck c{"deceleration_success", d > 2 * chance && d > 0.5, ""};
    if (!c.agrees && !std::isfinite(dg.proposed_near_below_v_cons)) {
      c.why = "no cause found: without the subjects' models (v_cons) the steps cannot be compared with v_cons";
    } else if (!c.agrees) {
      const double p = dg.proposed_near_below_v_cons;
      c.why = "within 120 px of the target a proposed step is below v_cons with probability " + num(p, 2) +
              " (four independent steps: " + pct(std::pow(p, 4)) + "); that needs d below d_m, and at a brightness "
              "accuracy of " + pct(dg.mean_brightness_accuracy) + " (paper 69.1 %) the dim stimulus's d crosses d_m often";
    }
    out.push_back(c);
  }
  return out;
}

}  // namespace reach::study
