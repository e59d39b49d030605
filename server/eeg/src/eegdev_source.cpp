#include "reach/eeg/eegdev_source.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <random>
#include <vector>

#include <eegdev.h>

#include "reach/core/errors.hpp"

namespace reach::eeg {

struct EegdevSource::Device {
  eegdev* handle = nullptr;
  int n_channels = 0;
  std::vector<float> buffer;  // sample-major scratch
  ~Device() {
    if (handle) {
      egd_stop(handle);
      egd_close(handle);
    }
  }
};

EegdevSource::EegdevSource(const std::string& devstring, const Clock& clock)
    : dev_(std::make_unique<Device>()), clock_(clock) {
  errno = 0;
  dev_->handle = egd_open(devstring.c_str());
  if (!dev_->handle)
    throw Error("source.open_failed", "eegdev: cannot open '" + devstring + "': " + std::strerror(errno ? errno : ENODEV));
  unsigned int fs = 0;
  egd_get_cap(dev_->handle, EGD_CAP_FS, &fs);
  dev_->n_channels = egd_get_numch(dev_->handle, EGD_EEG);
  if (fs == 0 || dev_->n_channels <= 0)
    throw Error("source.open_failed", "eegdev: '" + devstring + "' reports " + std::to_string(fs) + " Hz and " +
                                          std::to_string(dev_->n_channels) + " EEG channels");
  info_.name = "eegdev:" + devstring;
  info_.srate_hz = fs;
  for (int c = 0; c < dev_->n_channels; ++c) {
    char label[64] = {0};
    egd_channel_info(dev_->handle, EGD_EEG, static_cast<unsigned>(c), EGD_LABEL, label, EGD_EOL);
    info_.channel_names.emplace_back(label[0] ? label : "ch" + std::to_string(c + 1));
  }
  const grpconf group{EGD_EEG, 0, static_cast<unsigned>(dev_->n_channels), 0, 0, EGD_FLOAT};
  const std::size_t stride = sizeof(float) * static_cast<std::size_t>(dev_->n_channels);
  if (egd_acq_setup(dev_->handle, 1, &stride, 1, &group) != 0 || egd_start(dev_->handle) != 0)
    throw Error("source.open_failed", "eegdev: '" + devstring + "' refused the acquisition set-up: " + std::strerror(errno));
}

std::unique_ptr<EegdevSource> EegdevSource::open_file(const std::filesystem::path& path, const Clock& clock) {
  if (!std::filesystem::exists(path)) throw DataError("not_found", "eegdev datafile: " + path.string() + " not found");
  const std::string p = std::filesystem::absolute(path).string();
  const bool plain = std::all_of(p.begin(), p.end(), [](char ch) {
    return std::isalnum(static_cast<unsigned char>(ch)) || ch == '/' || ch == '.' || ch == '_';
  });
  std::filesystem::path link;
  std::string target = p;
  if (!plain) {
    std::random_device rd;
    link = std::filesystem::temp_directory_path() /
           ("reach_eegdev_" + std::to_string(rd()) + path.extension().string());
    std::filesystem::create_symlink(std::filesystem::absolute(path), link);
    target = link.string();
  }
  try {
    auto src = std::make_unique<EegdevSource>("datafile|path|" + target, clock);
    src->link_ = link;
    src->info_.name = "eegdev:datafile:" + p;
    return src;
  } catch (...) {
    if (!link.empty()) std::filesystem::remove(link);
    throw;
  }
}

EegdevSource::~EegdevSource() {
  dev_.reset();
  if (!link_.empty()) {
    std::error_code ec;
    std::filesystem::remove(link_, ec);
  }
}

std::optional<Chunk> EegdevSource::read(std::int64_t max_samples) {
  require_positive("max_samples", max_samples);
  if (finished_) return std::nullopt;
  const ssize_t available = egd_get_available(dev_->handle);
  if (available < 0) {  // the device stopped (end of a data file, unplugged amplifier)
    finished_ = true;
    return std::nullopt;
  }
  if (available == 0) return std::nullopt;
  const auto n = static_cast<std::size_t>(std::min<std::int64_t>(available, max_samples));
  dev_->buffer.resize(n * static_cast<std::size_t>(dev_->n_channels));
  const ssize_t got = egd_get_data(dev_->handle, n, dev_->buffer.data());
  if (got <= 0) {
    finished_ = true;
    return std::nullopt;
  }
  Chunk c;
  c.first_sample = next_;
  c.timestamp_s = clock_.now_s();
  c.data = Eigen::Map<const Eigen::MatrixXf>(dev_->buffer.data(), dev_->n_channels, got);
  next_ += got;
  return c;
}

}  // namespace reach::eeg
