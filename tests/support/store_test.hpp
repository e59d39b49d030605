#pragma once
// The fixture of the store's tests (test_db_store*.cpp): every StoreTest case runs once per
// engine (StoreTest.Case/sqlite, StoreTest.Case/postgresql) on a fresh empty database of its
// own, opened by Store::open, with rows to insert made the same way in every case.
#include <cstdint>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "pg_test_db.hpp"
#include "reach/db/store.hpp"

namespace reach::testing {

// The code of the reach::Error f throws ("no error" when it returns).
template <class F> std::string error_code_of(F&& f) {
  try {
    f();
  } catch (const reach::Error& e) {
    return e.code();
  }
  return "no error";
}

class StoreTest : public ::testing::TestWithParam<Backend> {
protected:
  TestDb db{GetParam()};
  std::string file = db.target();
  std::unique_ptr<reach::db::Store> store = reach::db::Store::open(file);

  reach::db::Trial make_trial(std::int64_t session_id, std::int64_t subject_id,
                              const std::string& method = "proposed", const std::string& task = "single",
                              int index = 0) {
    reach::db::Trial t;
    t.session_id = session_id;
    t.subject_id = subject_id;
    t.method = method;
    t.task = task;
    t.index = index;
    t.targets = nlohmann::json::array({nlohmann::json::array({100.0, 200.0})});
    t.start_t_s = 10.0;
    return t;
  }
  static reach::db::Step make_step(std::int64_t trial_id, int k) {
    reach::db::Step s;
    s.trial_id = trial_id;
    s.k = k;
    s.t_s = 0.5 * (k + 1);
    s.cls = k % 4;
    s.rho = {0.1, 0.2, 0.3, 0.4 + k};
    s.alpha = 1.5;
    s.d = -0.25;
    s.speed_px_s = 27.0;
    s.vx_px_s = 3.0;
    s.vy_px_s = -4.0;
    s.cursor_x_px = 10.0 + k;
    s.cursor_y_px = 20.0;
    s.target_x_px = 300.0;
    s.target_y_px = 400.0;
    s.tcp_x_mm = 1.0;
    s.tcp_y_mm = 2.0;
    s.tcp_z_mm = 3.0;
    s.projected_x_mm = 4.0;
    s.projected_y_mm = 5.0;
    s.tracking_error_mm = 0.75;
    s.gaze = (k + 3) % 8;
    s.gaze_changes = k % 3;
    return s;
  }
};

}  // namespace reach::testing
