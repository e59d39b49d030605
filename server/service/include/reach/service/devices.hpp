#pragma once
// Amplifiers for sessions and calibrations through libeegdev: the request's source of kind
// "device", the configuration's allow-list (a device string can name files, so only the plugins
// allowed_devices names may be opened), the montage the decoder needs, and GET /devices.
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "reach/eeg/montage_source.hpp"
#include "reach/eeg/source.hpp"
#include "reach/service/api_util.hpp"
#include "reach/service/config.hpp"

namespace reach::service {

struct DeviceRequest {
  std::string device;    // eegdev's device string, e.g. "biosemi" or "datafile|path|/x/a.gdf"
  std::string plugin;    // its first field
  eeg::Montage montage;  // channels (empty: the model's, or all), reference
  nlohmann::json echo() const;  // the source as stored in the accepted request
};

// The fields of a source {"kind": "device", "device": ..., "channels": [...],
// "reference": [...] | "average"} after its kind was read. 400 naming the field.
DeviceRequest read_device_source(BodyReader& source);

// Opens the device and applies the montage; default_channels (the model's, for a session) are
// selected when the request names none and the device has them all. 403 device.not_allowed
// naming the plugin when allowed_devices does not list it; 422 source.open_failed naming the
// device string and eegdev's reason; 422 request.invalid_field for a montage the device cannot
// give (a channel it does not have). Nothing is left open on an error.
std::unique_ptr<eeg::Source> open_device(const ServeConfig& config, const DeviceRequest& request,
                                         const eeg::Clock& clock, const std::vector<std::string>& default_channels);

// GET /devices: {"available": bool, "plugin_dir", "plugins": [{"name", "allowed"}], "allowed_devices"}.
nlohmann::json devices_json(const ServeConfig& config);

}  // namespace reach::service
