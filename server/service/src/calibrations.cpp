#include "reach/service/calibrations.hpp"

#include "cluster.hpp"

#include <filesystem>
#include <fstream>

#include "reach/calib/markers.hpp"
#include "reach/calib/protocol.hpp"
#include "reach/eeg/biosig_reader.hpp"
#include "reach/eeg/raw_recording.hpp"
#include "reach/calib/train.hpp"
#include "reach/eeg/virtual_subject.hpp"
#include "reach/service/api_util.hpp"
#include "reach/service/auth.hpp"
#include "reach/service/devices.hpp"
#include "reach/service/recordings.hpp"
#include "reach/service/scheduling.hpp"
#include "reach/service/stream_input.hpp"
#include "reach/service/views.hpp"

namespace reach::service {

using nlohmann::json;

struct CalibrationManager::Job {
  std::int64_t id = 0, subject_id = 0;
  json request;
  std::string source_kind;
  std::uint64_t subject_seed = 1;
  std::optional<std::int64_t> recording_id;
  double window_s = 1.0;
  std::string epoch_filter = "causal";  // how training epochs are filtered (core::EpochFilter)
  bool fast = false;
  std::unique_ptr<eeg::Source> stream;  // kind stream: the leased live input; kind device: the amplifier
  std::optional<calib::CalibrationRecording> prepared;  // a recording read with the request's markers
  std::shared_ptr<eeg::Clock> clock;    // kind device: the real-time clock its samples are read on
  std::atomic<bool> cancel{false};
  std::atomic<bool> done{false};
  std::mutex mutex;
  json last_progress;
  std::thread thread;
};

namespace {

// Ends the protocol when the server shuts down: record_calibration polls read().
class CancellableSource final : public eeg::Source {
public:
  CancellableSource(eeg::Source& inner, const std::atomic<bool>& cancel) : inner_(inner), cancel_(cancel) {}
  const eeg::SourceInfo& info() const override { return inner_.info(); }
  std::optional<eeg::Chunk> read(std::int64_t max_samples) override {
    if (cancel_.load()) throw Error("server.shutdown", "the server stopped during the calibration");
    return inner_.read(max_samples);
  }
  bool finished() const override { return inner_.finished(); }

private:
  eeg::Source& inner_;
  const std::atomic<bool>& cancel_;
};

// One marker of the request's events: an event code (integer) or an event label (string).
calib::Marker parse_marker(const json& v, const std::string& field) {
  if (v.is_number_integer() && v.get<std::int64_t>() >= 0 && v.get<std::int64_t>() <= 0xFFFF)
    return {static_cast<int>(v.get<std::int64_t>()), ""};
  if (v.is_string() && !v.get<std::string>().empty() && v.get<std::string>().size() <= 255)
    return {std::nullopt, v.get<std::string>()};
  throw invalid_field(field, "must be an event code (0..65535) or an event label (1..255 characters)");
}

// "events": "server" (the codes the server writes in its own recordings), or
// {"cue": MARKER | [MARKER x 8], "flicker": {"0": MARKER, ..., "7": MARKER} | [MARKER x 8],
//  "flicker_s": seconds when the flicker events carry no duration}.
calib::ProtocolMarkers parse_markers(const json& v) {
  if (v.is_string()) {
    if (v.get<std::string>() != "server") throw invalid_field("events", "must be \"server\" or an object {cue, flicker}");
    return calib::server_markers();
  }
  if (!v.is_object()) throw invalid_field("events", "must be \"server\" or an object {cue, flicker}");
  BodyReader b(v, "events.");
  calib::ProtocolMarkers m;
  const json* cue = b.opt_value("cue");
  if (!cue) throw invalid_field("events.cue", "is required: the marker of the cue before each flicker");
  if (cue->is_array()) {
    if (cue->size() != 8) throw invalid_field("events.cue", "a list must have one marker per stimulus (8)");
    for (std::size_t s = 0; s < cue->size(); ++s) m.cue.push_back(parse_marker((*cue)[s], "events.cue." + std::to_string(s)));
  } else {
    m.cue.push_back(parse_marker(*cue, "events.cue"));
  }
  const json* flicker = b.opt_value("flicker");
  if (!flicker) throw invalid_field("events.flicker", "is required: the flicker onset marker of each stimulus 0..7");
  for (int s = 0; s < 8; ++s) {
    const std::string key = std::to_string(s), field = "events.flicker." + key;
    if (flicker->is_array() && flicker->size() == 8) m.flicker.push_back(parse_marker((*flicker)[static_cast<std::size_t>(s)], field));
    else if (flicker->is_object() && flicker->contains(key)) m.flicker.push_back(parse_marker(flicker->at(key), field));
    else throw invalid_field(flicker->is_object() ? field : "events.flicker",
                             flicker->is_object() ? "is missing: every stimulus 0..7 needs its flicker marker"
                                                  : "must be {\"0\": MARKER, ..., \"7\": MARKER} or a list of 8 markers");
  }
  if (flicker->is_object() && flicker->size() != 8)
    throw invalid_field("events.flicker", "has keys besides the stimuli \"0\"..\"7\"");
  m.flicker_s = b.number("flicker_s", 0.5, 60.0, 7.0);
  b.finish();
  return m;
}

// A stored recording as calibration trials: the server's own keep their schedule unless the
// request maps markers; an uploaded file needs the mapping. Read here, before the job is
// accepted, so a file that does not give the protocol is answered 422 up front.
calib::CalibrationRecording prepare_recording(ServiceContext& ctx, const db::Recording& rec,
                                              const std::optional<calib::ProtocolMarkers>& markers) {
  const auto path = ctx.var_dir / rec.path;
  if (rec.format == "mat")
    throw ApiError(422, "request.impossible", "a .mat recording holds epochs, not the continuous protocol", "source.recording_id");
  if (!markers && rec.format != "reach-f32")
    throw ApiError(422, "data.markers",
                   "an uploaded ." + rec.format + " recording needs \"events\": which event is the cue and which the flicker of "
                   "each stimulus ({\"cue\": CODE, \"flicker\": {\"0\": CODE, ..., \"7\": CODE}}, or \"server\")",
                   "events");
  try {
    if (rec.format == "reach-f32") {
      if (markers) return calib::recording_from_markers(eeg::load_raw(path), *markers);
      if (rec.origin != "calibration")
        throw ApiError(422, "data.markers",
                       "recording " + std::to_string(rec.id) + " was kept from a " + rec.origin +
                           ", not a calibration: give \"events\" to say which markers are the protocol's",
                       "events");
      return calib::load_recording(path);
    }
    return calib::recording_from_markers(eeg::read_biosig(path), *markers);
  } catch (const calib::MarkerError& e) {
    throw ApiError(422, e.code(), e.what(), e.field());
  } catch (const DataError& e) {
    throw ApiError(422, e.code(), e.what(), "source.recording_id");
  }
}

}  // namespace

CalibrationManager::CalibrationManager(ServiceContext& ctx) : ctx_(ctx) {}
CalibrationManager::~CalibrationManager() { shutdown(); }

int CalibrationManager::running() {
  std::lock_guard lock(mutex_);
  int n = 0;
  for (auto& [id, j] : jobs_) n += j->done ? 0 : 1;
  return n;
}

bool CalibrationManager::subject_running(std::int64_t subject_id) {
  std::lock_guard lock(mutex_);
  for (auto& [id, j] : jobs_)
    if (j->subject_id == subject_id && !j->done) return true;
  return false;
}

bool CalibrationManager::uses_recording(std::int64_t recording_id) {
  std::vector<std::int64_t> ids;
  {
    std::lock_guard lock(mutex_);
    for (auto& [id, j] : jobs_)
      if (!j->done) {
        if (j->recording_id == recording_id) return true;
        ids.push_back(id);
      }
  }
  for (const auto id : ids) {
    const auto c = ctx_.store->calibration(id);
    if (c && c->recording_id == recording_id) return true;
  }
  // Its own recording's row exists before the calibration links it: by the name it was given.
  const auto r = ctx_.store->recording(recording_id);
  if (r && r->origin == "calibration" && r->meta.contains("calibration_id"))
    for (const auto id : ids)
      if (r->meta["calibration_id"] == id) return true;
  return false;
}

json CalibrationManager::create(std::int64_t subject_id, const json& body) {
  if (!ctx_.store->subject(subject_id)) throw not_found("subject", subject_id);
  BodyReader b(body);
  const json& src = b.object("source");
  const double window_s = b.number("window_s", 0.5, 4.0, 1.0);
  const std::string epoch_filter = b.choice("epoch_filter", {"causal", "zero_phase"}, "causal");
  const std::string pace = b.choice("pace", {"realtime", "fast"}, "realtime");
  BodyReader sb(src, "source.");
  auto job = std::make_shared<Job>();
  job->source_kind = sb.choice("kind", {"virtual", "stream", "recording", "device"});
  if (job->source_kind == "virtual") job->subject_seed = static_cast<std::uint64_t>(sb.integer("subject_seed", 0, INT64_MAX));
  std::optional<DeviceRequest> device;
  if (job->source_kind == "device") device = read_device_source(sb);
  if (job->source_kind == "recording") job->recording_id = sb.integer("recording_id", 1, INT64_MAX);
  sb.finish();
  std::optional<calib::ProtocolMarkers> markers;
  const json* events = b.opt_value("events");
  if (events) {
    if (job->source_kind != "recording")
      throw invalid_field("events", "maps a recording's markers: only with source kind recording");
    markers = parse_markers(*events);
  }
  b.finish();
  if ((job->source_kind == "stream" || job->source_kind == "device") && pace == "fast")
    throw ApiError(422, "request.impossible", "a live EEG " + job->source_kind + " runs in real time: use pace realtime", "pace");
  if (job->source_kind == "stream") {
    std::string why;
    job->stream = ctx_.stream->lease(&why);
    if (!job->stream) throw ApiError(409, "stream.busy", why, "source.kind");
  }
  if (device) {
    job->clock = std::make_shared<eeg::SteadyClock>();
    job->stream = open_device(ctx_.config, *device, *job->clock, {});
  }
  if (job->recording_id) {
    const auto rec = ctx_.store->recording(*job->recording_id);
    if (!rec || rec->subject_id != subject_id)
      throw ApiError(404, "recording.not_found", "subject " + std::to_string(subject_id) + " has no recording " + std::to_string(*job->recording_id), "source.recording_id");
    require_recording_here(ctx_, *rec, "source.recording_id");
    job->prepared = prepare_recording(ctx_, *rec, markers);
  }
  if (subject_running(subject_id)) throw ApiError(409, "calibration.conflict", "subject " + std::to_string(subject_id) + " is being calibrated already");
  if (job->source_kind != "recording") require_recording_space(ctx_);
  job->subject_id = subject_id;
  job->window_s = window_s;
  job->epoch_filter = epoch_filter;
  job->fast = pace == "fast";
  json source = device ? device->echo() : json{{"kind", job->source_kind}};
  if (job->source_kind == "virtual") source["subject_seed"] = job->subject_seed;
  if (job->recording_id) source["recording_id"] = *job->recording_id;
  job->request = {{"source", source}, {"window_s", window_s}, {"epoch_filter", epoch_filter}, {"pace", pace}};
  if (events) job->request["events"] = *events;
  const db::Calibration rec = ctx_.store->insert_calibration(subject_id, job->request);
  job->id = rec.id;
  {
    const calib::ProtocolParams protocol;
    ctx_.store->update_calibration_progress(rec.id, {{"phase", "lead_in"}, {"block", 0}, {"trial", 0}, {"stimulus", -1},
                                                     {"n_blocks", protocol.n_blocks}, {"n_trials_per_block", protocol.n_stimuli},
                                                     {"fraction", 0.0}});
  }
  {
    std::lock_guard lock(mutex_);
    for (auto it = jobs_.begin(); it != jobs_.end();) {  // finished jobs leave memory
      if (it->second->done) {
        if (it->second->thread.joinable()) it->second->thread.join();
        it = jobs_.erase(it);
      } else {
        ++it;
      }
    }
    jobs_[rec.id] = job;
    job->thread = std::thread([this, job] { run(job); });
  }
  ctx_.log->info("calibration.started", {{"calibration_id", rec.id}, {"subject_id", subject_id}, {"pace", pace}});
  return {{"id", rec.id}, {"status", "running"}, {"ws", "/ws/calibrations/" + std::to_string(rec.id)}};
}

std::vector<std::string> CalibrationManager::greeting(std::int64_t id, const std::string& role) {
  std::shared_ptr<Job> job;
  {
    std::lock_guard lock(mutex_);
    if (auto it = jobs_.find(id); it != jobs_.end()) job = it->second;
  }
  json last;
  if (job) {
    std::lock_guard lock(job->mutex);
    last = job->last_progress;
  }
  const auto rec = ctx_.store->calibration(id);
  if (!job && rec && rec->status == "running" && rec->owner && *rec->owner != ctx_.server_id) {
    // Its progress is published by the server that runs it.
    throw elsewhere(*ctx_.store, "calibration.elsewhere", "calibration " + std::to_string(id) + " runs on", *rec->owner,
                    "watch it there");
  }
  json hello = base_hello(role, rec ? rec->request.value("pace", "realtime") : "realtime");
  hello["calibration_id"] = id;
  hello["status"] = rec ? rec->status : "failed";
  std::vector<std::string> out{wire_text(hello)};
  if (last.is_null() && rec && rec->progress.contains("phase")) {
    last = rec->progress;
    last["type"] = "calibration";
    last["calibration_id"] = id;
    last["status"] = rec->status;
  }
  if (!last.is_null()) out.push_back(wire_text(last));
  return out;
}

void CalibrationManager::run(const std::shared_ptr<Job>& job) {
  // A fast calibration is headless work: it yields the CPU to realtime sessions.
  apply_thread_role(job->fast ? ThreadRole::background : ThreadRole::realtime_loop);
  const std::string channel = "calibration/" + std::to_string(job->id);
  auto publish = [&](const json& j) { ctx_.server->publish(channel, wire_text(j), net::Priority::reliable); };
  // The last progress message with the final status (and the model or the error).
  auto final_message = [&](const std::string& status, const json& extra) {
    json m;
    {
      std::lock_guard lock(job->mutex);
      m = job->last_progress;
    }
    if (m.is_null()) {
      const calib::ProtocolParams protocol;
      m = {{"type", "calibration"}, {"calibration_id", job->id}, {"phase", "lead_in"}, {"block", 0}, {"trial", 0},
           {"stimulus", -1}, {"n_blocks", protocol.n_blocks}, {"n_trials_per_block", protocol.n_stimuli}, {"fraction", 0.0}};
    }
    m["status"] = status;
    if (status == "done") {
      m["phase"] = "done";
      m["fraction"] = 1.0;
    }
    for (auto it = extra.begin(); it != extra.end(); ++it) m[it.key()] = it.value();
    {
      std::lock_guard lock(job->mutex);
      job->last_progress = m;
    }
    return m;
  };
  std::optional<std::int64_t> recording_id = job->recording_id;
  try {
    calib::CalibrationRecording rec;
    if (job->source_kind == "recording") {
      rec = std::move(*job->prepared);
      job->prepared.reset();
    } else {
      calib::ProtocolParams protocol;
      const auto schedule = calib::calibration_schedule(protocol);
      std::shared_ptr<eeg::Clock> clock;
      std::unique_ptr<eeg::VirtualSubject> subject;
      if (job->clock) {
        clock = job->clock;  // the amplifier's
      } else if (job->stream) {
        clock = ctx_.stream->clock();  // a person looks at the cues of the stimulus page
      } else {
        if (job->fast) clock = std::make_shared<eeg::SimulatedClock>();
        else clock = std::make_shared<eeg::SteadyClock>();
        subject = std::make_unique<eeg::VirtualSubject>(eeg::VirtualSubjectConfig::for_subject(job->subject_seed),
                                                        std::make_shared<eeg::ScriptedGaze>(calib::gaze_schedule(schedule)), *clock);
      }
      CancellableSource cancellable(job->stream ? *job->stream : static_cast<eeg::Source&>(*subject), job->cancel);
      // The EEG is kept as it is recorded, with the protocol's markers as they happen.
      KeptRecording kept(ctx_, job->subject_id, "calibration", "calibration-" + std::to_string(job->id), cancellable.info(),
                         {{"calibration_id", job->id}, {"source", job->request["source"]}});
      eeg::RecordedSource source(cancellable, kept.writer());
      const int n_total = protocol.n_blocks * protocol.n_stimuli;
      auto progress = [&](const calib::ProgressEvent& e) {
        const int done = e.phase == calib::Phase::done ? n_total : e.block * e.n_trials_per_block + e.trial;
        const json p = {{"phase", calib::to_string(e.phase)},
                        {"block", e.block},
                        {"trial", e.trial},
                        {"stimulus", e.stimulus},
                        {"n_blocks", e.n_blocks},
                        {"n_trials_per_block", e.n_trials_per_block},
                        {"fraction", static_cast<double>(done) / n_total}};
        if (const auto m = calib::protocol_marker(e, protocol, cancellable.info().srate_hz)) kept.writer().add_file_event(*m);
        json msg = p;
        msg["type"] = "calibration";
        msg["calibration_id"] = job->id;
        msg["status"] = "running";
        {
          std::lock_guard lock(job->mutex);
          job->last_progress = msg;
        }
        publish(msg);
        try {
          ctx_.store->update_calibration_progress(job->id, p);
        } catch (const std::exception& ex) {
          ctx_.log->warning("calibration.progress_not_stored", {{"calibration_id", job->id}, {"error", ex.what()}});
        }
      };
      recording_id = kept.id();
      try {
        rec = calib::record_calibration(source, *clock, protocol, progress);
      } catch (...) {
        kept.finish({{"ended", "failed"}});  // what was recorded stays, readable
        throw;
      }
      kept.finish(calib::protocol_json(rec));
    }
    calib::TrainParams tp;
    tp.features.window_s = job->window_s;
    tp.features.epoch_filter = core::epoch_filter_from_string(job->epoch_filter);
    const calib::TrainResult result = calib::train_from_recording(rec, tp);
    json report = calib::report_to_json(result.report);
    report["n_components"] = result.model.n_components;
    report["sigma"] = result.model.sigma;
    report["v_cons_px_s"] = result.model.v_cons_px_s;
    report["d_m"] = result.model.d_m;
    report["brightness_accuracy"] = result.model.brightness_accuracy;
    report["cca_accuracy"] = result.report.cca_accuracy;
    const db::Model m = ctx_.store->insert_model(job->subject_id, job->id, calib::model_to_json(result.model), true);
    ctx_.store->finish_calibration(job->id, "done", report, m.id, recording_id, nullptr);
    publish(final_message("done", {{"model_id", m.id}}));
    ctx_.log->info("calibration.done", {{"calibration_id", job->id}, {"model_id", m.id},
                                         {"cca_accuracy", result.report.cca_accuracy},
                                         {"brightness_accuracy", result.model.brightness_accuracy}});
  } catch (const std::exception& e) {
    const auto* re = dynamic_cast<const Error*>(&e);
    const json error = {{"code", re ? re->code() : std::string("server.internal")}, {"message", e.what()}};
    try {
      ctx_.store->finish_calibration(job->id, "failed", nullptr, std::nullopt, recording_id, error);
    } catch (const std::exception& ex) {
      ctx_.log->error("calibration.not_stored", {{"calibration_id", job->id}, {"error", ex.what()}});
    }
    publish(final_message("failed", {{"error", error}}));
    ctx_.log->warning("calibration.failed", {{"calibration_id", job->id}, {"error", error}});
  }
  job->stream.reset();  // give the live stream back
  job->done = true;
}

void CalibrationManager::shutdown() {
  std::map<std::int64_t, std::shared_ptr<Job>> jobs;
  {
    std::lock_guard lock(mutex_);
    jobs.swap(jobs_);
  }
  for (auto& [id, j] : jobs) j->cancel = true;
  for (auto& [id, j] : jobs)
    if (j->thread.joinable()) j->thread.join();
}

}  // namespace reach::service
