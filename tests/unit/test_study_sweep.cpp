// `reach experiment --sweep`: the parameter text, and the JSON of a (tiny) sweep.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "reach/core/errors.hpp"
#include "reach/study/sweep.hpp"

namespace {

using namespace reach::study;

std::string param_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const reach::InvalidArgument& e) {
    return e.param();
  }
  return "(no error)";
}

TEST(StudySweep, ParameterText_IsParsedAndChecked) {
  const SweepConfig c = parse_sweep("ssvep_uv=2,2.85,4", {});
  EXPECT_EQ(c.parameter, "ssvep_uv");
  EXPECT_EQ(c.values, (std::vector<double>{2, 2.85, 4}));
  EXPECT_EQ(param_of([] { parse_sweep("brightness_ratio", {}); }), "--sweep");
  EXPECT_EQ(param_of([] { parse_sweep("brightness_ratio=1.2,x", {}); }), "--sweep");
  EXPECT_EQ(param_of([] { parse_sweep("alpha_uv=3", {}); }), "--sweep parameter");
  EXPECT_EQ(param_of([] { parse_sweep("brightness_ratio=0.5", {}); }), "--sweep brightness_ratio");  // must be >= 1
}

TEST(StudySweep, Json_HasAPointPerValueWithTheStudysSummary) {
  StudyConfig study;
  study.subjects = 1;
  study.single_targets = 1;
  study.multi_trials = 1;
  SweepConfig c = parse_sweep("brightness_ratio=1.2,3", study);
  const SweepResult r = run_sweep(c);
  const nlohmann::json j = sweep_json(r, 1.5);
  ASSERT_TRUE(j.contains("sweep")) << j.dump();
  const auto& s = j["sweep"];
  EXPECT_EQ(s["parameter"], "brightness_ratio");
  ASSERT_EQ(s["points"].size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    const auto& p = s["points"][i];
    EXPECT_EQ(p["value"], c.values[i]);
    for (const char* k : {"brightness_accuracy", "cca_accuracy", "d_m", "v_cons_px_s"}) EXPECT_TRUE(p[k].is_number()) << k;
    for (const char* m : {"proposed", "dav", "dv"}) {
      EXPECT_EQ(p["methods"][m].size(), 8u) << m;
      EXPECT_TRUE(p["methods"][m].contains("single_reaching_time_s"));
    }
    EXPECT_EQ(p["anova"].size(), 8u);
    EXPECT_EQ(p["orderings"].size(), 4u);
  }
  // A brighter bright stimulus separates the brightness classes better.
  EXPECT_GT(s["points"][1]["brightness_accuracy"].get<double>(), s["points"][0]["brightness_accuracy"].get<double>());
  EXPECT_EQ(j["wall_s"], 1.5);
  // The same targets at every value: only the cohort parameter differs.
  ASSERT_EQ(r.points.size(), 2u);
  EXPECT_EQ(r.points[0].analysis.n_trials > 0, true);
}

}  // namespace
