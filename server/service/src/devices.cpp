#include "reach/service/devices.hpp"

#include <algorithm>
#include <cstdlib>
#include <filesystem>

#include "reach/core/errors.hpp"
#if defined(REACH_HAVE_EEGDEV)
#include "reach/eeg/eegdev_source.hpp"
#endif

namespace reach::service {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

std::string plugin_dir() {
  if (const char* env = std::getenv("EEGDEV_PLUGINS_DIR"); env && *env) return env;  // libeegdev's own override
#if defined(REACH_EEGDEV_PLUGIN_DIR)
  return REACH_EEGDEV_PLUGIN_DIR;
#else
  return "";
#endif
}

bool allowed(const ServeConfig& config, const std::string& plugin) {
  return std::find(config.allowed_devices.begin(), config.allowed_devices.end(), plugin) != config.allowed_devices.end();
}

// The file a "datafile|path|FILE" string names, or "" for other devices.
std::string datafile_path(const std::string& device) {
  const std::string prefix = "datafile|path|";
  if (device.rfind(prefix, 0) != 0) return "";
  const std::string rest = device.substr(prefix.size());
  return rest.find('|') == std::string::npos ? rest : "";
}

std::vector<std::string> names(const json& v, const std::string& field) {
  if (!v.is_array() || v.empty() || v.size() > 256) throw invalid_field(field, "must be a list of 1..256 channel names");
  std::vector<std::string> out;
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!v[i].is_string() || v[i].get<std::string>().empty() || v[i].get<std::string>().size() > 64)
      throw invalid_field(field + "." + std::to_string(i), "must be a channel name (1..64 characters)");
    out.push_back(v[i].get<std::string>());
  }
  return out;
}

}  // namespace

json DeviceRequest::echo() const {
  json j = {{"kind", "device"}, {"device", device}};
  if (!montage.channels.empty()) j["channels"] = montage.channels;
  if (montage.average_reference) j["reference"] = "average";
  else if (!montage.reference.empty()) j["reference"] = montage.reference;
  return j;
}

DeviceRequest read_device_source(BodyReader& sb) {
  DeviceRequest r;
  r.device = sb.string("device", 1, 1024);
  r.plugin = r.device.substr(0, r.device.find('|'));
  if (const json* ch = sb.opt_value("channels")) r.montage.channels = names(*ch, "source.channels");
  if (const json* ref = sb.opt_value("reference")) {
    if (ref->is_string() && ref->get<std::string>() == "average") r.montage.average_reference = true;
    else r.montage.reference = names(*ref, "source.reference");
  }
  return r;
}

std::unique_ptr<eeg::Source> open_device(const ServeConfig& config, const DeviceRequest& r, const eeg::Clock& clock,
                                         const std::vector<std::string>& default_channels) {
  if (!allowed(config, r.plugin)) {
    std::string list;
    for (const auto& p : config.allowed_devices) list += (list.empty() ? "" : ", ") + p;
    throw ApiError(403, "device.not_allowed",
                   "the eegdev plugin '" + r.plugin + "' is not in this server's allowed_devices (" +
                       (list.empty() ? std::string("none allowed") : list) + ")",
                   "source.device");
  }
#if defined(REACH_HAVE_EEGDEV)
  std::unique_ptr<eeg::Source> dev;
  try {
    const std::string file = datafile_path(r.device);
    if (!file.empty()) dev = eeg::EegdevSource::open_file(file, clock);  // reaches paths eegdev's parser refuses
    else dev = std::make_unique<eeg::EegdevSource>(r.device, clock);
  } catch (const Error& e) {
    throw ApiError(422, "source.open_failed", e.what(), "source.device");
  }
  eeg::Montage m = r.montage;
  if (m.channels.empty() && !default_channels.empty()) {
    const auto& have = dev->info().channel_names;
    const bool all = std::all_of(default_channels.begin(), default_channels.end(), [&](const std::string& n) {
      return std::find(have.begin(), have.end(), n) != have.end();
    });
    if (all) m.channels = default_channels;
  }
  try {
    return std::make_unique<eeg::MontageSource>(std::move(dev), m);
  } catch (const InvalidArgument& e) {
    throw ApiError(422, "request.invalid_field", e.what(), "source." + e.param());
  }
#else
  (void)clock;
  (void)default_channels;
  throw ApiError(422, "source.open_failed", "this build of reach has no libeegdev: device '" + r.device + "' cannot be opened",
                 "source.device");
#endif
}

json devices_json(const ServeConfig& config) {
  json plugins = json::array();
  const std::string dir = plugin_dir();
  std::vector<std::string> found;
  std::error_code ec;
  if (!dir.empty())
    for (auto it = fs::directory_iterator(dir, ec); !ec && it != fs::directory_iterator(); it.increment(ec))
      if (it->path().extension() == ".so") found.push_back(it->path().stem().string());
  std::sort(found.begin(), found.end());
  for (const auto& name : found) plugins.push_back({{"name", name}, {"allowed", allowed(config, name)}});
#if defined(REACH_HAVE_EEGDEV)
  const bool available = true;
#else
  const bool available = false;
#endif
  return {{"available", available},
          {"plugin_dir", dir},
          {"plugins", plugins},
          {"allowed_devices", config.allowed_devices}};
}

}  // namespace reach::service
