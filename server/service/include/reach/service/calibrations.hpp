#pragma once
// Calibration jobs: POST /subjects/{id}/calibrations runs the offline protocol (4 blocks x 8
// trials) on its source in a thread of its own, reports progress to the store and to the
// WebSocket channel "calibration/<id>", keeps the raw recording under var/recordings/, trains
// the model and makes it the subject's active one.
#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "reach/service/context.hpp"

namespace reach::service {

class CalibrationManager {
public:
  explicit CalibrationManager(ServiceContext& ctx);
  ~CalibrationManager();

  nlohmann::json create(std::int64_t subject_id, const nlohmann::json& body);  // → 202 body
  int running();
  bool subject_running(std::int64_t subject_id);
  bool uses_recording(std::int64_t recording_id);  // a running calibration records into it or trains from it
  // hello and the last progress, sent before the connection joins the channel.
  std::vector<std::string> greeting(std::int64_t id, const std::string& role);
  void shutdown();  // cancels the running jobs (they end failed: server.shutdown) and joins

private:
  struct Job;
  void run(const std::shared_ptr<Job>& job);
  ServiceContext& ctx_;
  std::mutex mutex_;
  std::map<std::int64_t, std::shared_ptr<Job>> jobs_;
};

}  // namespace reach::service
