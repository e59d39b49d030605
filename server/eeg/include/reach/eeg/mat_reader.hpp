#pragma once
// MATLAB .mat 4-way EEG tensors (Tsinghua benchmark, Nakanishi 12-class) through libmatio.
#include <filesystem>
#include <string>
#include <vector>

#include "reach/eeg/recording.hpp"

namespace reach::eeg {

struct MatTensorOptions {
  std::string variable = "data";  // name of the 4-D numeric variable
  // Axis order of the stored array, MATLAB order, a permutation of these four names,
  // comma separated: e.g. "channels,samples,targets,blocks" (Tsinghua benchmark)
  // or "targets,channels,samples,blocks" (Nakanishi 12-class).
  std::string axes = "channels,samples,targets,blocks";
  std::vector<double> frequencies_hz;  // one per target, required
  double srate_hz = 0.0;               // required
  long onset_sample = 0;               // first sample of the stimulation in each epoch
  long n_samples = -1;                 // samples to keep from onset (-1: all that remain)
  std::vector<std::string> channel_names;  // optional; default "ch1".."chN"
};

// Returns one epoch per (target, block), ordered by block then target: trials[b * n_targets + t],
// labels = target index, blocks = block index; each epoch is (n_channels, kept samples) with the
// samples [onset_sample, onset_sample + n_samples) of the stored epoch. Any numeric class (double,
// single, integers) is converted to double. A rank-3 variable is read as 4-D with one element
// on the last axis (MATLAB drops trailing singleton dimensions).
// Throws DataError naming the file, the variable and the expected vs found shape
// ("data.not_found", "data.parse", "data.missing_variable", "data.bad_type" for non-numeric or
// complex data, "data.bad_shape", "data.non_finite"), and InvalidArgument for options that are
// wrong in themselves or for this file (axes, srate_hz, frequencies_hz count, onset_sample,
// n_samples, channel_names count).
Epochs read_mat_tensor(const std::filesystem::path& path, const MatTensorOptions& options);

}  // namespace reach::eeg
