#pragma once
// What the service's parts share: configuration, the store and its writer, the network server
// (to publish), the metrics and the log. Owned by Service; the managers keep a reference.
#include <filesystem>

#include "reach/db/store.hpp"
#include "reach/db/writer.hpp"
#include "reach/net/server.hpp"
#include "reach/service/config.hpp"
#include "reach/service/log.hpp"
#include "reach/service/metrics.hpp"

namespace reach::service {

class StreamHub;

struct ServiceContext {
  ServeConfig config;
  std::filesystem::path var_dir;
  std::string server_id;  // this server among those sharing the database (the owner its rows name)
  db::Store* store = nullptr;
  db::StepWriter* writer = nullptr;
  net::Server* server = nullptr;
  Metrics* metrics = nullptr;
  Logger* log = nullptr;
  StreamHub* stream = nullptr;  // the live EEG input (/ws/eeg)
  // Hot-path metrics, registered once at start.
  Histogram* decode_latency = nullptr;   // seconds per decision step, every session
  Histogram* realtime_decode_latency = nullptr;  // the same, realtime sessions only
  Histogram* db_write_latency = nullptr; // seconds per write transaction
  Histogram* step_jitter = nullptr;      // realtime sessions: |wall interval between steps − step_s|, s
  std::atomic<std::int64_t>* steps_total = nullptr;
  std::atomic<std::int64_t>* trials_total = nullptr;
  std::atomic<std::int64_t>* alerts_total = nullptr;
};

}  // namespace reach::service
