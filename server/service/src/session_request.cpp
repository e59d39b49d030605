#include "session_request.hpp"

#include <cmath>

#include "reach/calib/model.hpp"
#include "reach/eeg/biosig_reader.hpp"
#include "reach/eeg/file_replay.hpp"
#include "reach/eeg/raw_recording.hpp"
#include "reach/service/api_util.hpp"
#include "reach/service/auth.hpp"
#include "reach/service/recordings.hpp"
#include "reach/service/stream_input.hpp"
#include "reach/service/views.hpp"
#include "reach/sim/robot_factory.hpp"

namespace reach::service {

using nlohmann::json;

namespace {

// Targets from the request: single [[x,y],...]; multi [[[x,y],...],...].
std::vector<std::vector<Eigen::Vector2d>> parse_targets(const json& v, task::TaskKind kind, const core::Workspace& ws,
                                                        int per_multi) {
  if (!v.is_array() || v.empty() || v.size() > 50) throw invalid_field("targets", "must be a list of 1..50 trials");
  auto point = [&](const json& p, const std::string& field) {
    if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number())
      throw invalid_field(field, "must be [x, y] in pixels");
    const double x = p[0].get<double>(), y = p[1].get<double>();
    const double r = task::TaskParams{}.target_radius_px;
    if (!std::isfinite(x) || !std::isfinite(y) || x < r || x > ws.width_px - r || y < r || y > ws.height_px - r)
      throw invalid_field(field, "must lie inside the 1060 x 620 px workspace, at least the target radius (25 px) from its edges");
    return Eigen::Vector2d(x, y);
  };
  std::vector<std::vector<Eigen::Vector2d>> out;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::string f = "targets." + std::to_string(i);
    if (kind == task::TaskKind::single) {
      out.push_back({point(v[i], f)});
    } else {
      if (!v[i].is_array() || static_cast<int>(v[i].size()) != per_multi)
        throw invalid_field(f, "must be a list of " + std::to_string(per_multi) + " [x, y] targets");
      std::vector<Eigen::Vector2d> trial;
      for (std::size_t k = 0; k < v[i].size(); ++k) trial.push_back(point(v[i][k], f + "." + std::to_string(k)));
      out.push_back(trial);
    }
  }
  return out;
}

// A source the session reads from a stored recording (a calibration's .f32 or an uploaded file).
std::unique_ptr<eeg::Source> recording_source(ServiceContext& ctx, std::int64_t recording_id, const eeg::Clock& clock) {
  const auto rec = ctx.store->recording(recording_id);
  if (!rec) throw ApiError(404, "recording.not_found", "no recording with id " + std::to_string(recording_id), "source.recording_id");
  require_recording_here(ctx, *rec, "source.recording_id");
  const auto path = ctx.var_dir / rec->path;
  eeg::Recording data;
  if (rec->format == "reach-f32") data = eeg::load_raw(path);
  else if (rec->format == "gdf" || rec->format == "edf" || rec->format == "bdf") data = eeg::read_biosig(path);
  else throw ApiError(422, "request.impossible", "a session cannot replay a ." + rec->format + " recording", "source.recording_id");
  eeg::ReplayOptions opt;
  opt.loop = true;
  return std::make_unique<eeg::FileReplaySource>(std::move(data), clock, opt);
}

std::shared_ptr<eeg::Clock> session_clock(ServiceContext& ctx, const SessionRequest& r) {
  if (r.source_kind == "stream") return ctx.stream->clock();  // the clock that stamps the frames
  if (r.fast()) return std::make_shared<eeg::SimulatedClock>();
  return std::make_shared<eeg::SteadyClock>();
}

std::unique_ptr<eeg::Source> session_source(ServiceContext& ctx, const SessionRequest& r, const task::SessionConfig& cfg,
                                            const db::Model& model, task::SessionParts& parts,
                                            std::shared_ptr<eeg::ExternalGaze>& pointer) {
  if (r.source_kind == "virtual") {
    const auto vc = eeg::VirtualSubjectConfig::for_subject(static_cast<std::uint64_t>(*r.subject_seed));
    parts.task_gaze = std::make_shared<eeg::TaskGaze>(
        task::task_gaze_params(vc.subject, cfg.method, eeg::gaze_path_from_string(r.gaze_path), cfg.task));
    return std::make_unique<eeg::VirtualSubject>(vc, parts.task_gaze, *parts.clock);
  }
  if (r.source_kind == "gaze") {
    pointer = std::make_shared<eeg::ExternalGaze>();
    return std::make_unique<eeg::VirtualSubject>(
        eeg::VirtualSubjectConfig::for_subject(static_cast<std::uint64_t>(*r.subject_seed)), pointer, *parts.clock);
  }
  if (r.source_kind == "stream") {
    std::string why;
    auto lease = ctx.stream->lease(&why);
    if (!lease) throw ApiError(409, "stream.busy", why, "source.kind");
    return lease;
  }
  if (r.source_kind == "device") {
    std::vector<std::string> model_channels;
    if (model.model.contains("decoder") && model.model["decoder"].contains("channel_names"))
      model_channels = model.model["decoder"]["channel_names"].get<std::vector<std::string>>();
    return open_device(ctx.config, *r.device, *parts.clock, model_channels);
  }
  return recording_source(ctx, *r.recording_id, *parts.clock);
}

}  // namespace

SessionRequest read_session_request(const json& body) {
  SessionRequest r;
  BodyReader b(body);
  r.subject_id = b.integer("subject_id", 1, INT64_MAX);
  r.model_id = b.opt_integer("model_id", 1, INT64_MAX);
  r.method = b.choice("method", {"proposed", "dav", "dv"});
  r.task = b.choice("task", {"single", "multi"});
  r.robot = b.choice("robot", {"sim", "ur"}, "sim");
  r.pace = b.choice("pace", {"realtime", "fast"}, "realtime");
  r.seed = b.opt_integer("seed", 0, INT64_MAX);
  r.n_trials = b.opt_integer("n_trials", 1, 50);
  r.autostart = b.opt_bool("autostart").value_or(false);
  if (const json* t = b.opt_value("targets")) r.targets = *t;
  BodyReader sb(b.object("source"), "source.");
  r.source_kind = sb.choice("kind", {"virtual", "gaze", "stream", "recording", "device"});
  if (r.source_kind == "device") r.device = read_device_source(sb);
  if (r.source_kind == "virtual" || r.source_kind == "gaze") r.subject_seed = sb.opt_integer("subject_seed", 0, INT64_MAX);
  // How the virtual subject looks for the target (eeg::TaskGaze): the paper's runs by default.
  if (r.source_kind == "virtual") r.gaze_path = sb.choice("gaze_path", {"axis_runs", "larger_error"}, "axis_runs");
  if (r.source_kind == "recording") r.recording_id = sb.integer("recording_id", 1, INT64_MAX);
  sb.finish();
  b.finish();
  return r;
}

db::Model resolve_session_request(ServiceContext& ctx, SessionRequest& r) {
  const auto subject = ctx.store->subject(r.subject_id);
  if (!subject) throw ApiError(404, "subject.not_found", "no subject with id " + std::to_string(r.subject_id), "subject_id");
  std::optional<db::Model> model = r.model_id ? ctx.store->model(*r.model_id) : ctx.store->active_model(r.subject_id);
  if (r.model_id && (!model || model->subject_id != r.subject_id))
    throw ApiError(404, "model.not_found",
                   "subject " + std::to_string(r.subject_id) + " has no model " + std::to_string(*r.model_id), "model_id");
  if (!model)
    throw ApiError(422, "model.none", "subject " + std::to_string(r.subject_id) + " has no calibrated model; calibrate first",
                   "model_id");
  if ((r.source_kind == "stream" || r.source_kind == "device") && r.fast())
    throw ApiError(422, "request.impossible", "a live EEG " + r.source_kind + " runs in real time: use pace realtime", "pace");
  if (r.robot == "ur" && ctx.config.ur_host.empty())
    throw ApiError(422, "request.impossible", "robot \"ur\" needs the server's ur_host setting", "robot");
  // The virtual subject defaults to the one the model was calibrated on.
  if ((r.source_kind == "virtual" || r.source_kind == "gaze") && !r.subject_seed) {
    r.subject_seed = r.subject_id;
    if (model->calibration_id)
      if (auto cal = ctx.store->calibration(*model->calibration_id))
        if (cal->request.contains("source") && cal->request["source"].value("kind", "") == "virtual")
          r.subject_seed = cal->request["source"].value("subject_seed", static_cast<std::int64_t>(1));
  }
  return *model;
}

std::uint64_t session_seed(const SessionRequest& r) {
  if (r.seed) return static_cast<std::uint64_t>(*r.seed);
  std::uint64_t x = 0;
  for (unsigned char c : random_bytes(6)) x = (x << 8) | c;
  return x;
}

task::SessionConfig session_config(const SessionRequest& r, std::uint64_t seed) {
  task::SessionConfig cfg;
  cfg.method = task::method_from(r.method);
  cfg.task.kind = task::task_kind_from(r.task);
  cfg.seed = seed;
  if (r.targets) {
    cfg.trials = parse_targets(*r.targets, cfg.task.kind, cfg.workspace, cfg.task.targets_per_multi_trial);
    if (r.n_trials && *r.n_trials != static_cast<std::int64_t>(cfg.trials.size()))
      throw invalid_field("n_trials", std::to_string(*r.n_trials) + " differs from the " +
                                          std::to_string(cfg.trials.size()) + " trials of targets");
  } else {
    const int n = static_cast<int>(r.n_trials.value_or(cfg.task.kind == task::TaskKind::single ? 8 : 3));
    cfg.trials = task::draw_targets(cfg.task, n, seed, cfg.workspace);
  }
  return cfg;
}

task::SessionParts session_parts(ServiceContext& ctx, const SessionRequest& r, const task::SessionConfig& cfg,
                                 const db::Model& model, std::shared_ptr<eeg::ExternalGaze>& pointer) {
  task::SessionParts parts;
  parts.clock = session_clock(ctx, r);
  parts.source = session_source(ctx, r, cfg, model, parts, pointer);
  try {
    parts.model = calib::load_model(model.model, {parts.source->info().srate_hz, parts.source->info().channel_names});
  } catch (const calib::ModelMismatch& e) {
    throw ApiError(422, "calib.model_mismatch", e.what(), "model_id");
  }
  sim::RobotConfig rc;
  rc.kind = r.robot;
  if (r.robot == "ur") rc.ur.host = ctx.config.ur_host;
  try {
    parts.arm = sim::make_robot_arm(rc);
  } catch (const Error& e) {
    throw ApiError(422, "request.impossible", std::string("the robot cannot be used: ") + e.what(), "robot");
  }
  return parts;
}

json source_echo(const SessionRequest& r) {
  json source = r.device ? r.device->echo() : json{{"kind", r.source_kind}};
  if (r.subject_seed) source["subject_seed"] = *r.subject_seed;
  if (!r.gaze_path.empty()) source["gaze_path"] = r.gaze_path;
  if (r.recording_id) source["recording_id"] = *r.recording_id;
  return source;
}

json accepted_request(const SessionRequest& r, const task::SessionConfig& cfg, std::int64_t model_id, std::uint64_t seed) {
  json targets = json::array();
  for (const auto& trial : cfg.trials) {
    if (cfg.task.kind == task::TaskKind::single) targets.push_back(json::array({trial[0].x(), trial[0].y()}));
    else targets.push_back(targets_json(trial));
  }
  return {{"subject_id", r.subject_id}, {"model_id", model_id},     {"method", r.method},
          {"task", r.task},             {"targets", targets},       {"n_trials", cfg.trials.size()},
          {"source", source_echo(r)},   {"robot", r.robot},         {"pace", r.pace},
          {"seed", seed},               {"autostart", r.autostart}};
}

json session_hello(std::int64_t session_id, const SessionRequest& r, const task::SessionConfig& cfg) {
  json hello = base_hello("", r.pace);
  // The stimulus screen draws these only: DV and DAV show the bright four.
  json shown = json::array();
  for (const int i : task::shown_stimuli(cfg.method)) shown.push_back(hello["stimuli"].at(static_cast<std::size_t>(i)));
  hello["stimuli"] = shown;
  hello["session_id"] = session_id;
  hello["method"] = r.method;
  hello["task"] = r.task;
  hello["cursor_radius_px"] = cfg.task.cursor_radius_px;
  hello["target_radius_px"] = cfg.task.target_radius_px;
  hello["step_s"] = cfg.task.step_s;
  hello["state_rate_hz"] = cfg.state_rate_hz;
  hello["source"] = r.source_kind;
  return hello;
}

}  // namespace reach::service
